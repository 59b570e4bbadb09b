"""The `topoeval` command line: a thin layer over the library.

Each command lives in its own module of this package with a `register(app)` function; heavy imports
happen inside the commands. Known errors (`TopoevalError`) become one line on stderr and exit code 1.
"""

from __future__ import annotations

import importlib
import sys

import typer

from ..errors import TopoevalError

# command modules, in the order `topoeval --help` lists them
_COMMANDS = ("example", "eval", "plot", "config", "bench", "simulate", "episode", "map", "convert", "scenes")

app = typer.Typer(
    name="topoeval",
    help="Benchmark topological maps for indoor robot navigation.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", help="Print the version and exit.", is_eager=True),
) -> None:
    if version:
        from .. import __version__

        typer.echo(__version__)
        raise typer.Exit()


for _name in _COMMANDS:
    importlib.import_module(f"{__name__}.{_name}").register(app)


def main(argv: list[str] | None = None) -> int:
    """Entry point: run the app, mapping `TopoevalError` to a one-line message and exit code 1."""
    try:
        # without standalone mode, click returns a command's Exit code instead of exiting
        rc = app(args=argv, standalone_mode=False)
    except TopoevalError as err:
        typer.echo(f"error: {err}", err=True)
        return 1
    except typer.Exit as ex:
        return ex.exit_code
    except typer.Abort:
        typer.echo("aborted", err=True)
        return 130
    except KeyboardInterrupt:
        typer.echo("interrupted", err=True)
        return 130
    except Exception as err:  # click usage errors arrive as ClickException
        import click

        if isinstance(err, click.ClickException):
            err.show()
            return err.exit_code
        raise
    return rc if isinstance(rc, int) else 0


if __name__ == "__main__":
    sys.exit(main())
