"""What a benchmark run covers: scenes x methods x conditions x seeds, and every setting of its stages."""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .._io import read_text
from ..config import EvalConfig, load_config
from ..errors import FormatError, TopoevalError

CONDITIONS = ("gt", "paper")  # ground-truth poses; odometry with the paper's noise
# quick runs cut suite-v2's routes shorter than suite-v1's tours (QUICK_MAX_LENGTH_M): its exploration
# routes turn more, so 20 m there are about as many poses as 40 m of suite-v1
QUICK_LENGTH_M = {"suite-v2": 20.0}


@dataclass(frozen=True)
class BenchSpec:
    """A benchmark: every case is (scene, method, condition, seed).

    scenes: scene names (suite names, "KIND:SEED", mesh or map files, "carmen:LOG" for a recorded
    CARMEN log; "real-2d:DIR" is expanded to every *.log / *.log.gz log in DIR); methods: registered mapper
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
    suite: str = "suite-v2"  # whose scenes are the default ones; explicit `scenes` win

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if f.name in CHECKS:
                object.__setattr__(self, f.name, checked(f.name, getattr(self, f.name), "bench"))
        if not isinstance(self.eval, EvalConfig):
            raise TopoevalError(f"bench: eval must be an EvalConfig, got {type(self.eval).__name__}")

    def to_dict(self) -> dict[str, Any]:
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["eval"] = self.eval.to_dict()
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    def cases(self) -> list[tuple[str, str, str, int]]:
        return [(s, m, c, seed) for s in self.scenes for m in self.methods for c in self.conditions for seed in self.seeds]


# --- settings: each is checked, and normalised, before any work -------------------------------
MAX_SEED = 2**63 - 1
RESOLUTION_RANGE = (0.01, 1.0)  # metres per cell of the ground-truth map


def _names(value: Any) -> tuple[str, ...]:
    names = [value] if isinstance(value, str) else value
    if not isinstance(names, (list, tuple)) or not names:
        raise ValueError(f"must be a non-empty list of names, got {value!r}")
    for n in names:
        if not isinstance(n, str) or not n.strip():
            raise ValueError(f"must be a list of names, got {n!r} in it")
    dup = next((n for i, n in enumerate(names) if n in names[:i]), None)
    if dup is not None:
        raise ValueError(f"lists {dup!r} twice")
    return tuple(names)


def _scenes(value: Any) -> tuple[str, ...]:
    """Scene names, with each "real-2d:DIR" expanded to the CARMEN logs in DIR (see bench.recorded)."""
    from .recorded import expand

    names = expand(_names(value))
    dup = next((n for i, n in enumerate(names) if n in names[:i]), None)
    if dup is not None:
        raise ValueError(f"lists {dup!r} twice")
    return names


def _conditions(value: Any) -> tuple[str, ...]:
    names = _names(value)
    bad = [c for c in names if c not in CONDITIONS]
    if bad:
        raise ValueError(f"has unknown condition {bad[0]!r} (known: {', '.join(CONDITIONS)})")
    return names


def _seeds(value: Any) -> tuple[int, ...]:
    seeds = [value] if isinstance(value, int) and not isinstance(value, bool) else value
    if not isinstance(seeds, (list, tuple)) or not seeds:
        raise ValueError(f"must be a non-empty list of integers, got {value!r}")
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s <= MAX_SEED:
            raise ValueError(f"takes integers from 0 to 2^63-1, got {s!r}")
    dup = next((s for i, s in enumerate(seeds) if s in seeds[:i]), None)
    if dup is not None:
        raise ValueError(f"lists {dup} twice")
    return tuple(int(s) for s in seeds)


def _number(value: Any) -> float:
    """A finite float from a number or a numeric string (YAML reads 1e3 as a string)."""
    if isinstance(value, bool):
        raise ValueError
    if isinstance(value, str):
        value = value.strip()
    x = float(value)  # TypeError, ValueError for anything else
    if not math.isfinite(x):
        raise ValueError
    return x


def _max_length(value: Any) -> float | None:
    if value is None:
        return None
    try:
        x = _number(value)
    except (TypeError, ValueError):
        x = math.nan
    if not x > 0:
        raise ValueError(f"must be a positive number of metres, got {value!r}")
    return x


def _resolution(value: Any) -> float:
    lo, hi = RESOLUTION_RANGE
    try:
        x = _number(value)
    except (TypeError, ValueError):
        x = math.nan
    if not lo <= x <= hi:
        raise ValueError(f"must be a number of metres per cell from {lo:g} to {hi:g}, got {value!r}")
    return x


def _choice(names: Any, what: str) -> Any:
    def check(value: Any) -> str:
        known = names()
        if not isinstance(value, str) or value not in known:
            raise ValueError(f"must be a {what} ({', '.join(known)}), got {value!r}")
        return value

    return check


def _sensors() -> list[str]:
    from ..sim import SENSORS

    return SENSORS.names()


def _noises() -> list[str]:
    from ..sim import NOISE

    return NOISE.names()


def _suites() -> list[str]:
    from ..scenes.suite import SUITES

    return list(SUITES)


def _bool(value: Any) -> bool:
    if not isinstance(value, bool):
        raise ValueError(f"must be true or false, got {value!r}")
    return value


def _method_params(value: Any) -> dict[str, dict[str, Any]]:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ValueError(f"must map a method to its parameters, got {value!r}")
    for method, params in value.items():
        if not isinstance(method, str):
            raise ValueError(f"must map method names to parameters, got the key {method!r}")
        if params is not None and not isinstance(params, dict):
            raise ValueError(f"of {method!r} must be a mapping of parameter: value, got {params!r}")
    return {m: dict(p or {}) for m, p in value.items()}


CHECKS = {
    "scenes": _scenes, "methods": _names, "conditions": _conditions, "seeds": _seeds,
    "sensor": _choice(_sensors, "simulated sensor"), "noise": _choice(_noises, "odometry noise model"),
    "max_length_m": _max_length, "map_resolution": _resolution, "method_params": _method_params, "overlays": _bool,
    "suite": _choice(_suites, "scene suite"),
}


def checked(key: str, value: Any, where: str) -> Any:
    """`value` of the setting `key`, normalised, or a one-line error: "<where>: <key> must be ..."
    (`where` a file or "bench"), or "<option> must be ..." when `where` is a command-line option."""
    try:
        return CHECKS[key](value)
    except ValueError as err:
        raise TopoevalError(f"{where} {err}" if where.startswith("--") else f"{where}: {key} {err}") from None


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
    suite: str | None = None,
) -> BenchSpec:
    """The default benchmark (or the quick profile), updated from a YAML file and the arguments.

    The file may hold `suite` (whose scenes run when `scenes` is not given), `scenes`, `methods`, `conditions`, `seeds`, `sensor`, `noise`,
    `max_length_m`, `map_resolution`, `method_params` (method -> parameters), `overlays` and an
    `eval` mapping (see `topoeval config`); command-line arguments win over the file. Every setting
    is checked here, before any work: an error names the file (or the command-line option) and the
    key.
    """
    from ..scenes import QUICK_MAX_LENGTH_M, list_scenes

    values: dict[str, Any] = {}
    data: dict[str, Any] = {}
    eval_file: Path | None = None
    if config_file is not None:
        path = Path(config_file)
        data = _read_config(path)
        for key, value in data.items():
            if key in CHECKS:
                values[key] = checked(key, value, str(path))
        if data.get("eval") is not None:
            if not isinstance(data["eval"], dict):
                raise FormatError(f"{path}: eval must be a mapping of evaluation settings (see `topoeval config`)")
            eval_file = path
    profile = "quick" if quick else "full"
    if suite is not None:
        values["suite"] = checked("suite", suite, "--suite")
    values.setdefault("suite", BenchSpec.suite)
    values.setdefault("scenes", list_scenes(profile, suite=values["suite"]))
    if quick:
        values.setdefault("max_length_m", QUICK_LENGTH_M.get(values["suite"], QUICK_MAX_LENGTH_M))
    for key, option, value in (("scenes", "--scene", scenes), ("methods", "--method", methods),
                               ("conditions", "--condition", conditions), ("seeds", "--seed", seeds)):
        if value:
            values[key] = checked(key, list(value), option)
    for key, option, value in (("max_length_m", "--max-length", max_length_m), ("sensor", "--sensor", sensor)):
        if value is not None:
            values[key] = checked(key, value, option)
    if "methods" not in values:
        values["methods"] = list(default_methods())
    ev = load_config(eval_file, overrides or [])
    stated = set(data.get("eval") or ()) | {o.split("=", 1)[0].strip() for o in overrides or []}
    if "outside_vertices" not in stated:
        # a mapper placing vertices outside the building is a failure to score, not a user error
        ev = ev.replace(outside_vertices="allow")
    values["eval"] = ev
    values["profile"] = profile
    spec = BenchSpec(**values)
    validate(spec, str(config_file) if config_file is not None else "bench")
    return spec


def _read_config(path: Path) -> dict[str, Any]:
    try:
        data = yaml.safe_load(read_text(path, "bench config"))
    except yaml.YAMLError as err:
        raise FormatError(f"{path}: malformed YAML ({str(err).splitlines()[0]})") from None
    data = {} if data is None else data
    if not isinstance(data, dict):
        raise FormatError(f"{path}: a bench config is a mapping of setting: value")
    known = sorted(set(CHECKS) | {"eval"})
    unknown = sorted(str(k) for k in data if k not in known)
    if unknown:
        raise FormatError(f"{path}: unknown bench setting {unknown[0]!r} (known: {', '.join(known)})")
    return data


def validate(spec: BenchSpec, where: str = "bench") -> None:
    """Refuse unknown scenes and methods, and parameters a method does not have, before any work.

    where: the config file (or "bench"), named in the error of a `method_params` entry.
    """
    from ..mappers.base import make_params
    from ..mappers.registry import mapper_class
    from ..scenes.suite import scene_spec
    from .recorded import LOG_SUFFIXES, check_log, is_log_scene
    from .store import method_label

    for scene in spec.scenes:
        if is_log_scene(scene):
            check_log(scene)
        elif scene.endswith(LOG_SUFFIXES) and Path(scene).is_file():
            raise TopoevalError(f"scene {scene!r}: a CARMEN log is given as carmen:{scene}")
        elif not Path(scene).is_file() and scene_spec(scene).seed < 0:
            raise TopoevalError(f"scene {scene!r}: the seed after ':' must not be negative")
    labels: dict[str, str] = {}
    for method in spec.methods:
        if method.startswith("graphs:"):
            if not Path(method[7:]).is_dir():
                raise TopoevalError(f"{method[7:]}: folder of precomputed graphs not found")
        else:
            mapper_class(method)
        other = labels.setdefault(method_label(method), method)
        if other != method:
            raise TopoevalError(f"methods {other!r} and {method!r} are the same method")
    for method, params in spec.method_params.items():
        if method not in spec.methods:
            raise TopoevalError(f"{where}: method_params names {method!r}, which is not among the methods")
        if method.startswith("graphs:"):
            if params:
                raise TopoevalError(f"{where}: method_params of {method!r}: precomputed graphs take no parameters")
            continue
        try:
            make_params(mapper_class(method), params, {})
        except TopoevalError as err:
            raise TopoevalError(f"{where}: method_params: {err}") from None
