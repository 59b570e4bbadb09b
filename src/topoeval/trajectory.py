"""Timestamped poses, read and written in the TUM format (``t tx ty tz qx qy qz qw`` per line)."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._io import atomic_write_text, read_text
from .errors import FormatError, InputError, TopoevalError


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """(N, 4) unit quaternions (qx, qy, qz, qw) -> (N, 3, 3) rotation matrices."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    r = np.empty(q.shape[:-1] + (3, 3))
    r[..., 0, 0] = 1 - 2 * (y * y + z * z)
    r[..., 0, 1] = 2 * (x * y - z * w)
    r[..., 0, 2] = 2 * (x * z + y * w)
    r[..., 1, 0] = 2 * (x * y + z * w)
    r[..., 1, 1] = 1 - 2 * (x * x + z * z)
    r[..., 1, 2] = 2 * (y * z - x * w)
    r[..., 2, 0] = 2 * (x * z - y * w)
    r[..., 2, 1] = 2 * (y * z + x * w)
    r[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return r


def yaw_to_quat(yaw: np.ndarray) -> np.ndarray:
    """(N,) yaw angles (rad) -> (N, 4) quaternions (qx, qy, qz, qw) about +z."""
    yaw = np.asarray(yaw, dtype=float)
    q = np.zeros(yaw.shape + (4,))
    q[..., 2] = np.sin(yaw / 2)
    q[..., 3] = np.cos(yaw / 2)
    return q


def quat_to_yaw(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def _slerp(q0: np.ndarray, q1: np.ndarray, a: np.ndarray) -> np.ndarray:
    dot = np.sum(q0 * q1, axis=-1)
    q1 = np.where(dot[:, None] < 0, -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    small = theta < 1e-8
    s = np.sin(theta)
    w0 = np.where(small, 1 - a, np.sin((1 - a) * theta) / np.where(small, 1, s))
    w1 = np.where(small, a, np.sin(a * theta) / np.where(small, 1, s))
    q = w0[:, None] * q0 + w1[:, None] * q1
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Poses of a robot over time.

    timestamps: (N,) seconds, strictly increasing.
    positions: (N, 3) metres in the world frame.
    quaternions: (N, 4) orientation (qx, qy, qz, qw), body to world.
    """

    timestamps: np.ndarray
    positions: np.ndarray
    quaternions: np.ndarray
    source: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        t = np.asarray(self.timestamps, dtype=np.float64).reshape(-1)
        p = np.asarray(self.positions, dtype=np.float64).reshape(-1, 3)
        q = np.asarray(self.quaternions, dtype=np.float64).reshape(-1, 4)
        where = f"{self.source}: " if self.source else ""
        if not (len(t) == len(p) == len(q)):
            raise InputError(f"{where}trajectory arrays differ in length")
        if len(t) and not (np.all(np.isfinite(t)) and np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
            raise InputError(f"{where}trajectory has NaN or infinite values")
        norms = np.linalg.norm(q, axis=1)
        if len(q) and np.any(norms < 1e-9):
            raise InputError(f"{where}trajectory has a zero quaternion")
        if len(t) > 1 and np.any(np.diff(t) <= 0):
            i = int(np.argmax(np.diff(t) <= 0))
            raise InputError(f"{where}timestamps must increase strictly (row {i + 2}: {t[i + 1]} after {t[i]})")
        q = q / norms[:, None] if len(q) else q
        for a in (t, p, q):
            a.setflags(write=False)
        object.__setattr__(self, "timestamps", t)
        object.__setattr__(self, "positions", p)
        object.__setattr__(self, "quaternions", q)

    def __len__(self) -> int:
        return len(self.timestamps)

    @classmethod
    def from_planar(cls, timestamps, xy_yaw: np.ndarray, z: float = 0.0, source: str = "") -> "Trajectory":
        """Build from (N, 3) planar poses (x, y, yaw)."""
        xy_yaw = np.asarray(xy_yaw, dtype=float).reshape(-1, 3)
        pos = np.column_stack([xy_yaw[:, :2], np.full(len(xy_yaw), z)])
        return cls(np.asarray(timestamps, float), pos, yaw_to_quat(xy_yaw[:, 2]), source)

    @property
    def yaw(self) -> np.ndarray:
        return quat_to_yaw(self.quaternions)

    def planar(self) -> np.ndarray:
        """(N, 3) poses (x, y, yaw)."""
        return np.column_stack([self.positions[:, :2], self.yaw])

    def is_planar(self, tol: float = 1e-6) -> bool:
        """True when every rotation is about z alone (roll = pitch = 0)."""
        q = self.quaternions
        return bool(np.all(np.abs(q[:, 0]) < tol) and np.all(np.abs(q[:, 1]) < tol))

    def path_length(self) -> float:
        return float(np.sum(np.linalg.norm(np.diff(self.positions, axis=0), axis=1)))

    def poses_at(
        self, times: np.ndarray, *, tolerance: float = 0.05, interpolate: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """Poses at the given times: (K, 3) positions and (K, 4) quaternions.

        With `interpolate`, a time inside the trajectory's span is interpolated (linear position,
        slerp rotation) and one within `tolerance` seconds outside it takes the end pose; otherwise
        the nearest pose must lie within `tolerance`. Any other time raises `InputError`.
        """
        times = np.asarray(times, dtype=float).reshape(-1)
        if len(self) == 0:
            raise InputError(f"{self.source or 'trajectory'}: is empty, cannot look up poses")
        t = self.timestamps
        idx = np.searchsorted(t, times)
        lo = np.clip(idx - 1, 0, len(t) - 1)
        hi = np.clip(idx, 0, len(t) - 1)
        gap = np.minimum(np.abs(times - t[lo]), np.abs(times - t[hi]))
        inside = (times >= t[0]) & (times <= t[-1])
        ok = (gap <= tolerance) | (interpolate & inside)
        if not np.all(ok):
            bad = times[~ok]
            raise InputError(
                f"{self.source or 'trajectory'}: no pose within {tolerance} s of {len(bad)} timestamp(s), "
                f"first {bad[0]:.6f} (trajectory spans {t[0]:.6f} .. {t[-1]:.6f})"
            )
        if not interpolate:
            near = np.where(np.abs(times - t[lo]) <= np.abs(times - t[hi]), lo, hi)
            return self.positions[near].copy(), self.quaternions[near].copy()
        dt = t[hi] - t[lo]
        a = np.where(dt > 0, (np.clip(times, t[0], t[-1]) - t[lo]) / np.where(dt > 0, dt, 1.0), 0.0)
        a = np.clip(a, 0.0, 1.0)
        pos = self.positions[lo] + a[:, None] * (self.positions[hi] - self.positions[lo])
        quat = _slerp(self.quaternions[lo], self.quaternions[hi], a)
        return pos, quat

    def matrices_at(self, times: np.ndarray, **kw) -> np.ndarray:
        """(K, 4, 4) homogeneous body-to-world transforms at the given times."""
        pos, quat = self.poses_at(times, **kw)
        m = np.zeros((len(pos), 4, 4))
        m[:, :3, :3] = quat_to_matrix(quat)
        m[:, :3, 3] = pos
        m[:, 3, 3] = 1.0
        return m


def read_tum(path: str | os.PathLike) -> Trajectory:
    """Read a TUM trajectory file; '#' starts a comment; commas are accepted as separators."""
    path = Path(path)
    text = read_text(path, "trajectory file")
    rows = []
    for lineno, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0].strip().replace(",", " ")
        if not line:
            continue
        parts = line.split()
        if len(parts) != 8:
            raise FormatError(f"{path}:{lineno}: expected 8 numbers 'timestamp tx ty tz qx qy qz qw', got {len(parts)}")
        try:
            rows.append([float(v) for v in parts])
        except ValueError:
            raise FormatError(f"{path}:{lineno}: not a number in {line!r}") from None
    if not rows:
        raise FormatError(f"{path}: no poses in trajectory file")
    a = np.array(rows)
    try:
        return Trajectory(a[:, 0], a[:, 1:4], a[:, 4:8], source=str(path))
    except TopoevalError as err:
        raise FormatError(str(err)) from None


def write_tum(traj: Trajectory, path: str | os.PathLike) -> None:
    lines = ["# timestamp tx ty tz qx qy qz qw"]
    for t, p, q in zip(traj.timestamps, traj.positions, traj.quaternions):
        lines.append(f"{t:.9f} {p[0]:.12g} {p[1]:.12g} {p[2]:.12g} {q[0]:.12g} {q[1]:.12g} {q[2]:.12g} {q[3]:.12g}")
    atomic_write_text(path, "\n".join(lines) + "\n")
