"""The `localgrid` mapper's pose filter: the robot's pose in the current location's frame, and the
odometry's biases, estimated by extended Kalman filters.

Odometry is good from one frame to the next but may be biased over seconds (a held error on the
speed and the turn rate, as docs/methodology.md, "Protocol", models it); scan matching is unbiased on average but jitters
from frame to frame, and a sparse or one-sided scan pulls it the same way for many frames. One
filter (`PoseFilter`) estimates the biases, so that a biased odometry is corrected by the matches.
But a filter that learns biases from the matches also learns the matches' own errors, and on
exact odometry (ground-truth poses) that is pure drift. So `ModeFilter` runs a second filter
that trusts the odometry (no biases, a fraction of its noise) beside it and weighs the two by how
well each predicted the matches (an interacting multiple model filter). State of each:
(x, y, yaw, b_v, b_w): pose in metres and radians, bias of the forward speed (m/s) and of the
turn rate (rad/s).
"""

from __future__ import annotations

import math

import numpy as np

from .pose_graph import between, compose, wrap

# a match farther than this many standard deviations from the prediction is refused (`correct`)
GATE = 5.0


def search_window(cov: np.ndarray, sigmas: float, cell: float, lever: float,
                  max_xy: float) -> tuple[float, float] | None:
    """The (xy, yaw) half-window a scan's pose is searched over: `sigmas` standard deviations of
    the predicted pose (covariance `cov`, 3 x 3), or None where Gauss-Newton from the prediction
    reaches that far (about 3 cells, the heading's swing at `lever` metres included).

    No fixed cap below what the prediction's uncertainty asks: after a gap in the data (a log
    whose scans pause for tens of seconds while the odometry's biases run on) the heading may
    be off by a radian, and a window that stops short of the truth makes the best match a wrong
    one. The position is searched at most `max_xy` (the grid's extent) and the heading at most
    a full turn.
    """
    sxy = sigmas * math.sqrt(max(float(np.linalg.eigvalsh(cov[:2, :2]).max()), 0.0))
    syaw = sigmas * math.sqrt(max(float(cov[2, 2]), 0.0))
    if sxy <= 3 * cell and syaw * lever <= 3 * cell:
        return None
    return min(sxy, max_xy), min(syaw, math.pi)


