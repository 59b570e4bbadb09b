"""The results folder: stage outputs stored under a key of their inputs, case records, outputs.

    results/
      spec.json                 the resolved benchmark (config, versions, seeds)
      cache/episodes/*.episode  simulated episodes, one per (scene, seed, sensor, noise, length)
                                and episodes of recorded logs, one per (log content, seed, noise, length)
      cache/graphs/*.json       mapper outputs, one per (episode, method, parameters, poses)
      cache/ground_truth/*.npz  scored region and navigation pairs, one per (episode, the settings they use)
      cache/evals/*.json        evaluation results, one per (graph, evaluation config)
      cache/overlays/*.png      graph overlays, beside their evaluation
      cases/*.json              one record per case: status, keys, values or the error
      summary.*, tables/, figures/, report.html
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

from .._io import atomic_write_text, remove_stale_temp
from ..errors import TopoevalError


def key_of(*parts: Any) -> str:
    """A stable short hash of JSON-serialisable inputs."""
    text = json.dumps(parts, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def safe(name: str) -> str:
    """A file-name-safe form of a scene or method name."""
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name)[:80]


def unique_name(name: str) -> str:
    """`safe(name)`, with a short hash of `name` when `safe` had to change it, so that two names
    never share a file name (a/b_c and a_b/c, KIND:1 and KIND_1)."""
    s = safe(name)
    return s if s == name else f"{s[:64]}-{key_of(name)[:8]}"


def method_label(method: str) -> str:
    """The case-id part of a method: its name, or for 'graphs:DIR' the folder's name and a hash of
    its path (r1/run and r2/run are different methods)."""
    if method.startswith("graphs:"):
        folder = os.path.normpath(method[7:])
        return f"graphs-{safe(Path(folder).name)[:48]}-{key_of('graphs', folder)[:8]}"
    return unique_name(method)


def precomputed_digest(method: str, scene: str, condition: str) -> str:
    """A hash of the names and contents of a 'graphs:DIR' method's files for one case
    (DIR/<scene>/<condition>.*), so that an edited graph or trajectory is evaluated again."""
    folder = Path(method.split(":", 1)[1]) / scene
    h = hashlib.sha256()
    for p in sorted(folder.glob(f"{condition}.*")) if folder.is_dir() else []:
        h.update(p.name.encode() + b"\0")
        try:
            with open(p, "rb") as fh:
                for block in iter(lambda: fh.read(1 << 20), b""):
                    h.update(block)
        except OSError:
            h.update(b"unreadable")  # the stage's own reader reports it
        h.update(b"\0")
    return h.hexdigest()[:16]


OUTPUTS = ("spec.json", "summary.csv", "summary.md", "summary.tex", "failures.md", "report.html")
SUBFOLDERS = ("cache", "cases", "tables", "figures")


class Store:
    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)

    def _folder(self, folder: Path) -> Path:
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise TopoevalError(f"{folder}: cannot create the folder: {err.strerror or err}") from None
        return folder

    def path(self, kind: str, name: str) -> Path:
        return self._folder(self.root / "cache" / kind) / name

    def case_path(self, case_id: str) -> Path:
        return self._folder(self.root / "cases") / f"{case_id}.json"

    def write_json(self, path: Path, obj: Any) -> None:
        atomic_write_text(path, json.dumps(obj, indent=1, default=str) + "\n")

    def read_json(self, path: Path) -> Any | None:
        try:
            return json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            return None

    def remove_stale_temps(self) -> int:
        """Delete the temporary files of writes that a kill interrupted (hidden files in the
        store's folders, and those of the outputs beside them); returns how many."""
        n = sum(remove_stale_temp(self.root / name) for name in OUTPUTS)
        for sub in SUBFOLDERS:
            folder = self.root / sub
            if not folder.is_dir():
                continue
            for p in [*folder.rglob(".*"), *folder.rglob("*.tmp")]:
                try:
                    if p.is_file():
                        p.unlink()
                        n += 1
                except OSError:  # a file we cannot remove is reported when its folder is written
                    pass
        return n
