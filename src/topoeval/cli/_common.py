"""Helpers shared by the command modules."""

from __future__ import annotations

import sys

import typer

from rich.console import Console

console = Console(stderr=True)
# wide enough for the metric tables when the output goes to a file or a pipe
out = Console(width=None if sys.stdout.isatty() else 160)


def progress(**kw):
    """A Rich progress bar on stderr (hidden when stderr is not a terminal unless forced)."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    return Progress(
        TextColumn("[progress.description]{task.description}"), BarColumn(), MofNCompleteColumn(),
        TimeElapsedColumn(), TimeRemainingColumn(), console=console, transient=False,
        **{"disable": not console.is_terminal, **kw},
    )


# --- the command-line vocabulary (docs/cli.md) --------------------------------------------------
#: a flag takes no value: show no value placeholder in --help
FLAG = ""


def _show_help(ctx: typer.Context, value: bool) -> None:
    if value and not ctx.resilient_parsing:
        typer.echo(ctx.get_help())
        raise typer.Exit()


def help_option():
    """--help without a value placeholder (the command is declared with add_help_option=False)."""
    return typer.Option(False, "--help", help="Show this help and exit.", is_eager=True, expose_value=False,
                        callback=_show_help, metavar=FLAG)


def old(*decls: str, default=None):
    """An earlier spelling of an option: still accepted, not shown in --help."""
    return typer.Option(default, *decls, hidden=True)


def either(name: str, value, default, old_name: str, old_value):
    """The value of an option that also has an old spelling: the one given; both only when they agree."""
    from ..errors import TopoevalError

    if old_value is None:
        return value
    if value != default and value != old_value:
        raise TopoevalError(f"{name} and {old_name} are the same option; give one")
    return old_value


POSES = ("gt", "odom")
#: bench records its conditions by these names (docs/benchmark.md)
CONDITION_OF_POSES = {"gt": "gt", "odom": "paper"}
