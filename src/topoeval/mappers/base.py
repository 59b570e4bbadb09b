"""What every mapper shares: the frame it is fed, the base class, its error, documented parameters.

A mapper is configured once (a frozen dataclass of parameters), fed an episode's frames one at a
time, and can return its graph of locations at any time. It sees only what a robot would: the
timestamp, the pose it is allowed to use (odometry, or ground truth when run with `poses="gt"`),
the point cloud and the scan. Every vertex it returns carries the time of the pose it was anchored
to, so that its ground-truth position can be reconstructed (docs/methodology.md, "Ground-truth positions").
"""

from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from ..errors import TopoevalError
from ..graph import TopoGraph


class MapperError(TopoevalError):
    """A mapper was misconfigured, or failed on a frame."""


@dataclass(frozen=True, eq=False)
class MapperFrame:
    """One step as a mapper sees it.

    timestamp: seconds.
    pose: (7,) float64 (x, y, z, qx, qy, qz, qw), metres, body to world: odometry, or ground truth
        when the mapper is run with ground-truth poses. z is the height of the floor under the robot.
    points: (K, 3) float32 metres in the robot frame (x forward, y left, z up from the floor).
    scan: (B,) float32 ranges in metres (inf for no return), or None without a scanning sensor.
    scan_angles: (B,) beam angles in radians (counter-clockwise from x), or None.
    """

    timestamp: float
    pose: np.ndarray
    points: np.ndarray
    scan: np.ndarray | None = None
    scan_angles: np.ndarray | None = None

    def planar(self) -> tuple[float, float, float, float]:
        """(x, y, yaw, floor z) of the pose; roll and pitch are ignored (a ground robot)."""
        x, y, z, qx, qy, qz, qw = (float(v) for v in self.pose)
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        return x, y, yaw, z

    def world_points(self) -> np.ndarray:
        """(K, 3) float64 points in the world frame (z above the world origin)."""
        x, y, yaw, z = self.planar()
        c, s = math.cos(yaw), math.sin(yaw)
        p = np.asarray(self.points, dtype=np.float64)
        out = np.empty_like(p)
        out[:, 0] = x + c * p[:, 0] - s * p[:, 1]
        out[:, 1] = y + s * p[:, 0] + c * p[:, 1]
        out[:, 2] = z + p[:, 2]
        return out


def param(default: Any, doc: str) -> Any:
    """A parameter field with its documentation (shown by `topoeval methods --params`)."""
    return field(default=default, metadata={"doc": doc})


@dataclass(frozen=True)
class NoParams:
    """A mapper without parameters."""


def describe_params(params_type: type) -> list[tuple[str, Any, str]]:
    """(name, default, doc) of each parameter of a parameter dataclass."""
    out = []
    for f in dataclasses.fields(params_type):
        default = f.default if f.default is not dataclasses.MISSING else None
        out.append((f.name, default, f.metadata.get("doc", "")))
    return out


def check(condition: bool, what: str) -> None:
    """Raise a MapperError saying `what` unless `condition` holds (parameter validation)."""
    if not condition:
        raise MapperError(what)


class Mapper:
    """Base class of mappers: subclass, set the class attributes, implement `update` and `graph`.

    name: the registry key; description: one line for `topoeval methods`; Params: the frozen
    dataclass of parameters, with documented defaults (`param`); positions_from_ground_truth: the
    mapper has no positions of its own (e.g. appearance-only), so `run_mapper` gives its vertices
    their ground-truth positions at their anchor times.
    """

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    Params: ClassVar[type] = NoParams
    positions_from_ground_truth: ClassVar[bool] = False

    def __init__(self, params: Any = None, **overrides: Any) -> None:
        self.params = make_params(type(self), params, overrides)

    def update(self, frame: MapperFrame) -> None:
        """Take in one frame."""
        raise NotImplementedError

    def graph(self) -> TopoGraph:
        """The current graph; every vertex has its anchor time."""
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.params!r})"


def make_params(cls: type, params: Any, overrides: dict[str, Any]) -> Any:
    """The mapper's Params from an instance or mapping, with `overrides`; unknown names are errors."""
    ptype = cls.Params
    label = cls.name or cls.__name__
    if params is None:
        values: dict[str, Any] = {}
    elif isinstance(params, ptype):
        values = dataclasses.asdict(params)
    elif isinstance(params, dict):
        values = dict(params)
    else:
        raise MapperError(f"mapper {label!r}: params must be a {ptype.__name__} or a mapping, got {type(params).__name__}")
    values.update(overrides)
    known = [f.name for f in dataclasses.fields(ptype)]
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise MapperError(f"mapper {label!r} has no parameter(s) {', '.join(unknown)} "
                          f"(parameters: {', '.join(known) or 'none'})")
    hints = typing.get_type_hints(ptype)
    values = {k: coerce(v, hints.get(k), f"mapper {label!r} parameter {k}") for k, v in values.items()}
    try:
        return ptype(**values)
    except MapperError as err:
        raise MapperError(f"mapper {label!r}: {err}") from None
    except (TypeError, ValueError) as err:
        raise MapperError(f"mapper {label!r}: {err}") from None


def coerce(value: Any, hint: Any, what: str) -> Any:
    """A parameter value converted to its declared type (strings from the command line included)."""
    if hint is None:
        return value
    origin = typing.get_origin(hint)
    args = [a for a in typing.get_args(hint) if a is not type(None)]
    if origin is typing.Union or type(hint).__name__ == "UnionType":
        if value is None or (isinstance(value, str) and value.strip().lower() in ("none", "null", "")):
            return None
        return coerce(value, args[0], what)
    if origin is typing.Literal:
        if value not in typing.get_args(hint):
            raise MapperError(f"{what} must be one of {', '.join(map(str, typing.get_args(hint)))}, got {value!r}")
        return value
    try:
        if hint is bool:
            if isinstance(value, str):
                low = value.strip().lower()
                if low in ("1", "true", "yes", "on"):
                    return True
                if low in ("0", "false", "no", "off"):
                    return False
                raise ValueError(value)
            if not isinstance(value, (bool, np.bool_)):
                raise ValueError(value)
            return bool(value)
        if hint is int:
            if isinstance(value, bool) or (isinstance(value, float) and not value.is_integer()):
                raise ValueError(value)
            return int(value)
        if hint is float:
            if isinstance(value, bool):
                raise ValueError(value)
            return float(value)
        if hint is str:
            return str(value)
    except (TypeError, ValueError):
        raise MapperError(f"{what}: cannot read {value!r} as {hint.__name__}") from None
    return value
