"""The results folder: stage outputs stored under a key of their inputs, case records, outputs.

    results/
      spec.json                 the resolved benchmark (config, versions, seeds)
      cache/episodes/*.episode  simulated episodes, one per (scene, seed, sensor, noise, length)
      cache/graphs/*.json       mapper outputs, one per (episode, method, parameters, poses)
      cache/evals/*.json        evaluation results, one per (graph, evaluation config)
      cache/overlays/*.png      graph overlays, beside their evaluation
      cases/*.json              one record per case: status, keys, values or the error
      summary.*, tables/, figures/, report.html
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from .._io import atomic_write_text


def key_of(*parts: Any) -> str:
    """A stable short hash of JSON-serialisable inputs."""
    text = json.dumps(parts, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def safe(name: str) -> str:
    """A file-name-safe form of a scene or method name."""
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name)[:80]


class Store:
    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)

    def path(self, kind: str, name: str) -> Path:
        p = self.root / "cache" / kind / name
        p.parent.mkdir(parents=True, exist_ok=True)
        return p

    def case_path(self, case_id: str) -> Path:
        p = self.root / "cases" / f"{case_id}.json"
        p.parent.mkdir(parents=True, exist_ok=True)
        return p

    def write_json(self, path: Path, obj: Any) -> None:
        atomic_write_text(path, json.dumps(obj, indent=1, default=str) + "\n")

    def read_json(self, path: Path) -> Any | None:
        try:
            return json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            return None
