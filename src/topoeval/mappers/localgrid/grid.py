"""The local occupancy grid each `localgrid` location keeps, in its own frame, and its kernels.

A grid is n x n cells of `resolution` metres centred on its location: the point (x, y) of the
location's frame (x forward) lies at continuous cell coordinates (col, row) = (x, y) / resolution
+ n / 2. Cells hold log-odds (positive: occupied); rays go in with `_raster.integrate_rays`. The
kernels carry a grid over into a nearby location's frame, find obstacle cells, test whether a
straight segment keeps a robot's clearance, and compute a polar place descriptor.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..._raster import integrate_rays
from .pose_graph import transform

#: log-odds a ray's end on a return adds, one pass takes off, and the bounds a cell is kept within
HIT, MISS, LOGODDS_MIN, LOGODDS_MAX = 0.85, -0.4, -2.0, 3.5
_NO_STAMP = np.zeros((0, 0))  # local grids keep no update times


@numba.njit(cache=True, nogil=True)
def carry_over(src, dst, c, s, tx, ty, scale):  # pragma: no cover - compiled
    """dst[r, c] = scale * src at the same place, where (c, s, tx, ty) maps dst cell coordinates
    into src cell coordinates (rotation cos/sin and translation, in cells)."""
    n = dst.shape[0]
    m = src.shape[0]
    for r in range(n):
        for q in range(n):
            u = q + 0.5
            v = r + 0.5
            su = c * u - s * v + tx
            sv = s * u + c * v + ty
            iu, iv = int(math.floor(su)), int(math.floor(sv))
            if 0 <= iu < m and 0 <= iv < m:
                dst[r, q] = scale * src[iv, iu]


@numba.njit(cache=True, nogil=True)
def segment_check(logodds, x0, y0, x1, y1, radius, occupied, free):  # pragma: no cover - compiled
    """For the segment (x0, y0)-(x1, y1) in cell coordinates: (blocked, known, samples).

    blocked: some cell whose centre is within `radius` cells of the segment has log-odds above
    `occupied`, or the disc around the segment leaves the grid. known: (S,) bool per centre-line
    sample (every half cell), whether the cell there is observed free (log-odds below `free`).
    """
    h, w = logodds.shape
    dx, dy = x1 - x0, y1 - y0
    ll = dx * dx + dy * dy
    lo_c = int(math.floor(min(x0, x1) - radius))
    hi_c = int(math.floor(max(x0, x1) + radius))
    lo_r = int(math.floor(min(y0, y1) - radius))
    hi_r = int(math.floor(max(y0, y1) + radius))
    length = math.sqrt(ll)
    ns = max(int(math.ceil(length * 2.0)), 1) + 1
    known = np.zeros(ns, np.bool_)
    if lo_c < 0 or lo_r < 0 or hi_c >= w or hi_r >= h:
        return True, known
    r2 = radius * radius
    for r in range(lo_r, hi_r + 1):
        py = r + 0.5
        for q in range(lo_c, hi_c + 1):
            if logodds[r, q] <= occupied:
                continue
            px = q + 0.5
            t = 0.0
            if ll > 0:
                t = ((px - x0) * dx + (py - y0) * dy) / ll
                t = min(max(t, 0.0), 1.0)
            ex, ey = x0 + t * dx - px, y0 + t * dy - py
            if ex * ex + ey * ey <= r2:
                return True, known
    for k in range(ns):
        t = k / (ns - 1)
        q = int(math.floor(x0 + t * dx))
        r = int(math.floor(y0 + t * dy))
        known[k] = logodds[r, q] < free
    return False, known


@numba.njit(cache=True, nogil=True)
def polar_descriptor(logodds, occupied, cx, cy, yaw, rings, sectors, radius_cells):  # pragma: no cover - compiled
    """(rings, sectors) occupancy of polar bins around cell coordinates (cx, cy), sectors counted
    from heading `yaw` (Scan Context style)."""
    n = logodds.shape[0]
    out = np.zeros((rings, sectors), np.float32)
    lo_r = max(int(cy - radius_cells), 0)
    hi_r = min(int(cy + radius_cells) + 1, n)
    lo_c = max(int(cx - radius_cells), 0)
    hi_c = min(int(cx + radius_cells) + 1, n)
    for r in range(lo_r, hi_r):
        for q in range(lo_c, hi_c):
            if logodds[r, q] > occupied:
                x, y = q + 0.5 - cx, r + 0.5 - cy
                d = math.sqrt(x * x + y * y)
                if d >= radius_cells:
                    continue
                a = (math.atan2(y, x) - yaw) % (2 * math.pi)
                ri = min(int(d / radius_cells * rings), rings - 1)
                si = min(int(a / (2 * math.pi) * sectors), sectors - 1)
                out[ri, si] = 1.0
    return out


class LocalGrid:
    """Log-odds occupancy of one location, n x n cells in the location's frame.

    logodds: (n, n) float32; resolution: metres per cell. `version` counts updates, so derived
    fields (distance field, descriptor) can be cached.
    """

    __slots__ = ("logodds", "resolution", "version")

    def __init__(self, n: int, resolution: float) -> None:
        self.logodds = np.zeros((n, n), np.float32)
        self.resolution = float(resolution)
        self.version = 0

    @property
    def n(self) -> int:
        return self.logodds.shape[0]

    def to_cells(self, xy: np.ndarray) -> np.ndarray:
        """(K, 2) continuous cell coordinates (col, row) of points (K, 2) in the location's frame."""
        return np.asarray(xy, np.float64) / self.resolution + self.n / 2.0

    def to_metres(self, cells: np.ndarray) -> np.ndarray:
        return (np.asarray(cells, np.float64) - self.n / 2.0) * self.resolution

    def integrate(self, mark: np.ndarray, frame: int, rel: np.ndarray, ends: np.ndarray, is_hit: np.ndarray,
                  is_ray: np.ndarray, foot_radius: float) -> None:
        """Put one frame's rays in: the robot at `rel` (x, y, yaw in this frame), ray ends `ends`
        (K, 2, robot frame); `foot_radius` metres around the robot are free. `mark` (n, n) int32
        with `frame` keeps a cell from being counted twice in one frame."""
        rel = np.asarray(rel, np.float64)
        o = self.to_cells(rel[None, :2])[0]
        integrate_rays(self.logodds, mark, np.int32(frame), float(o[0]), float(o[1]),
                       np.ascontiguousarray(self.to_cells(transform(rel, ends))), is_hit, is_ray, HIT, MISS, LOGODDS_MIN, LOGODDS_MAX,
                       foot_radius / self.resolution, _NO_STAMP, 0.0)
        self.version += 1

    def obstacle_points(self, occupied: float, spacing: float) -> np.ndarray:
        """(K, 2) metres: centres of occupied cells, thinned to one per `spacing` square."""
        rows, cols = np.nonzero(self.logodds > occupied)
        if len(rows) == 0:
            return np.zeros((0, 2))
        xy = self.to_metres(np.column_stack([cols + 0.5, rows + 0.5]))
        return thin(xy, spacing)

    def carry_from(self, src: "LocalGrid", pose_in_src: np.ndarray, scale: float) -> None:
        """Fill from `src`, whose frame sees this grid's location at `pose_in_src` (x, y, yaw)."""
        res = self.resolution
        c, s = math.cos(pose_in_src[2]), math.sin(pose_in_src[2])
        half_d, half_s = self.n / 2.0, src.n / 2.0
        # dst cell (u, v) -> metres in dst -> metres in src -> src cells
        tx = pose_in_src[0] / res + half_s - (c * half_d - s * half_d)
        ty = pose_in_src[1] / res + half_s - (s * half_d + c * half_d)
        carry_over(src.logodds, self.logodds, c, s, tx, ty, scale)
        self.version += 1


