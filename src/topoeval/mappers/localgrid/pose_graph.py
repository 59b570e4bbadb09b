"""Planar poses and the pose graph of the `localgrid` mapper's locations.

Poses are (x, y, yaw) arrays, metres and radians; `compose(a, b)` is a ⊕ b (b expressed in a's
frame), `between(a, b)` is a^-1 ⊕ b. The pose graph holds one pose per location and relative-pose
constraints between them; `optimize` is a sparse Gauss-Newton on the constraint residuals with a
Huber weight on each constraint, node 0 held fixed (the map frame is the first location's).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve


def wrap(a):
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a ⊕ b for (3,) or (N, 3) poses."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    return np.stack([a[..., 0] + c * b[..., 0] - s * b[..., 1], a[..., 1] + s * b[..., 0] + c * b[..., 1],
                     wrap(a[..., 2] + b[..., 2])], axis=-1)


def inverse(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a, np.float64)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    return np.stack([-c * a[..., 0] - s * a[..., 1], s * a[..., 0] - c * a[..., 1], wrap(-a[..., 2])], axis=-1)


def between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a^-1 ⊕ b: pose b seen from pose a."""
    return compose(inverse(a), b)


def transform(pose: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """(K, 2) points moved from the frame of `pose` into its parent frame."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    xy = np.asarray(xy, np.float64)
    return np.column_stack([pose[0] + c * xy[:, 0] - s * xy[:, 1], pose[1] + s * xy[:, 0] + c * xy[:, 1]])


@dataclass
class Constraint:
    """A measured relative pose `z` = P_i^-1 ⊕ P_j with standard deviations (metres, radians), or
    with a full (3, 3) covariance `cov` of z (x, y in P_i's frame), which then replaces them."""

    i: int
    j: int
    z: np.ndarray
    sigma_xy: float
    sigma_yaw: float
    loop: bool = False
    cov: np.ndarray | None = None

    def covariance(self) -> np.ndarray:
        """(3, 3) covariance of z."""
        if self.cov is not None:
            return np.asarray(self.cov, np.float64)
        return np.diag([self.sigma_xy ** 2, self.sigma_xy ** 2, self.sigma_yaw ** 2])


def inverse_covariance(z: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """(3, 3) covariance of inverse(z) given that of z (first order)."""
    c, s = math.cos(z[2]), math.sin(z[2])
    j = np.array([[-c, -s, s * z[0] - c * z[1]], [s, -c, c * z[0] + s * z[1]], [0.0, 0.0, -1.0]])
    return j @ cov @ j.T


def rotate_covariance(cov: np.ndarray, yaw: float) -> np.ndarray:
    """(3, 3) covariance of a pose error expressed in a frame turned by `yaw` (R cov R^T)."""
    c, s = math.cos(yaw), math.sin(yaw)
    r = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return r @ cov @ r.T


def _whitening(constraints: list[Constraint], z: np.ndarray) -> np.ndarray:
    """(M, 3, 3) W with |W e|^2 = e^T cov_e^-1 e, e the residual (its translation in z's frame)."""
    cz, sz = np.cos(z[:, 2]), np.sin(z[:, 2])
    rot = np.zeros((len(z), 3, 3))
    rot[:, 0, 0], rot[:, 0, 1], rot[:, 1, 0], rot[:, 1, 1], rot[:, 2, 2] = cz, sz, -sz, cz, 1.0   # Rz^T
    cov = np.array([c.covariance() for c in constraints])
    cov_e = rot @ cov @ rot.transpose(0, 2, 1)
    info = np.linalg.inv(cov_e + np.eye(3) * 1e-12)
    return np.linalg.cholesky(0.5 * (info + info.transpose(0, 2, 1))).transpose(0, 2, 1)


def _residuals(poses: np.ndarray, ii: np.ndarray, jj: np.ndarray, z: np.ndarray) -> np.ndarray:
    """(M, 3) errors z^-1 ⊕ (P_i^-1 ⊕ P_j), the translation in z's frame."""
    pred = between(poses[ii], poses[jj])
    return between(z, pred)


def optimize(poses: np.ndarray, constraints: list[Constraint], *, iterations: int = 10, huber: float = 3.0,
             fixed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Optimised (N, 3) poses and each constraint's normalised error (M,), in standard deviations.

    Gauss-Newton on sparse normal equations; a constraint whose error passes `huber` standard
    deviations is down-weighted (IRLS), so that one bad constraint bends the map less.
    """
    x = np.array(poses, np.float64)
    n, m = len(x), len(constraints)
    if m == 0 or n < 2:
        return x, np.zeros(m)
    ii = np.array([c.i for c in constraints])
    jj = np.array([c.j for c in constraints])
    z = np.array([c.z for c in constraints], np.float64)
    white = _whitening(constraints, z)
    for _ in range(iterations):
        e = _residuals(x, ii, jj, z)
        en = np.einsum("mij,mj->mi", white, e)
        norm = np.sqrt((en ** 2).sum(axis=1))
        w = np.where(norm <= huber, 1.0, huber / np.maximum(norm, 1e-12))
        # Jacobians of e w.r.t. P_i and P_j (first order, small-angle on the error)
        ti, tj = x[ii], x[jj]
        ci, si = np.cos(ti[:, 2]), np.sin(ti[:, 2])
        cz, sz = np.cos(z[:, 2]), np.sin(z[:, 2])
        dx, dy = tj[:, 0] - ti[:, 0], tj[:, 1] - ti[:, 1]
        # e_xy = Rz^T (Ri^T (tj - ti) - tz); e_yaw = yaw_j - yaw_i - yaw_z
        rit = np.stack([np.stack([ci, si], -1), np.stack([-si, ci], -1)], 1)          # Ri^T (M, 2, 2)
        rzt = np.stack([np.stack([cz, sz], -1), np.stack([-sz, cz], -1)], 1)          # Rz^T
        a = np.einsum("mij,mjk->mik", rzt, rit)                                       # Rz^T Ri^T
        dri = np.stack([-si * dx + ci * dy, -ci * dx - si * dy], -1)                  # d(Ri^T d)/d yaw_i
        dyaw_i = np.einsum("mij,mj->mi", rzt, dri)
        jac_i = np.zeros((m, 3, 3))
        jac_j = np.zeros((m, 3, 3))
        jac_i[:, :2, :2] = -a
        jac_i[:, :2, 2] = dyaw_i
        jac_i[:, 2, 2] = -1.0
        jac_j[:, :2, :2] = a
        jac_j[:, 2, 2] = 1.0
        sw = np.sqrt(w)[:, None, None] * white                                        # (M, 3, 3)
        jac_i = sw @ jac_i
        jac_j = sw @ jac_j
        r = np.einsum("mij,mj->mi", sw, e).reshape(-1)
        rows = np.repeat(np.arange(3 * m).reshape(m, 3, 1), 3, axis=2)
        cols_i = np.broadcast_to((3 * ii)[:, None, None] + np.arange(3)[None, None, :], (m, 3, 3))
        cols_j = np.broadcast_to((3 * jj)[:, None, None] + np.arange(3)[None, None, :], (m, 3, 3))
        jac = sp.csr_matrix((np.concatenate([jac_i.ravel(), jac_j.ravel()]),
                             (np.concatenate([rows.ravel(), rows.ravel()]),
                              np.concatenate([cols_i.ravel(), cols_j.ravel()]))), shape=(3 * m, 3 * n))
        keep = np.ones(3 * n, bool)
        keep[3 * fixed:3 * fixed + 3] = False
        jk = jac[:, keep]
        h = (jk.T @ jk).tocsc() + sp.identity(int(keep.sum()), format="csc") * 1e-9
        g = jk.T @ r
        step = np.zeros(3 * n)
        step[keep] = -spsolve(h, g)
        x += step.reshape(n, 3)
        x[:, 2] = wrap(x[:, 2])
        if np.abs(step).max() < 1e-6:
            break
    e = np.einsum("mij,mj->mi", white, _residuals(x, ii, jj, z))
    return x, np.sqrt((e ** 2).sum(axis=1))


def chain_lengths(n: int, constraints: list[Constraint], sources, limit: float = np.inf) -> np.ndarray:
    """Length (m) of the shortest chain of constraints from each of `sources` to every node:
    (N,) for one source, (S, N) for several; inf where none is shorter than `limit`."""
    from scipy.sparse.csgraph import dijkstra

    if not constraints:
        single = np.ndim(sources) == 0
        src = np.atleast_1d(sources)
        out = np.full((len(src), n), np.inf)
        out[np.arange(len(src)), src] = 0.0
        return out[0] if single else out
    ii = np.fromiter((c.i for c in constraints), np.int64, len(constraints))
    jj = np.fromiter((c.j for c in constraints), np.int64, len(constraints))
    w = np.fromiter((max(math.hypot(c.z[0], c.z[1]), 0.05) for c in constraints), np.float64, len(constraints))
    g = sp.csr_matrix((np.concatenate([w, w]), (np.concatenate([ii, jj]), np.concatenate([jj, ii]))), shape=(n, n))
    return dijkstra(g, indices=sources, limit=limit)


def chain_tree(n: int, constraints: list[Constraint], source: int) -> tuple[np.ndarray, np.ndarray]:
    """Shortest constraint chains from `source`: (N,) lengths (inf where none) and (N,) the node
    before each on its chain (-9999 for the source and unreached nodes)."""
    from scipy.sparse.csgraph import dijkstra

    if not constraints:
        d = np.full(n, np.inf)
        d[source] = 0.0
        return d, np.full(n, -9999)
    ii = np.fromiter((c.i for c in constraints), np.int64, len(constraints))
    jj = np.fromiter((c.j for c in constraints), np.int64, len(constraints))
    w = np.fromiter((max(math.hypot(c.z[0], c.z[1]), 0.05) for c in constraints), np.float64, len(constraints))
    g = sp.csr_matrix((np.concatenate([w, w]), (np.concatenate([ii, jj]), np.concatenate([jj, ii]))), shape=(n, n))
    d, pred = dijkstra(g, indices=source, return_predecessors=True)
    return d, pred


def chain_covariance(poses: np.ndarray, constraints: list[Constraint], source: int, dist: np.ndarray,
                     pred: np.ndarray) -> np.ndarray:
    """(N, 3, 3) covariance of each node's pose in `source`'s frame, compounded along its shortest
    chain (`chain_tree`) from the chain's constraints' covariances (first order). Where no chain
    reaches a node, its covariance is infinite."""
    n = len(poses)
    step = {}   # per linked pair (a, b), a < b: the tightest constraint's covariance of b in a's frame
    for c in constraints:
        key = (min(c.i, c.j), max(c.i, c.j))
        s = c.covariance() if c.i < c.j else inverse_covariance(c.z, c.covariance())
        if key not in step or np.trace(s) < np.trace(step[key]):
            step[key] = s
    cov = np.full((n, 3, 3), np.inf)
    cov[source] = 0.0
    rel = np.zeros((n, 3))
    for k in np.argsort(dist, kind="stable"):
        k = int(k)
        b = int(pred[k])
        if k == source or b < 0 or not np.isfinite(dist[k]):
            continue
        d = between(poses[b], poses[k])
        rel[k] = compose(rel[b], d)
        c, s = math.cos(rel[b, 2]), math.sin(rel[b, 2])
        ja = np.array([[1.0, 0.0, -s * d[0] - c * d[1]], [0.0, 1.0, c * d[0] - s * d[1]], [0.0, 0.0, 1.0]])
        q = step[(b, k)] if b < k else inverse_covariance(between(poses[k], poses[b]), step[(k, b)])
        # the step's noise is in b's frame: rotated into the source frame
        cov[k] = ja @ cov[b] @ ja.T + rotate_covariance(q, rel[b, 2])
    return cov
