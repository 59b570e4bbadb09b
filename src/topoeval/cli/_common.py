"""Helpers shared by the command modules."""

from __future__ import annotations

import sys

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
