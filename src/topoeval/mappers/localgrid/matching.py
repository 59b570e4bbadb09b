"""Scan matching for the `localgrid` mapper: points against a local grid's distance field.

`refine` is Gauss-Newton on the distance from each point to the nearest obstacle cell (bilinear,
truncated: points farther than `max_dist` are outliers). `search` is a correlative matcher: it
scores every pose of a window on a smooth likelihood field (exp of the squared distance) and
returns the best separated peaks, so that a caller can refine each and tell a unique match from
an ambiguous one. `stats` measures what verification needs: how many points land on observed
cells, how many lie on an obstacle, how many fall where the grid saw free space.
`match_covariance` is a match's uncertainty from its own cost surface. `scores` is `search`'s
score of given poses.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from scipy import ndimage as ndi


def distance_field(logodds: np.ndarray, occupied: float, resolution: float, cap: float) -> np.ndarray:
    """(n, n) float32 metres from each cell centre to the nearest occupied cell, capped at `cap`."""
    occ = logodds > occupied
    if not occ.any():
        return np.full(logodds.shape, cap, np.float32)
    d = ndi.distance_transform_edt(~occ) * resolution
    return np.minimum(d, cap).astype(np.float32)


@numba.njit(cache=True, nogil=True)
def _bilinear(field, u, v):  # pragma: no cover - compiled
    """Value and gradient (per cell) of `field` at continuous cell coordinates (u = col, v = row)."""
    n = field.shape[0]
    x, y = u - 0.5, v - 0.5
    i, j = int(math.floor(x)), int(math.floor(y))
    if i < 0 or j < 0 or i + 1 >= n or j + 1 >= n:
        return -1.0, 0.0, 0.0
    fx, fy = x - i, y - j
    a, b = field[j, i], field[j, i + 1]
    c, d = field[j + 1, i], field[j + 1, i + 1]
    val = (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy
    gx = (b - a) * (1 - fy) + (d - c) * fy
    gy = (c - a) * (1 - fx) + (d - b) * fx
    return val, gx, gy


@numba.njit(cache=True, nogil=True)
def refine(field, pts, pose, res, max_dist, iterations, prior_w):  # pragma: no cover - compiled
    """Gauss-Newton: the pose (x, y, yaw; metres in the grid's frame) that brings `pts` (K, 2, metres,
    in the moving frame) nearest to obstacles of `field` (distance, metres), with a prior pulling
    towards the start `pose` with weights `prior_w` (3,) relative to one point's squared distance
    (zeros: no prior). Returns (pose, rms of inlier distances, inlier count)."""
    x0, y0, t0 = pose[0], pose[1], pose[2]
    n = field.shape[0]
    half = n / 2.0
    x, y, t = pose[0], pose[1], pose[2]
    rms, cnt = 0.0, 0
    for it in range(iterations + 1):
        c, s = math.cos(t), math.sin(t)
        h = np.zeros((3, 3))
        g = np.zeros(3)
        sq = 0.0
        cnt = 0
        for k in range(pts.shape[0]):
            qx, qy = pts[k, 0], pts[k, 1]
            px = x + c * qx - s * qy
            py = y + s * qx + c * qy
            val, gu, gv = _bilinear(field, px / res + half, py / res + half)
            if val < 0 or val >= max_dist:
                continue
            gx, gy = gu / res, gv / res
            jt = gx * (-s * qx - c * qy) + gy * (c * qx - s * qy)
            jac = (gx, gy, jt)
            for a in range(3):
                g[a] += jac[a] * val
                for b in range(3):
                    h[a, b] += jac[a] * jac[b]
            sq += val * val
            cnt += 1
        rms = math.sqrt(sq / cnt) if cnt else max_dist
        if it == iterations or cnt < 6:
            break
        dev = (x - x0, y - y0, t - t0)
        for a in range(3):
            h[a, a] += prior_w[a]
            g[a] += prior_w[a] * dev[a]
        for a in range(3):
            h[a, a] += 1e-6 + 1e-3 * h[a, a]
        step = np.linalg.solve(h, -g)
        x += step[0]
        y += step[1]
        t += step[2]
        if abs(step[0]) + abs(step[1]) < 1e-4 and abs(step[2]) < 1e-4:
            break
    out = np.empty(3)
    out[0], out[1], out[2] = x, y, t
    return out, rms, cnt


@numba.njit(cache=True, nogil=True)
def fit_cost(field, pts, pose, res, cap):  # pragma: no cover - compiled
    """Sum over `pts` moved by `pose` of min(d, cap)^2, d the (bilinear) distance to the nearest
    obstacle, m^2; points off the grid count cap^2."""
    n = field.shape[0]
    half = n / 2.0
    c, s = math.cos(pose[2]), math.sin(pose[2])
    tot = 0.0
    for k in range(pts.shape[0]):
        px = pose[0] + c * pts[k, 0] - s * pts[k, 1]
        py = pose[1] + s * pts[k, 0] + c * pts[k, 1]
        val, _, _ = _bilinear(field, px / res + half, py / res + half)
        d = cap if val < 0 else min(val, cap)
        tot += d * d
    return tot


@numba.njit(cache=True, nogil=True)
def information(field, pts, pose, res, max_dist):  # pragma: no cover - compiled
    """(J^T J (3, 3), sum of squared distances, inlier count) of `pts` moved by `pose`: the
    Gauss-Newton information of the point distances to the nearest obstacle (as `refine`)."""
    n = field.shape[0]
    half = n / 2.0
    c, s = math.cos(pose[2]), math.sin(pose[2])
    h = np.zeros((3, 3))
    sq = 0.0
    cnt = 0
    for k in range(pts.shape[0]):
        qx, qy = pts[k, 0], pts[k, 1]
        val, gu, gv = _bilinear(field, (pose[0] + c * qx - s * qy) / res + half, (pose[1] + s * qx + c * qy) / res + half)
        if val < 0 or val >= max_dist:
            continue
        gx, gy = gu / res, gv / res
        jac = (gx, gy, gx * (-s * qx - c * qy) + gy * (c * qx - s * qy))
        for a in range(3):
            for b in range(3):
                h[a, b] += jac[a] * jac[b]
        sq += val * val
        cnt += 1
    return h, sq, cnt


def match_covariance(field: np.ndarray, pts: np.ndarray, pose: np.ndarray, res: float, max_dist: float,
                     rivals=()) -> np.ndarray:
    """(3, 3) covariance of a matched `pose` from the match's own cost surface.

    Near the pose, the fit's curvature: the residual variance times the inverse Gauss-Newton
    information of the point distances (Censi 2007), so that a direction the scan does not
    constrain (along a corridor) gets a large variance. Beyond it, the other local minima
    (`rivals`: poses), each weighed by its likelihood against the pose's (costs as `fit_cost`,
    capped at `max_dist`), add their spread around it (as the normalised likelihood over a
    search window does, Olson 2009), so that an ambiguous match is as uncertain as its rivals
    are far. Both treat the points' errors as independent, with the fit's residual variance.
    """
    h, sq, cnt = information(field, pts, pose, res, max_dist)
    s2 = max(sq / max(cnt, 1), res * res / 12.0)     # no better than a cell's quantisation
    # bounded: 10 m and 1 rad where nothing constrains the pose
    cov = s2 * np.linalg.inv(h + s2 * np.diag([1e-2, 1e-2, 1.0]))
    if len(rivals):
        own = fit_cost(field, pts, pose, res, max_dist)
        spread = np.zeros((3, 3))
        total = 1.0
        for other in rivals:
            d = np.asarray(other, np.float64) - pose
            d[2] = (d[2] + math.pi) % (2 * math.pi) - math.pi
            excess = max(fit_cost(field, pts, np.asarray(other, np.float64), res, max_dist) - own, 0.0)
            w = math.exp(-0.5 * min(excess / s2, 700.0))
            spread += w * np.outer(d, d)
            total += w
        cov = cov + spread / total
    return 0.5 * (cov + cov.T)


@numba.njit(cache=True, nogil=True)
def _score_window(like, pts, cx, cy, yaws, nx, step, res):  # pragma: no cover - compiled
    """(len(yaws), 2 nx + 1, 2 nx + 1) summed likelihood of `pts` at every pose of the window."""
    n = like.shape[0]
    half = n / 2.0
    w = 2 * nx + 1
    out = np.zeros((yaws.shape[0], w, w), np.float32)
    for a in range(yaws.shape[0]):
        c, s = math.cos(yaws[a]), math.sin(yaws[a])
        for k in range(pts.shape[0]):
            qx = (c * pts[k, 0] - s * pts[k, 1] + cx) / res + half
            qy = (s * pts[k, 0] + c * pts[k, 1] + cy) / res + half
            for iy in range(w):
                v = int(math.floor(qy + (iy - nx) * step / res))
                if v < 0 or v >= n:
                    continue
                for ix in range(w):
                    u = int(math.floor(qx + (ix - nx) * step / res))
                    if 0 <= u < n:
                        out[a, iy, ix] += like[v, u]
    return out


def search(field: np.ndarray, pts: np.ndarray, center: np.ndarray, *, res: float, xy_window: float, yaw_window: float,
           xy_step: float, yaw_step: float, sigma: float, peaks: int, separation: float,
           yaw_separation: float) -> list[tuple[np.ndarray, float]]:
    """Up to `peaks` best poses of a window around `center`, each (pose, score), best first.

    Score: mean likelihood exp(-d^2 / 2 sigma^2) of the points; peaks are at least `separation`
    metres or `yaw_separation` radians apart.
    """
    if len(pts) == 0:
        return []
    like = _likelihood(field, sigma)
    nx = max(int(math.ceil(xy_window / xy_step)), 0)
    na = max(int(math.ceil(yaw_window / yaw_step)), 0)
    yaws = center[2] + np.arange(-na, na + 1) * yaw_step
    sc = _score_window(like, np.ascontiguousarray(pts, np.float64), float(center[0]), float(center[1]), yaws, nx,
                       float(xy_step), float(res)) / len(pts)
    order = np.argsort(sc.ravel())[::-1]
    out: list[tuple[np.ndarray, float]] = []
    w = 2 * nx + 1
    for idx in order[:4096]:
        a, iy, ix = idx // (w * w), (idx // w) % w, idx % w
        pose = np.array([center[0] + (ix - nx) * xy_step, center[1] + (iy - nx) * xy_step, yaws[a]])
        if any(math.hypot(*(pose[:2] - p[:2])) < separation and abs(pose[2] - p[2]) < yaw_separation for p, _ in out):
            continue
        out.append((pose, float(sc.ravel()[idx])))
        if len(out) >= peaks:
            break
    return out


def _likelihood(field: np.ndarray, sigma: float) -> np.ndarray:
    """exp(-d^2 / 2 sigma^2) of each cell's distance d to the nearest obstacle (float32)."""
    return np.exp(-(field.astype(np.float64) ** 2) / (2 * sigma * sigma)).astype(np.float32)


