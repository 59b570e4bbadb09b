"""What each graph reader offers beyond the graph: its keyword options and a trajectory, if any.

A format module declares a `ReaderInfo` next to its `GraphFormat`; the command line asks here which
options a format takes and whether it can give a trajectory, instead of probing the readers.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from .._io import open_input
from ..errors import FormatError, TopoevalError
from ..trajectory import Trajectory


class ReadWarning(UserWarning):
    """Something a reader worked around (an older encoding, edge ends matching no vertex)."""


@dataclass(frozen=True)
class ReaderInfo:
    """format: the graph format's name. options: keyword options its reader takes.
    read_trajectory(path, **trajectory_options): the trajectory the same file holds, if any.
    sniff_folder(path): whether a folder holds a graph of this format (formats stored as folders).
    """

    format: str
    options: tuple[str, ...] = ()
    read_trajectory: Callable[..., Trajectory] | None = None
    trajectory_options: tuple[str, ...] = ()
    trajectory_description: str = ""
    sniff_folder: Callable[[Path], bool] | None = None


_INFO: dict[str, ReaderInfo] = {}


def read_head(path: str | os.PathLike, size: int, what: str = "file") -> bytes:
    """The first `size` bytes of a file (never the whole of a large one), with one-line errors."""
    with open_input(path, what) as fh:
        return fh.read(size)


def declare(info: ReaderInfo) -> ReaderInfo:
    _INFO[info.format] = info
    return info


def reader_info(format: str) -> ReaderInfo:
    """The declared extras of `format` (none declared: no options, no trajectory)."""
    from . import formats

    formats()  # loads the format modules, which declare their extras
    return _INFO.get(format, ReaderInfo(format))


def trajectory_formats() -> dict[str, ReaderInfo]:
    """Formats whose files can also hold a trajectory."""
    from . import formats

    formats()
    return {name: info for name, info in _INFO.items() if info.read_trajectory is not None}


def detect_folder(path: Path) -> str:
    """The format of a graph stored as a folder, judged by the files in it."""
    from . import formats

    formats()
    for info in _INFO.values():
        if info.sniff_folder is not None and info.sniff_folder(path):
            return info.format
    kinds = ", ".join(sorted(n for n, i in _INFO.items() if i.sniff_folder is not None))
    raise FormatError(f"{path}: a folder holding no graph of a known format (folder formats: {kinds})")


def check_options(format: str, options: dict[str, Any], *, trajectory: bool = False) -> None:
    """Raise a one-line error naming any option that `format`'s reader does not take."""
    info = reader_info(format)
    allowed = info.trajectory_options if trajectory else info.options
    extra = sorted(set(options) - set(allowed))
    if extra:
        what = "trajectory reader" if trajectory else "reader"
        takes = ", ".join(allowed) if allowed else "no options"
        raise TopoevalError(f"option {', '.join(extra)} does not apply to the {format} {what} (it takes {takes})")


def read_trajectory(path: str | os.PathLike, format: str | None = None, **options: Any) -> Trajectory:
    """Read the trajectory stored in a graph file of `format` (detected from the content if None)."""
    from . import detect_format

    path = Path(path)
    if format is None:
        format = detect_format(path)
    info = reader_info(format)
    if info.read_trajectory is None:
        having = ", ".join(sorted(trajectory_formats())) or "none"
        raise TopoevalError(f"{path}: a {format} file holds no trajectory (formats with one: {having})")
    check_options(format, options, trajectory=True)
    return info.read_trajectory(path, **options)


__all__ = ["ReadWarning", "ReaderInfo", "read_head", "declare", "detect_folder", "reader_info", "trajectory_formats", "check_options",
           "read_trajectory"]
