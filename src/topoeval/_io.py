"""Small file helpers shared by the readers and writers."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import IO

from .errors import TopoevalError


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write `data` to `path` through a temporary file and a rename, so no half file is ever left."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def open_input(path: str | os.PathLike, what: str = "file", mode: str = "rb", **kwargs) -> IO:
    """`open(path, mode, **kwargs)`, turning OS errors into one-line `TopoevalError`s that name the
    file and what it should have been."""
    path = Path(path)
    try:
        return open(path, mode, **kwargs)
    except FileNotFoundError:
        raise TopoevalError(f"{path}: {what} not found") from None
    except IsADirectoryError:
        raise TopoevalError(f"{path}: is a directory, expected a {what}") from None
    except OSError as err:
        raise TopoevalError(f"{path}: cannot read {what}: {err.strerror}") from None


def read_bytes(path: str | os.PathLike, what: str = "file") -> bytes:
    """Read a file, with one-line errors (see `open_input`)."""
    with open_input(path, what) as fh:
        return fh.read()


def read_text(path: str | os.PathLike, what: str = "file") -> str:
    data = read_bytes(path, what)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise TopoevalError(f"{path}: {what} is not UTF-8 text") from None
