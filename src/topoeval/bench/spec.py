"""What a benchmark run covers: scenes x methods x conditions x seeds, and every setting of its stages."""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .._io import read_text
from ..config import EvalConfig, load_config
from ..errors import FormatError, TopoevalError

CONDITIONS = ("gt", "paper")  # ground-truth poses; odometry with the paper's noise


@dataclass(frozen=True)
class BenchSpec:
    """A benchmark: every case is (scene, method, condition, seed).

    scenes: scene names (suite names, "KIND:SEED", mesh or map files); methods: registered mapper
    names, dotted paths "module:Class", or "graphs:DIR" for precomputed graph files
    (DIR/<scene>/<condition>.<any graph format>, optionally DIR/<scene>/<condition>.tum for the
    method's own trajectory). conditions: "gt" feeds the mapper ground-truth poses, "paper" the
    odometry with the paper's noise (the same episode serves both).
    """

    scenes: tuple[str, ...]
    methods: tuple[str, ...]
    conditions: tuple[str, ...] = CONDITIONS
    seeds: tuple[int, ...] = (0,)
    sensor: str = "panoramic"
    noise: str = "paper"
    max_length_m: float | None = None
    map_resolution: float = 0.05
    method_params: dict[str, dict[str, Any]] = field(default_factory=dict)
    eval: EvalConfig = field(default_factory=EvalConfig)
    overlays: bool = True
    profile: str = "full"

    def __post_init__(self) -> None:
        if not self.scenes:
            raise TopoevalError("bench: no scenes")
        if not self.methods:
            raise TopoevalError("bench: no methods")
        bad = [c for c in self.conditions if c not in CONDITIONS]
        if bad:
            raise TopoevalError(f"bench: unknown condition {bad[0]!r} (known: {', '.join(CONDITIONS)})")
        for name in ("scenes", "methods", "conditions", "seeds"):
            object.__setattr__(self, name, tuple(getattr(self, name)))

    def to_dict(self) -> dict[str, Any]:
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["eval"] = self.eval.to_dict()
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    def cases(self) -> list[tuple[str, str, str, int]]:
        return [(s, m, c, seed) for s in self.scenes for m in self.methods for c in self.conditions for seed in self.seeds]


def default_methods() -> tuple[str, ...]:
    from ..mappers import list_mappers

    return tuple(name for name, _ in list_mappers())


def make_spec(
    *,
    quick: bool = False,
    scenes: list[str] | None = None,
    methods: list[str] | None = None,
    conditions: list[str] | None = None,
    seeds: list[int] | None = None,
    config_file: str | os.PathLike | None = None,
    overrides: list[str] | None = None,
    max_length_m: float | None = None,
    sensor: str | None = None,
) -> BenchSpec:
    """The default benchmark (or the quick profile), updated from a YAML file and the arguments.

    The file may hold `scenes`, `methods`, `conditions`, `seeds`, `sensor`, `max_length_m`,
    `map_resolution`, `method_params` (method -> parameters), `overlays` and an `eval` mapping
    (see `topoeval config`); command-line arguments win over the file.
    """
    from ..scenes import QUICK_MAX_LENGTH_M, list_scenes

    values: dict[str, Any] = {}
    data: dict[str, Any] = {}
    eval_file: Path | None = None
    if config_file is not None:
        path = Path(config_file)
        try:
            data = yaml.safe_load(read_text(path, "bench config"))
        except yaml.YAMLError as err:
            raise FormatError(f"{path}: malformed YAML ({str(err).splitlines()[0]})") from None
        data = data or {}
        if not isinstance(data, dict):
            raise FormatError(f"{path}: a bench config is a mapping")
        known = {f.name for f in dataclasses.fields(BenchSpec)} - {"profile"}
        unknown = set(data) - known
        if unknown:
            raise FormatError(f"{path}: unknown bench setting {sorted(unknown)[0]!r} (known: {', '.join(sorted(known))})")
        values.update(data)
        if "eval" in data:
            eval_file = path
    profile = "quick" if quick else "full"
    values.setdefault("scenes", list_scenes("quick" if quick else "full"))
    if quick:
        values.setdefault("max_length_m", QUICK_MAX_LENGTH_M)
    for key, value in (("scenes", scenes), ("methods", methods), ("conditions", conditions), ("seeds", seeds),
                       ("max_length_m", max_length_m), ("sensor", sensor)):
        if value:
            values[key] = value
    if "methods" not in values:
        values["methods"] = list(default_methods())
    ev = load_config(eval_file, overrides or []) if eval_file else load_config(None, overrides or [])
    stated = set((data.get("eval") or {}) if config_file is not None else ()) | {o.split("=", 1)[0].strip() for o in overrides or []}
    if "outside_vertices" not in stated:
        # a mapper placing vertices outside the building is a failure to score, not a user error
        ev = ev.replace(outside_vertices="allow")
    values["eval"] = ev
    values["profile"] = profile
    try:
        spec = BenchSpec(**values)
    except TypeError as err:
        raise TopoevalError(f"bench config: {err}") from None
    validate(spec)
    return spec


def validate(spec: BenchSpec) -> None:
    """Refuse unknown scenes and methods before any work starts."""
    from ..mappers.registry import mapper_class
    from ..scenes.suite import scene_spec

    for scene in spec.scenes:
        if not Path(scene).is_file():
            scene_spec(scene)
    for method in spec.methods:
        if method.startswith("graphs:"):
            if not Path(method[7:]).is_dir():
                raise TopoevalError(f"{method[7:]}: folder of precomputed graphs not found")
        else:
            mapper_class(method)
    for method in spec.method_params:
        if method not in spec.methods:
            raise TopoevalError(f"method_params names {method!r}, which is not among the methods")
