"""Odometry noise models, registered by name, and the integration of noisy odometry.

Odometry is modelled as the robot's local motion between consecutive poses (forward, lateral,
turn), measured with an error on the velocities: a model gives per-increment biases
(b_v in m/s on the forward speed, b_w in rad/s on the turn rate) which are added as b * dt to the
increments before they are chained from the ground-truth start pose. With zero biases the
integrated trajectory is the reference one.

Presets (docs/methodology.md, "Protocol"): `paper` draws b_v ~ N(0, 0.0075), b_w ~ N(0, 0.015)
every 10 s and holds them in between; `white` redraws them at every step; `none` adds nothing.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from ..errors import InputError
from .poses import wrap_angle
from .registry import Registry


class NoiseModel(Protocol):
    def perturb(self, increments: np.ndarray, timestamps: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(N-1, 3) measured motions (forward m, lateral m, turn rad) from the true ones between N timestamps."""
        ...

    def describe(self) -> dict[str, Any]: ...


NOISE: Registry[NoiseModel] = Registry("noise model")


@NOISE.register("none", help="Exact odometry (the reference poses)")
@dataclass(frozen=True)
class NoNoise:
    """No odometry error."""

    def perturb(self, increments: np.ndarray, timestamps: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        return np.array(increments, dtype=np.float64)

    def describe(self) -> dict[str, Any]:
        return {"model": "none", "options": {}}


@NOISE.register("white", hold_s=0.0, help="Gaussian velocity noise redrawn at every step")
@NOISE.register("paper", help="Gaussian velocity biases redrawn every 10 s and held (the paper's model)")
@dataclass(frozen=True)
class VelocityBias:
    """Gaussian biases on the forward speed and the turn rate, held piecewise constant.

    sigma_v: standard deviation of the speed bias, m/s. sigma_w: of the turn-rate bias, rad/s.
    hold_s: seconds each draw is held (blocks start at the first timestamp); 0 redraws every step.
    moving_only: add the biases only on increments where the reference pose changes (a robot
    standing still reads no motion); off by default, as the model states no such exception.
    """

    sigma_v: float = 0.0075
    sigma_w: float = 0.015
    hold_s: float = 10.0
    moving_only: bool = False

    def __post_init__(self) -> None:
        for key in ("sigma_v", "sigma_w", "hold_s"):
            v = getattr(self, key)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{key} must be a non-negative number, got {v!r}")

    def biases(self, timestamps: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(N-1, 2) biases (b_v m/s, b_w rad/s) of the increments between N timestamps."""
        t = np.asarray(timestamps, dtype=np.float64)
        n = max(len(t) - 1, 0)
        if n == 0:
            return np.zeros((0, 2))
        if self.hold_s > 0:
            block = np.floor((t[:-1] - t[0]) / self.hold_s).astype(np.int64)
        else:
            block = np.arange(n)
        draws = rng.standard_normal((int(block[-1]) + 1, 2)) * np.array([self.sigma_v, self.sigma_w])
        return draws[block]

    def perturb(self, increments: np.ndarray, timestamps: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        inc = np.array(increments, dtype=np.float64).reshape(-1, 3)
        b = self.biases(timestamps, rng)
        if self.moving_only:
            moving = (np.hypot(inc[:, 0], inc[:, 1]) > 1e-9) | (np.abs(inc[:, 2]) > 1e-9)
            b = b * moving[:, None]
        dt = np.diff(np.asarray(timestamps, dtype=np.float64))
        inc[:, 0] += b[:, 0] * dt
        inc[:, 2] += b[:, 1] * dt
        return inc

    def describe(self) -> dict[str, Any]:
        return {"model": "velocity_bias", "options": dataclasses.asdict(self)}


def list_noise_models() -> list[str]:
    return NOISE.names()


def get_noise_model(name: str, **options: Any) -> NoiseModel:
    """The registered noise model `name` with its options overridden by `options`."""
    return NOISE.create(name, **options)


def local_increments(xy_yaw: np.ndarray) -> np.ndarray:
    """(N, 3) planar poses -> (N-1, 3) motions (forward, lateral, turn) in each previous pose's frame."""
    p = np.asarray(xy_yaw, dtype=np.float64).reshape(-1, 3)
    d = np.diff(p[:, :2], axis=0)
    c, s = np.cos(p[:-1, 2]), np.sin(p[:-1, 2])
    return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], wrap_angle(np.diff(p[:, 2]))])


def chain_increments(start: np.ndarray, inc: np.ndarray) -> np.ndarray:
    """Compose (N-1, 3) local motions from a start pose (x, y, yaw) -> (N, 3) planar poses."""
    start = np.asarray(start, dtype=np.float64).reshape(3)
    inc = np.asarray(inc, dtype=np.float64).reshape(-1, 3)
    yaw = start[2] + np.concatenate([[0.0], np.cumsum(inc[:, 2])])
    c, s = np.cos(yaw[:-1]), np.sin(yaw[:-1])
    step = np.column_stack([c * inc[:, 0] - s * inc[:, 1], s * inc[:, 0] + c * inc[:, 1]])
    xy = start[:2] + np.concatenate([np.zeros((1, 2)), np.cumsum(step, axis=0)])
    return np.column_stack([xy, wrap_angle(yaw)])


def integrate_odometry(
    reference: np.ndarray,
    timestamps: np.ndarray,
    model: NoiseModel,
    rng: np.random.Generator,
    *,
    start: np.ndarray | None = None,
) -> np.ndarray:
    """Noisy odometry: the local motions of `reference` plus the model's biases, chained from `start`.

    reference: (N, 3) planar poses (x, y, yaw) whose motion the odometry measures (ground truth in
    simulation, a log's own odometry for recorded data); timestamps: (N,) seconds, increasing;
    start: the first pose of the result (default: the reference's first pose). Returns (N, 3).
    """
    ref = np.asarray(reference, dtype=np.float64).reshape(-1, 3)
    t = np.asarray(timestamps, dtype=np.float64).reshape(-1)
    if len(ref) != len(t):
        raise InputError(f"odometry: {len(ref)} poses but {len(t)} timestamps")
    if len(t) == 0:
        return np.zeros((0, 3))
    if np.any(np.diff(t) <= 0):
        raise InputError("odometry: timestamps must increase strictly")
    inc = model.perturb(local_increments(ref), t, rng)
    return chain_increments(ref[0] if start is None else start, inc)
