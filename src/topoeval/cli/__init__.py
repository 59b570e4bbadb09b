"""The `topoeval` command line: a thin layer over the library.

Each command lives in its own module of this package with a `register(app)` function; heavy imports
happen inside the commands. Exit codes (README, "Errors"):

    0  done
    1  bad input: a file, a value or a setting the user gave (one line on stderr: "error: ...")
    2  command-line usage: an unknown option or command, a missing or malformed argument
    3  `bench` finished, but some cases failed (see its failures.md)
    4  an internal error: a bug in topoeval (one line; TOPOEVAL_TRACEBACK=1 shows the traceback)
"""

from __future__ import annotations

import importlib
import os
import sys
import warnings

import typer

from ..errors import TopoevalError
from ._common import FLAG, help_option

# command modules, in the order `topoeval --help` lists them
_COMMANDS = ("example", "eval", "plot", "config", "bench", "simulate", "episode", "map", "convert", "formats",
             "scenes")
INTERNAL_EXIT = 4

app = typer.Typer(
    name="topoeval",
    help="Benchmark topological maps for indoor robot navigation.",
    no_args_is_help=True,
    add_completion=False,
    add_help_option=False,
    pretty_exceptions_enable=False,
)


def _print_version(value: bool) -> None:
    if value:
        from .. import __version__

        typer.echo(f"topoeval {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", help="Print the version and exit.", is_eager=True,
                                 callback=_print_version, expose_value=False, metavar=FLAG),
    _help: bool = help_option(),
) -> None:
    pass


for _name in _COMMANDS:
    importlib.import_module(f"{__name__}.{_name}").register(app)


def _one_line(err: BaseException) -> str:
    text = " ".join(str(err).split())
    return text if len(text) <= 400 else text[:397] + "..."


def _usage_errors() -> tuple[type[BaseException], ...]:
    """The command-line parser's error classes, by their public names: Typer >= 0.29 has its own
    parser (`typer.TyperException`); earlier releases use Click's (`click.ClickException`)."""
    kinds: list[type[BaseException]] = []
    if isinstance(getattr(typer, "TyperException", None), type):
        kinds.append(typer.TyperException)
    try:
        import click

        kinds.append(click.ClickException)
    except ImportError:
        pass
    return tuple(kinds)


def _show_usage_error(err: BaseException) -> int:
    message = err.format_message() if hasattr(err, "format_message") else str(err)
    if not message.strip() or "\n" in message.strip():  # "no arguments: show the help" (already shown, or here)
        if message.strip():
            typer.echo(message)
        return 0
    ctx = getattr(err, "ctx", None)
    where = getattr(ctx, "command_path", "") or "topoeval"
    typer.echo(f"error: {_one_line(message)} (see '{where} --help')", err=True)
    return int(getattr(err, "exit_code", 2))


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Warnings as one line each, like the errors: what the user should know, not where in the code."""
    typer.echo(f"warning: {_one_line(message)}", err=True)


def main(argv: list[str] | None = None) -> int:
    """Entry point: run the app and return its exit code (see the module docstring)."""
    shown = warnings.showwarning
    warnings.showwarning = _show_warning
    try:
        return _run(argv)
    finally:
        warnings.showwarning = shown


def _run(argv: list[str] | None) -> int:
    try:
        rc = app(args=argv, prog_name="topoeval", standalone_mode=False)
    except TopoevalError as err:
        typer.echo(f"error: {_one_line(err)}", err=True)
        return 1
    except typer.Exit as ex:
        return int(ex.exit_code or 0)
    except (typer.Abort, KeyboardInterrupt):
        typer.echo("interrupted", err=True)
        return 130
    except MemoryError:
        typer.echo("error: out of memory (the input is larger than this machine can hold)", err=True)
        return 1
    except _usage_errors() as err:
        return _show_usage_error(err)
    except Exception as err:  # a bug, not a user mistake: say so in one line, keep the traceback on request
        if os.environ.get("TOPOEVAL_TRACEBACK"):
            raise
        typer.echo(f"error: internal error ({type(err).__name__}: {_one_line(err)}); "
                   "rerun with TOPOEVAL_TRACEBACK=1 and report it", err=True)
        return INTERNAL_EXIT
    return rc if isinstance(rc, int) else 0


if __name__ == "__main__":
    sys.exit(main())