def scores(field: np.ndarray, pts: np.ndarray, poses: np.ndarray, *, res: float, sigma: float) -> np.ndarray:
    """`search`'s score of each of `poses` (k, 3): the mean likelihood exp(-d^2 / 2 sigma^2) of the points."""
    poses = np.asarray(poses, np.float64).reshape(-1, 3)
    if len(pts) == 0:
        return np.zeros(len(poses))
    like = _likelihood(field, sigma)
    pts = np.ascontiguousarray(pts, np.float64)
    return np.array([_score_window(like, pts, float(x), float(y), np.array([float(yaw)]), 0, 1.0, float(res))[0, 0, 0]
                     for x, y, yaw in poses]) / len(pts)


def score(field: np.ndarray, pts: np.ndarray, pose: np.ndarray, *, res: float, sigma: float) -> float:
    """`search`'s score of one `pose` (see `scores`)."""
    return float(scores(field, pts, pose, res=res, sigma=sigma)[0])


@numba.njit(cache=True, nogil=True)
def stats(logodds, field, pts, pose, res, inlier_dist, occupied, free):  # pragma: no cover - compiled
    """(observed, inliers, contradictions) counts of `pts` moved by `pose` onto a grid: landing on an
    observed cell, within `inlier_dist` of an obstacle, on a cell seen free (log-odds < `free`) and
    farther than 2 cells from any obstacle."""
    n = logodds.shape[0]
    half = n / 2.0
    c, s = math.cos(pose[2]), math.sin(pose[2])
    seen, inl, bad = 0, 0, 0
    for k in range(pts.shape[0]):
        u = int(math.floor((pose[0] + c * pts[k, 0] - s * pts[k, 1]) / res + half))
        v = int(math.floor((pose[1] + s * pts[k, 0] + c * pts[k, 1]) / res + half))
        if u < 0 or v < 0 or u >= n or v >= n:
            continue
        lo = logodds[v, u]
        d = field[v, u]
        if lo == 0.0 and d > inlier_dist:
            continue
        seen += 1
        if d <= inlier_dist:
            inl += 1
        elif lo < free and d > 2 * res:
            bad += 1
    return seen, inl, bad
