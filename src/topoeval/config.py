"""Evaluation configuration: code defaults <- a YAML/TOML file <- `key=value` overrides.

Every value the paper leaves open has its default here (docs/methodology.md says which); the resolved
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


#: allowed ranges, (low, high) inclusive, with "open" lows marked by a tuple's third value; beyond
#: them a value is a unit or typing error (and large radii would only make the metrics slow)
_RANGES: dict[str, tuple[float, float, bool]] = {
    "coverage_radius": (0.0, 1000.0, True), "consistency_delta": (0.0, 1000.0, True),
    "robot_radius": (0.0, 10.0, False), "time_tolerance": (0.0, 3600.0, True),
    "height_threshold": (-1000.0, 1000.0, False), "floor_z": (-1e4, 1e4, False),
    "min_component_size": (1, 1_000_000, False), "nav_pairs": (0, 1_000_000, False),
    "seed": (0, 2**32 - 1, False), "worst_pairs": (0, 1_000_000, False),
}
_SWEEP_RANGES = {"delta_sweep": "consistency_delta", "height_sweep": "height_threshold"}
_CHOICES = {"unknown_as": ("occupied", "free"), "run_height_sweep": ("auto", "always", "never"),
            "reconstruction": ("auto", "se2", "se3"), "outside_vertices": ("error", "allow")}


def _number(name: str, v: Any, integer: bool, label: str | None = None) -> float | int:
    """`v` as a finite number within the range of key `name`, or a one-line error naming `label`."""
    low, high, open_low = _RANGES[name]
    name = label or name
    what = "an integer" if integer else "a number"
    if isinstance(v, str):  # "5e0", "1.0e3": YAML 1.1 reads these as strings
        try:
            v = float(v)
        except ValueError:
            raise TopoevalError(f"config: {name} must be {what}, got {v!r}") from None
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise TopoevalError(f"config: {name} must be {what}, got {v!r}")
    if integer and isinstance(v, float):
        if not v.is_integer():
            raise TopoevalError(f"config: {name} must be an integer, got {v!r}")
        v = int(v)
    if not integer:
        v = float(v)
        if not math.isfinite(v):
            raise TopoevalError(f"config: {name} must be a finite number, got {v!r}")
    if not (low < v <= high if open_low else low <= v <= high):
        bracket = "(" if open_low else "["
        fmt = (lambda x: f"{int(x):d}") if integer else (lambda x: f"{x:g}")
        raise TopoevalError(f"config: {name} must be in {bracket}{fmt(low)}, {fmt(high)}], got {v!r}")
    return v


_REGION_WORDS = ("auto", "largest", "all")


def _region(v: Any) -> int | str:
    """A `region` value: one of _REGION_WORDS, a region number >= 1, or a point "x,y" (metres)."""
    bad = TopoevalError(f"config: region must be auto, largest, all, a region number (1 = the largest) or a point "
                        f"x,y in metres, got {v!r}")
    if isinstance(v, str) and v.strip() in _REGION_WORDS:
        return v.strip()
    if isinstance(v, str) and v.strip().isdigit():
        v = int(v.strip())
    if isinstance(v, int) and not isinstance(v, bool):
        if v < 1:
            raise bad
        return v
    if isinstance(v, str):
        v = v.split(",")
    if isinstance(v, (list, tuple)) and len(v) == 2:
        try:
            x, y = (float(c) for c in v)
        except (TypeError, ValueError):
            raise bad from None
        if math.isfinite(x) and math.isfinite(y) and not any(isinstance(c, bool) for c in v):
            return ",".join(repr(c).removesuffix(".0") for c in (x, y))
    raise bad


def _check(name: str, v: Any) -> Any:
    """One configuration value, validated and normalised (see `_RANGES`, `_CHOICES`)."""
    if name in _CHOICES:
        if v not in _CHOICES[name]:
            raise TopoevalError(f"config: {name} must be one of {', '.join(_CHOICES[name])}, got {v!r}")
        return v
    if name in _SWEEP_RANGES:
        if v is None:
            return ()
        if not isinstance(v, (list, tuple)):
            v = [v]
        nullable = name == "height_sweep"
        return tuple(None if (x is None and nullable) else _number(_SWEEP_RANGES[name], x, False, f"{name} value")
                     for x in v)
    if name == "inflate":
        if not isinstance(v, bool):
            raise TopoevalError(f"config: inflate must be true or false, got {v!r}")
        return v
    if name == "height_threshold" and v is None:
        return None
    if name == "region":
        return _region(v)
    if name in _RANGES:
        return _number(name, v, integer=name in ("min_component_size", "nav_pairs", "seed", "worst_pairs"))
    return v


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
    #: the free region coverage and navigation score: auto (those the ground-truth trajectory passes
    #: through; without one the largest, with a warning when there are others), largest, all, a
    #: region number (1 = the largest) or a point "x,y" in metres
    region: int | str = "auto"

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, _check(f.name, getattr(self, f.name)))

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
    """Convert a CLI string or file value to the field's type and check it."""
    if name not in {f.name for f in fields(EvalConfig)}:
        known = ", ".join(sorted(x.name for x in fields(EvalConfig)))
        raise TopoevalError(f"config: unknown key {name!r} (known: {known})")
    if isinstance(value, str):
        try:
            value = yaml.safe_load(value)
        except yaml.YAMLError:
            pass
    return _check(name, value)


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
                values[str(k)] = _coerce(str(k), v)
            except TopoevalError as err:
                raise TopoevalError(f"{path}: {str(err).removeprefix('config: ')}") from None
    label = "override" if isinstance(overrides, dict) else "--set"
    items = overrides.items() if isinstance(overrides, dict) else [
        tuple(o.split("=", 1)) if "=" in o else (o, None) for o in (overrides or [])
    ]
    for k, v in items:
        if v is None:
            raise TopoevalError(f"config override {k!r} must look like key=value")
        try:
            values[str(k).strip()] = _coerce(str(k).strip(), v)
        except TopoevalError as err:
            raise TopoevalError(f"{label} {k}={v}: {str(err).removeprefix('config: ')}") from None
    try:
        return EvalConfig(**values)
    except TypeError as err:
        raise TopoevalError(f"config: {err}") from None
