"""Recorded robot logs as benchmark scenes: "carmen:PATH" (one CARMEN log) and "real-2d:DIR" (every
CARMEN log in a folder). See docs/benchmark.md, "Real logs as scenes".

A log's episode is made by `recorded.carmen.carmen_episode`: the log's corrected poses are the
ground truth, the odometry is the benchmark's noise model on top (per seed), the ground-truth map
is ray-cast from the scans. Its cache key is the log's content, not its path.
"""

from __future__ import annotations

import functools
import gzip
import hashlib
import inspect
import io
import os
import zlib
from pathlib import Path
from typing import Any

from ..errors import TopoevalError

CARMEN = "carmen:"
REAL_2D = "real-2d:"
LOG_SUFFIXES = (".log", ".log.gz")
SNIFF_LINES = 200  # lines without any CARMEN message before a file is called "not a CARMEN log"
# carmen_episode's arguments that the bench sets itself (the others keep their defaults, in the key)
SET_BY_BENCH = ("path", "out", "noise", "noise_options", "seed", "map_resolution", "max_length_m", "progress",
                "chunk_size")


def is_log_scene(scene: str) -> bool:
    return scene.startswith(CARMEN)


def log_path(scene: str) -> Path:
    return Path(scene[len(CARMEN):])


def expand(scenes: tuple[str, ...]) -> tuple[str, ...]:
    """`scenes` with each "real-2d:DIR" replaced by "carmen:DIR/NAME" for every *.log and *.log.gz
    file of DIR, sorted by name; raises ValueError (one line) for a folder that has none."""
    out: list[str] = []
    for scene in scenes:
        if not scene.startswith(REAL_2D):
            out.append(scene)
            continue
        folder = Path(scene[len(REAL_2D):])
        if not folder.is_dir():
            raise ValueError(f"{scene!r}: {folder} is not a folder of CARMEN logs")
        logs = sorted(p for p in folder.iterdir() if p.name.endswith(LOG_SUFFIXES) and p.is_file())
        if not logs:
            raise ValueError(f"{scene!r}: no CARMEN logs (*.log, *.log.gz) in {folder}")
        out += [f"{CARMEN}{p}" for p in logs]
    return tuple(out)


def _text_lines(path: Path):
    with open(path, "rb") as fh:
        gz = fh.read(2) == b"\x1f\x8b"
    raw = gzip.open(path, "rb") if gz else open(path, "rb")
    with io.TextIOWrapper(raw, encoding="utf-8", errors="strict") as text:
        yield from text


def check_log(scene: str) -> None:
    """Raise TopoevalError (one line) unless the scene's file exists and reads as a CARMEN laser log:
    a FLASER line, after nothing but CARMEN messages (PARAM, ODOM, ...) and comments."""
    path = log_path(scene)
    if path.is_dir():
        raise TopoevalError(f"scene {scene!r}: {path} is a folder (for every log in it use {REAL_2D}{path})")
    if not path.is_file():
        raise TopoevalError(f"scene {scene!r}: {path}: file not found")
    other = 0
    try:
        for line in _text_lines(path):
            tok = line.split()
            if not tok or tok[0].startswith("#"):
                continue
            if tok[0] == "FLASER":
                return
            if tok[0].isupper() and tok[0].replace("_", "").isalnum():
                continue
            other += 1
            if other >= SNIFF_LINES:
                break
    except OSError as err:
        if isinstance(err, gzip.BadGzipFile):
            raise TopoevalError(f"scene {scene!r}: {path}: damaged gzip data ({err})") from None
        raise TopoevalError(f"scene {scene!r}: {path}: cannot read it: {err.strerror or err}") from None
    except (EOFError, zlib.error) as err:
        raise TopoevalError(f"scene {scene!r}: {path}: damaged gzip data ({err})") from None
    except UnicodeDecodeError:
        raise TopoevalError(f"scene {scene!r}: {path}: not a CARMEN log (not text)") from None
    raise TopoevalError(f"scene {scene!r}: {path}: not a CARMEN laser log (no FLASER line)")


@functools.lru_cache(maxsize=256)
def _digest(path: str, size: int, mtime_ns: int) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def content_hash(scene: str) -> str:
    """SHA-256 of the log file's bytes (read once per process while the file is unchanged)."""
    path = log_path(scene)
    try:
        st = os.stat(path)
        return _digest(str(path.resolve()), st.st_size, st.st_mtime_ns)
    except OSError as err:
        raise TopoevalError(f"{path}: cannot read the log: {err.strerror or err}") from None


def episode_settings() -> dict[str, Any]:
    """The defaults of carmen_episode's other settings (odometry source, laser height, clock, ...),
    so that a change of any of them makes new episodes."""
    from ..recorded.carmen import carmen_episode

    return {k: p.default for k, p in inspect.signature(carmen_episode).parameters.items()
            if k not in SET_BY_BENCH and p.default is not inspect.Parameter.empty}


def base_name(scene: str) -> str:
    name = log_path(scene).name
    for suffix in (".gz", ".log"):
        name = name[: -len(suffix)] if name.endswith(suffix) and len(name) > len(suffix) else name
    return name


def scene_labels(scenes: tuple[str, ...]) -> dict[str, str]:
    """The name of each scene in tables: a log's base name ("aces-corrected"); logs that share one
    get their folder's name in front ("run2/aces-corrected"), and a number if that is not enough."""
    first = {s: base_name(s) if is_log_scene(s) else s for s in scenes}
    counts: dict[str, int] = {}
    for name in first.values():
        counts[name] = counts.get(name, 0) + 1
    labels: dict[str, str] = {}
    taken = {s for s in scenes if not is_log_scene(s)}
    for s in scenes:
        name = first[s]
        if is_log_scene(s):
            if counts[name] > 1 or name in taken:
                name = f"{log_path(s).resolve().parent.name}/{name}"
            k, stem = 2, name
            while name in taken:
                name, k = f"{stem} ({k})", k + 1
        taken.add(name)
        labels[s] = name
    return labels


def make_log_episode(scene: str, out: Path, *, noise: str, seed: int, map_resolution: float,
                     max_length_m: float | None) -> list[str]:
    """Write the episode of a log at `out`; returns its ClockWarning messages (a re-timed clock),
    for the caller to show once per log. Other warnings are passed on."""
    import warnings

    from ..recorded.carmen import carmen_episode
    from ..recorded.carmen_clock import ClockWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        carmen_episode(log_path(scene), out, noise=noise, seed=seed, map_resolution=map_resolution,
                       max_length_m=max_length_m)
    for w in caught:
        if not issubclass(w.category, ClockWarning):
            warnings.warn(w.message, stacklevel=2)
    return [str(w.message) for w in caught if issubclass(w.category, ClockWarning)]
