"""Evaluation configuration: code defaults <- a YAML/TOML file <- `key=value` overrides.

Every value the paper leaves open has its default here (SPEC.md says which); the resolved
configuration is written into every result.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Literal

import yaml

from ._io import read_text
from .errors import FormatError, TopoevalError

DEFAULT_HEIGHT_SWEEP = (0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0, None)
DEFAULT_DELTA_SWEEP = (0.25, 0.5, 1.0, 2.0, 3.0)


@dataclass(frozen=True)
class EvalConfig:
    """What every metric needs beyond its inputs. Distances in metres, times in seconds."""

    #: coverage: a free cell is covered when visible from a main-component vertex within this radius
    #: (the paper's value is not recoverable; 5 m, the simulated depth range being 8 m)
    coverage_radius: float = 5.0
    #: components with fewer vertices than this are outliers and not counted (paper: <= 3 excluded)
    min_component_size: int = 4
    #: consistency: vertex pairs closer than delta in ground truth are compared (paper's value unknown)
    consistency_delta: float = 1.0
    #: deltas reported in the consistency sweep
    delta_sweep: tuple[float, ...] = DEFAULT_DELTA_SWEEP
    #: navigation: number of sampled start-goal pairs (paper: 1000) and the seed of the sampler
    nav_pairs: int = 1000
    seed: int = 0
    #: inflate obstacles by the robot radius for ground-truth paths and edge checks (off in the paper)
    inflate: bool = False
    robot_radius: float = 0.18
    #: how unknown map cells count for every metric: as obstacles (default) or as free space
    unknown_as: Literal["occupied", "free"] = "occupied"
    #: height thresholding: keep vertices at most this high above the floor (None: keep all)
    height_threshold: float | None = None
    #: floor height in the ground-truth frame, for height thresholding
    floor_z: float = 0.0
    #: thresholds of the height sweep (None = no threshold); "auto" runs it only for 3D graphs
    height_sweep: tuple[float | None, ...] = DEFAULT_HEIGHT_SWEEP
    run_height_sweep: Literal["auto", "always", "never"] = "auto"
    #: ground-truth reconstruction: SE(2) for planar trajectories, SE(3) otherwise ("auto")
    reconstruction: Literal["auto", "se2", "se3"] = "auto"
    #: how far (s) an anchor time may be from a trajectory's span and still match its end pose
    time_tolerance: float = 0.05
    #: vertices outside the map: an input error, or allowed (their edges then count as blocked)
    outside_vertices: Literal["error", "allow"] = "error"
    #: how many worst-consistency pairs the diagnostics list
    worst_pairs: int = 20

    def __post_init__(self) -> None:
        def bad(msg: str) -> TopoevalError:
            return TopoevalError(f"config: {msg}")

        positive = ("coverage_radius", "consistency_delta", "time_tolerance")
        for name in positive:
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise bad(f"{name} must be a positive number, got {v!r}")
        if not (isinstance(self.robot_radius, (int, float)) and self.robot_radius >= 0):
            raise bad(f"robot_radius must be >= 0, got {self.robot_radius!r}")
        for name in ("min_component_size", "nav_pairs", "seed", "worst_pairs"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 0:
                raise bad(f"{name} must be a non-negative integer, got {v!r}")
        choices = {"unknown_as": ("occupied", "free"), "run_height_sweep": ("auto", "always", "never"),
                   "reconstruction": ("auto", "se2", "se3"), "outside_vertices": ("error", "allow")}
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                raise bad(f"{name} must be one of {', '.join(allowed)}, got {getattr(self, name)!r}")
        if self.height_threshold is not None and not isinstance(self.height_threshold, (int, float)):
            raise bad(f"height_threshold must be a number or null, got {self.height_threshold!r}")
        object.__setattr__(self, "delta_sweep", tuple(float(d) for d in self.delta_sweep))
        object.__setattr__(self, "height_sweep", tuple(None if h is None else float(h) for h in self.height_sweep))
        if any(d <= 0 for d in self.delta_sweep):
            raise bad("delta_sweep values must be positive")

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    def replace(self, **changes: Any) -> "EvalConfig":
        return dataclasses.replace(self, **changes)


def config_help() -> list[tuple[str, Any, str]]:
    """(name, default, description) of every configuration value, from the comments above."""
    import inspect

    src = inspect.getsource(EvalConfig)
    docs: dict[str, str] = {}
    pending: list[str] = []
    for line in src.splitlines():
        s = line.strip()
        if s.startswith("#:"):
            pending.append(s[2:].strip())
        elif ":" in s and pending and not s.startswith(("def", "@", '"')):
            docs[s.split(":", 1)[0].strip()] = " ".join(pending)
            pending = []
        elif not s.startswith("#:"):
            pending = [] if s and not s.startswith("#") else pending
    out = []
    for f in fields(EvalConfig):
        default = f.default if f.default is not dataclasses.MISSING else None
        out.append((f.name, list(default) if isinstance(default, tuple) else default, docs.get(f.name, "")))
    # values sharing one comment (nav_pairs/seed, inflate/robot_radius, height_sweep/run_height_sweep)
    last = ""
    for i, (n, d, doc) in enumerate(out):
        if doc:
            last = doc
        else:
            out[i] = (n, d, f"(see above) {last}" if last else "")
    return out


def _coerce(name: str, value: Any) -> Any:
    """Convert a CLI string or file value to the field's type."""
    f = {f.name: f for f in fields(EvalConfig)}.get(name)
    if f is None:
        known = ", ".join(sorted(x.name for x in fields(EvalConfig)))
        raise TopoevalError(f"config: unknown key {name!r} (known: {known})")
    if isinstance(value, str):
        try:
            value = yaml.safe_load(value)
        except yaml.YAMLError:
            pass
    default = f.default
    if isinstance(default, tuple):
        if value is None:
            return ()
        if not isinstance(value, (list, tuple)):
            value = [value]
        return tuple(value)
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise TopoevalError(f"config: {name} must be true or false, got {value!r}")
        return value
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def load_config(path: str | os.PathLike | None = None, overrides: list[str] | dict | None = None) -> EvalConfig:
    """Defaults, updated from a YAML/TOML file (optional), then from `key=value` overrides."""
    values: dict[str, Any] = {}
    if path is not None:
        path = Path(path)
        text = read_text(path, "config file")
        try:
            if path.suffix.lower() == ".toml":
                import tomllib

                data = tomllib.loads(text)
            else:
                data = yaml.safe_load(text)
        except Exception as err:  # yaml.YAMLError, tomllib.TOMLDecodeError
            raise FormatError(f"{path}: malformed config ({str(err).splitlines()[0]})") from None
        data = data or {}
        if not isinstance(data, dict):
            raise FormatError(f"{path}: config must be a mapping of key: value")
        data = data.get("eval", data) if isinstance(data.get("eval"), dict) else data
        for k, v in data.items():
            try:
                values[k] = _coerce(k, v)
            except TopoevalError as err:
                raise TopoevalError(f"{path}: {err}") from None
    items = overrides.items() if isinstance(overrides, dict) else [
        tuple(o.split("=", 1)) if "=" in o else (o, None) for o in (overrides or [])
    ]
    for k, v in items:
        if v is None:
            raise TopoevalError(f"config override {k!r} must look like key=value")
        values[k.strip()] = _coerce(k.strip(), v)
    try:
        return EvalConfig(**values)
    except TypeError as err:
        raise TopoevalError(f"config: {err}") from None