class PoseFilter:
    """pose: (3,) robot in the current location's frame; bias: (2,); cov: (5, 5)."""

    def __init__(self, *, motion_noise: float, turn_noise: float, bias_walk_v: float, bias_walk_w: float,
                 bias_v0: float = 0.01, bias_w0: float = 0.02, floor_xy: float = 1e-3,
                 floor_yaw: float = 5e-4) -> None:
        self.motion_noise, self.turn_noise = motion_noise, turn_noise
        self.bias_walk_v, self.bias_walk_w = bias_walk_v, bias_walk_w
        self.floor_xy, self.floor_yaw = floor_xy, floor_yaw
        self.pose = np.zeros(3)
        self.bias = np.zeros(2)
        self.cov = np.diag([0.0, 0.0, 0.0, bias_v0 ** 2, bias_w0 ** 2])
        # (3, 3) what the pose's covariance grew by since the last fused match (odometry alone)
        self.grown = np.zeros((3, 3))

    @property
    def pose_cov(self) -> np.ndarray:
        """(3, 3) covariance of the pose."""
        return self.cov[:3, :3]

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
        sxy = self.floor_xy + self.motion_noise * step
        syaw = self.floor_yaw + self.turn_noise * (abs(motion[2]) + step)
        rot = np.array([[c, -s], [s, c]])
        q = np.zeros((5, 5))
        q[:2, :2] = rot @ np.diag([sxy ** 2, sxy ** 2]) @ rot.T
        q[2, 2] = syaw ** 2
        q[3, 3] = self.bias_walk_v ** 2 * dt
        q[4, 4] = self.bias_walk_w ** 2 * dt
        before = self.cov[:3, :3].copy()
        self.cov = f @ self.cov @ f.T + q
        self.grown += self.cov[:3, :3] - before

    def correct(self, z: np.ndarray, cov: np.ndarray, gate: float = GATE) -> bool:
        """Fuse a matched pose `z` with covariance `cov` (3, 3); refused (False) when it lies beyond
        `gate` standard deviations."""
        h = np.zeros((3, 5))
        h[:, :3] = np.eye(3)
        y, s = self.innovation(z, cov)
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
        self.grown = np.zeros((3, 3))
        return True

    def innovation(self, z: np.ndarray, cov: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The match's difference from the predicted pose (3,), and its covariance (3, 3)."""
        y = np.asarray(z, np.float64) - self.pose
        y[2] = wrap(y[2])
        return y, self.cov[:3, :3] + cov

    def widen(self, z: np.ndarray, sigmas: float = 1.0) -> None:
        """Add the outer product of the innovation of a match `z` over `sigmas` squared to the
        pose's covariance: the prediction missed by that much, beyond its noise model, so that the
        match lies within `sigmas` standard deviations of it."""
        y, _ = self.innovation(z, np.zeros((3, 3)))
        self.cov[:3, :3] += np.outer(y, y) / sigmas ** 2

    def reframe(self, frame: np.ndarray) -> None:
        """Express the pose in another location's frame, whose pose in the current frame is `frame`."""
        self.pose = between(frame, self.pose)
        c, s = math.cos(-frame[2]), math.sin(-frame[2])
        j = np.eye(5)
        j[:2, :2] = [[c, -s], [s, c]]
        self.cov = j @ self.cov @ j.T
        self.grown = j[:3, :3] @ self.grown @ j[:3, :3].T

    def reset(self, pose: np.ndarray, sigma_xy: float, sigma_yaw: float) -> None:
        """A new pose from a match in another frame (a loop closure); the biases are kept."""
        self.pose = np.array(pose, np.float64)
        self.cov[:3, :] = 0.0
        self.cov[:, :3] = 0.0
        self.cov[:3, :3] = np.diag([sigma_xy ** 2, sigma_xy ** 2, sigma_yaw ** 2])
        self.grown = np.zeros((3, 3))


class ModeFilter:
    """Two pose filters in one (an interacting multiple model filter): `biased` lets the odometry
    carry drifting biases, `steady` holds it nearly exact. Each frame the two are mixed by their
    mode probabilities (`stay`: the chance that the odometry stays in its mode from one frame to
    the next), and each match re-weighs them by how well each predicted it. The pose is their
    weighted mean. Same interface as `PoseFilter`.
    """

    def __init__(self, biased: PoseFilter, steady: PoseFilter, stay: float) -> None:
        self.models = [biased, steady]
        self.mu = np.array([0.5, 0.5])
        self.trans = np.array([[stay, 1 - stay], [1 - stay, stay]])
        self.pose = biased.pose.copy()

    @property
    def grown(self) -> np.ndarray:
        """(3, 3) what the pose's covariance grew by since the last fused match, by mode probability."""
        return sum(w * m.grown for w, m in zip(self.mu, self.models))

    @property
    def pose_cov(self) -> np.ndarray:
        """(3, 3) covariance of the combined pose (the modes' mixture)."""
        out = np.zeros((3, 3))
        for w, m in zip(self.mu, self.models):
            d = m.pose - self.pose
            d[2] = wrap(d[2])
            out += w * (m.cov[:3, :3] + np.outer(d, d))
        return out

    def _combine(self) -> None:
        ref = self.models[0].pose
        d = np.array([m.pose - ref for m in self.models])
        d[:, 2] = [wrap(a) for a in d[:, 2]]
        self.pose = ref + self.mu @ d
        self.pose[2] = wrap(self.pose[2])

    def _mix(self) -> None:
        c = self.trans.T @ self.mu                                   # predicted mode probabilities
        w = self.trans * self.mu[:, None] / np.maximum(c[None, :], 1e-300)   # w[i, j]: share of i in j
        states = [np.concatenate([m.pose, m.bias]) for m in self.models]
        covs = [m.cov.copy() for m in self.models]
        for j, m in enumerate(self.models):
            dx = [x - states[j] for x in states]
            for v in dx:
                v[2] = wrap(v[2])
            mean = sum(w[i, j] * dx[i] for i in range(len(dx)))
            cov = sum(w[i, j] * (covs[i] + np.outer(dx[i] - mean, dx[i] - mean)) for i in range(len(dx)))
            x = states[j] + mean
            m.pose, m.bias, m.cov = x[:3].copy(), x[3:].copy(), 0.5 * (cov + cov.T)
            m.pose[2] = wrap(m.pose[2])
        self.mu = c

    def predict(self, motion: np.ndarray, dt: float) -> None:
        self._mix()
        for m in self.models:
            m.predict(motion, dt)
        self._combine()

    def correct(self, z: np.ndarray, cov: np.ndarray, gate: float = GATE) -> bool:
        """Fuse a matched pose in each mode that does not refuse it; False when both refuse it."""
        like = np.zeros(len(self.models))
        used = False
        for k, m in enumerate(self.models):
            y, s = m.innovation(z, cov)
            d2 = float(y @ np.linalg.solve(s, y))
            like[k] = math.exp(-0.5 * min(d2, 700.0)) / math.sqrt(max(float(np.linalg.det(s)), 1e-300))
            if d2 <= gate * gate:
                used = m.correct(z, cov, gate) or used
        if not used:
            return False
        post = self.mu * like
        if post.sum() > 0:
            # neither mode is ever ruled out for good: the odometry may change
            self.mu = np.maximum(post / post.sum(), 1e-6)
            self.mu /= self.mu.sum()
        self._combine()
        return True

    def widen(self, z: np.ndarray, sigmas: float = 1.0) -> None:
        """`PoseFilter.widen` in each mode, by its own innovation."""
        for m in self.models:
            m.widen(z, sigmas)
        self._combine()

    def reframe(self, frame: np.ndarray) -> None:
        for m in self.models:
            m.reframe(frame)
        self._combine()

    def reset(self, pose: np.ndarray, sigma_xy: float, sigma_yaw: float) -> None:
        for m in self.models:
            m.reset(pose, sigma_xy, sigma_yaw)
        self._combine()
