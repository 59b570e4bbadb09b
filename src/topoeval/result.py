"""Evaluation results: labelled metric values, sweeps and diagnostics, saved as self-describing JSON."""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._io import atomic_write_text, read_text
from .errors import FormatError

RESULT_FORMAT = "topoeval-result"
RESULT_VERSION = 1


@dataclass(frozen=True)
class MetricInfo:
    """What a metric is: its name, unit, which direction is better, and where it comes from."""

    name: str
    label: str
    unit: str
    better: str  # "higher", "lower" or "" (informational)
    description: str
    source: str = "Muravyev et al., IEEE Access 2023"


METRICS: dict[str, MetricInfo] = {}


def register_metric(info: MetricInfo) -> MetricInfo:
    METRICS[info.name] = info
    return info


for _m in (
    MetricInfo("vertices", "Vertices", "count", "", "vertices in the evaluated graph", ""),
    MetricInfo("edges", "Edges", "count", "", "edges in the evaluated graph", ""),
    MetricInfo("components", "Components", "count", "lower", "connected components with more than 3 vertices (methodology: connectivity)"),
    MetricInfo("coverage", "Coverage", "fraction", "higher",
               "share of the trajectory's free regions visible from the main component within R (methodology: connectivity)"),
    MetricInfo("consistency", "Consistency", "fraction", "higher",
               "mean of min(d, d~)/d~ over vertex pairs closer than delta in ground truth (methodology: consistency)"),
    MetricInfo("consistency_pairs", "Consistency pairs", "count", "", "vertex pairs the consistency averages over", ""),
    MetricInfo("p_obstacle", "P_obstacle", "fraction", "lower", "share of edges crossing an obstacle cell (methodology: safety)"),
    MetricInfo("success", "Success", "fraction", "higher",
               "share of start-goal pairs whose shortest graph path is obstacle-free (methodology: navigation)"),
    MetricInfo("spl", "SPL", "fraction", "higher", "success weighted by true / travelled path length (methodology: navigation)"),
    MetricInfo("success_strict", "Success (strict)", "fraction", "higher",
               "Success that also needs free straight legs start->u and v->goal (methodology: navigation)"),
    MetricInfo("spl_strict", "SPL (strict)", "fraction", "higher", "SPL of the strict variant (methodology: navigation)"),
):
    register_metric(_m)


def _jsonable(o: Any) -> Any:
    if isinstance(o, dict):
        return {str(k): _jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_jsonable(v) for v in o]
    if isinstance(o, np.ndarray):
        return _jsonable(o.tolist())
    if isinstance(o, np.generic):
        return _jsonable(o.item())
    if isinstance(o, float) and not math.isfinite(o):
        return None if math.isnan(o) else ("inf" if o > 0 else "-inf")
    return o


@dataclass
class EvalResult:
    """Values of every metric for one graph, with the sweeps, diagnostics and what produced them.

    `details` holds arrays for plotting (positions, per-edge flags, coverage mask, pairs); it is not
    saved.
    """

    values: dict[str, float]
    sweeps: dict[str, list[dict]] = field(default_factory=dict)
    diagnostics: dict[str, Any] = field(default_factory=dict)
    config: dict[str, Any] = field(default_factory=dict)
    inputs: dict[str, Any] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)
    version: str = ""
    details: dict[str, Any] = field(default_factory=dict, repr=False)

    def __getitem__(self, name: str) -> float:
        return self.values[name]

    def table(self) -> list[tuple[str, float, str, str]]:
        """(label, value, unit, better-is) rows in registry order."""
        rows = []
        for name, info in METRICS.items():
            if name in self.values:
                rows.append((info.label, self.values[name], info.unit, info.better))
        return rows

    def to_dict(self) -> dict[str, Any]:
        metrics = {
            name: {"value": self.values[name], "unit": METRICS[name].unit, "better": METRICS[name].better,
                   "description": METRICS[name].description}
            for name in METRICS if name in self.values
        }
        return _jsonable({
            "format": RESULT_FORMAT, "result_version": RESULT_VERSION, "topoeval_version": self.version,
            "inputs": self.inputs, "config": self.config, "seed": self.config.get("seed"),
            "metrics": metrics, "sweeps": self.sweeps, "diagnostics": self.diagnostics, "timings_s": self.timings,
        })

    def save(self, path: str | os.PathLike) -> Path:
        path = Path(path)
        atomic_write_text(path, json.dumps(self.to_dict(), indent=1) + "\n")
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> "EvalResult":
        path = Path(path)
        try:
            d = json.loads(read_text(path, "result file"))
        except json.JSONDecodeError as err:
            raise FormatError(f"{path}: malformed result JSON ({err.msg} at line {err.lineno})") from None
        if not isinstance(d, dict) or d.get("format") != RESULT_FORMAT:
            raise FormatError(f"{path}: not a topoeval result file")

        def num(v: Any) -> float:
            return {"inf": math.inf, "-inf": -math.inf, None: math.nan}.get(v, v) if not isinstance(v, (int, float)) else v

        return cls(values={k: num(v["value"]) for k, v in d["metrics"].items()}, sweeps=d.get("sweeps", {}),
                   diagnostics=d.get("diagnostics", {}), config=d.get("config", {}), inputs=d.get("inputs", {}),
                   timings=d.get("timings_s", {}), version=d.get("topoeval_version", ""))