def thin(xy: np.ndarray, spacing: float) -> np.ndarray:
    """One point per `spacing` square (the first in order), order kept."""
    if len(xy) == 0:
        return xy
    key = np.floor(xy / spacing).astype(np.int64)
    k = (key[:, 0] << 32) + (key[:, 1] & 0xFFFFFFFF)
    _, first = np.unique(k, return_index=True)
    return xy[np.sort(first)]


@numba.njit(cache=True, nogil=True)
def clear_from_centre(logodds, field, cells, clearance, free):  # pragma: no cover - compiled
    """(K,) whether the straight way from the grid centre to each of `cells` (K, 2, cell
    coordinates) runs over observed free cells (log-odds < `free`) at least `clearance` metres
    from obstacles (`field`: distance to the nearest obstacle, metres)."""
    n = logodds.shape[0]
    h = n / 2.0
    out = np.zeros(cells.shape[0], np.bool_)
    for k in range(cells.shape[0]):
        dx, dy = cells[k, 0] - h, cells[k, 1] - h
        ns = int(math.ceil(math.sqrt(dx * dx + dy * dy) * 2.0)) + 1
        ok = True
        for s in range(ns + 1):
            t = s / ns
            q = int(math.floor(h + t * dx))
            r = int(math.floor(h + t * dy))
            if q < 0 or r < 0 or q >= n or r >= n or logodds[r, q] >= free or field[r, q] < clearance:
                ok = False
                break
        out[k] = ok
    return out
