"""Small file helpers shared by the readers and writers."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import IO

from .errors import TopoevalError


def umask() -> int:
    """The process's file mode creation mask (read without changing it where the OS allows)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def temp_file(path: str | os.PathLike, suffix: str = ".tmp") -> Path:
    """A new empty temporary file beside `path`, with the mode a plain `open(path, "w")` would give.

    `tempfile.mkstemp` makes files 0600; results are meant to be shared, so they honour the umask.
    Its name starts with ".<name>." and ends with `suffix`, which `remove_stale_temp` looks for.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~umask())
    return Path(tmp)


def remove_stale_temp(path: str | os.PathLike, suffix: str = ".tmp") -> int:
    """Delete temporary files that an interrupted write of `path` left behind; returns how many."""
    path = Path(path)
    n = 0
    for tmp in path.parent.glob(f".{path.name}.*{suffix}"):
        tmp.unlink(missing_ok=True)
        n += 1
    return n


def _file_in_the_way(folder: Path) -> Path | None:
    """The nearest existing one of `folder` and its parents, when it is a file (no folder can be made there)."""
    existing = next((p for p in (folder, *folder.parents) if p.exists()), None)
    return existing if existing is not None and not existing.is_dir() else None


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write `data` to `path` through a temporary file and a rename, so no half file is ever left.

    OS errors (a read-only folder, a full disk) become one-line `TopoevalError`s naming the file.
    """
    path = Path(path)
    if path.is_dir():
        raise TopoevalError(f"{path}: is a directory, expected a file to write")
    blocking = _file_in_the_way(path.parent)
    if blocking is not None:
        raise TopoevalError(f"{path}: cannot write: {blocking} is a file, not a folder")
    try:
        tmp = temp_file(path)
    except OSError as err:
        raise TopoevalError(f"{path}: cannot write: {err.strerror or err}") from None
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise TopoevalError(f"{path}: cannot write: {err.strerror or err}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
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


def check_output_file(path: str | os.PathLike, what: str = "output file") -> Path:
    """Fail early, before any work, when `path` cannot be written as a file: it is a folder, its
    parent is a file, or the folder is not writable. Creates missing parent folders."""
    path = Path(path)
    if path.is_dir():
        raise TopoevalError(f"{path}: is a directory, expected a path for the {what}")
    check_output_dir(path.parent, f"folder of the {what}")
    return path


def check_output_dir(path: str | os.PathLike, what: str = "output folder") -> Path:
    """Fail early when `path` cannot serve as a writable folder (creating it if missing)."""
    path = Path(path)
    blocking = _file_in_the_way(path)
    if blocking is not None:
        raise TopoevalError(f"{path}: {blocking} is a file, expected a {what}")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise TopoevalError(f"{path}: cannot create the {what}: {err.strerror or err}") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise TopoevalError(f"{path}: {what} is not writable")
    try:  # os.access ignores read-only mounts for root in some setups: try for real
        probe = temp_file(path / ".write-test")
        probe.unlink()
    except OSError as err:
        raise TopoevalError(f"{path}: {what} is not writable: {err.strerror or err}") from None
    return path
