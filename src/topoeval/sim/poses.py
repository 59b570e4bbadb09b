"""Pose arrays: planar (x, y, yaw) and the episode's 7-vector (x, y, z, qx, qy, qz, qw)."""

from __future__ import annotations

import numpy as np

from ..trajectory import Trajectory, quat_to_yaw, yaw_to_quat


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def planar_to_pose7(xy_yaw: np.ndarray, z: np.ndarray | float = 0.0) -> np.ndarray:
    """(N, 3) planar poses and heights -> (N, 7) poses (x, y, z, qx, qy, qz, qw)."""
    p = np.asarray(xy_yaw, dtype=np.float64).reshape(-1, 3)
    out = np.empty((len(p), 7))
    out[:, :2] = p[:, :2]
    out[:, 2] = z
    out[:, 3:] = yaw_to_quat(p[:, 2])
    return out


def pose7_to_planar(p7: np.ndarray) -> np.ndarray:
    """(N, 7) poses -> (N, 3) planar poses (x, y, yaw); roll and pitch are dropped."""
    p7 = np.asarray(p7, dtype=np.float64).reshape(-1, 7)
    return np.column_stack([p7[:, :2], quat_to_yaw(p7[:, 3:])])


def trajectory_to_pose7(traj: Trajectory) -> np.ndarray:
    return np.column_stack([traj.positions, traj.quaternions])


def pose7_to_trajectory(timestamps: np.ndarray, p7: np.ndarray, source: str = "") -> Trajectory:
    p7 = np.asarray(p7, dtype=np.float64).reshape(-1, 7)
    return Trajectory(np.asarray(timestamps, dtype=np.float64), p7[:, :3], p7[:, 3:], source=source)
