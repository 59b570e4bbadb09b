"""The `localgrid` mapper's pose filter: the robot's pose in the current location's frame, and the
odometry's biases, estimated by an extended Kalman filter.

Odometry is good from one frame to the next but biased over seconds (a held error on the speed
and the turn rate, as SPEC §5 models it); scan matching is unbiased but jitters from frame to
frame. Estimating the biases lets the filter follow the odometry's short-term motion, so matching
jitter does not accumulate when the odometry is exact (ground-truth poses), while a biased
odometry is corrected by the matches. State: (x, y, yaw, b_v, b_w): pose in metres and radians,
bias of the forward speed (m/s) and of the turn rate (rad/s).
"""

from __future__ import annotations

import math

import numpy as np

from .localgrid_posegraph import between, compose, wrap


class PoseFilter:
    """pose: (3,) robot in the current location's frame; bias: (2,); cov: (5, 5)."""

    def __init__(self, *, motion_noise: float, turn_noise: float, bias_walk_v: float, bias_walk_w: float,
                 bias_v0: float = 0.01, bias_w0: float = 0.02) -> None:
        self.motion_noise, self.turn_noise = motion_noise, turn_noise
        self.bias_walk_v, self.bias_walk_w = bias_walk_v, bias_walk_w
        self.pose = np.zeros(3)
        self.bias = np.zeros(2)
        self.cov = np.diag([0.0, 0.0, 0.0, bias_v0 ** 2, bias_w0 ** 2])

    def predict(self, motion: np.ndarray, dt: float) -> None:
        """Move by the odometry `motion` (forward, lateral, turn) measured over `dt` seconds."""
        dt = max(float(dt), 0.0)
        fwd = motion[0] - self.bias[0] * dt
        lat = motion[1]
        turn = motion[2] - self.bias[1] * dt
        c, s = math.cos(self.pose[2]), math.sin(self.pose[2])
        f = np.eye(5)
        f[0, 2] = -s * fwd - c * lat
        f[1, 2] = c * fwd - s * lat
        f[0, 3], f[1, 3] = -c * dt, -s * dt
        f[2, 4] = -dt
        self.pose = compose(self.pose, np.array([fwd, lat, turn]))
        step = math.hypot(motion[0], motion[1])
        sxy = 1e-3 + self.motion_noise * step
        syaw = 5e-4 + self.turn_noise * (abs(motion[2]) + step)
        rot = np.array([[c, -s], [s, c]])
        q = np.zeros((5, 5))
        q[:2, :2] = rot @ np.diag([sxy ** 2, sxy ** 2]) @ rot.T
        q[2, 2] = syaw ** 2
        q[3, 3] = self.bias_walk_v ** 2 * dt
        q[4, 4] = self.bias_walk_w ** 2 * dt
        self.cov = f @ self.cov @ f.T + q

    def correct(self, z: np.ndarray, sigma_xy: float, sigma_yaw: float, gate: float = 5.0) -> bool:
        """Fuse a matched pose `z`; refused (False) when it lies beyond `gate` standard deviations."""
        h = np.zeros((3, 5))
        h[:, :3] = np.eye(3)
        y = np.asarray(z, np.float64) - self.pose
        y[2] = wrap(y[2])
        s = self.cov[:3, :3] + np.diag([sigma_xy ** 2, sigma_xy ** 2, sigma_yaw ** 2])
        si = np.linalg.inv(s)
        if float(y @ si @ y) > gate * gate:
            return False
        k = self.cov @ h.T @ si
        dx = k @ y
        self.pose = self.pose + dx[:3]
        self.pose[2] = wrap(self.pose[2])
        self.bias = self.bias + dx[3:]
        self.cov = (np.eye(5) - k @ h) @ self.cov
        self.cov = 0.5 * (self.cov + self.cov.T)
        return True

    def reframe(self, frame: np.ndarray) -> None:
        """Express the pose in another location's frame, whose pose in the current frame is `frame`."""
        self.pose = between(frame, self.pose)
        c, s = math.cos(-frame[2]), math.sin(-frame[2])
        j = np.eye(5)
        j[:2, :2] = [[c, -s], [s, c]]
        self.cov = j @ self.cov @ j.T

    def reset(self, pose: np.ndarray, sigma_xy: float, sigma_yaw: float) -> None:
        """A new pose from a match in another frame (a loop closure); the biases are kept."""
        self.pose = np.array(pose, np.float64)
        self.cov[:3, :] = 0.0
        self.cov[:, :3] = 0.0
        self.cov[:3, :3] = np.diag([sigma_xy ** 2, sigma_xy ** 2, sigma_yaw ** 2])
