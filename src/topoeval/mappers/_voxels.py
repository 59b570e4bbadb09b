"""A 3D log-odds voxel map that grows in x and y with the robot's travel (fixed height span).

Voxel (i, j, k) = (row along y, column along x, layer along z) covers [j, j + 1) x [i, i + 1) x
[k, k + 1) in voxels from the map's corner; the corner sits on a multiple of the voxel size, so
(i, j) + offset are stable world indices while the map grows. Each frame updates a voxel at most
once: a voxel holding a return is a hit, one only crossed by rays a miss.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def _integrate3(logodds, mark, frame_id, o, ends, hit, l_hit, l_miss, l_min, l_max):  # pragma: no cover - compiled
    ny, nx, nz = logodds.shape
    for k in range(ends.shape[0]):
        if hit[k]:
            i, j, l = int(math.floor(ends[k, 1])), int(math.floor(ends[k, 0])), int(math.floor(ends[k, 2]))
            if 0 <= i < ny and 0 <= j < nx and 0 <= l < nz and mark[i, j, l] != frame_id:
                mark[i, j, l] = frame_id
                logodds[i, j, l] = min(logodds[i, j, l] + l_hit, l_max)
    for k in range(ends.shape[0]):
        x0, y0, z0 = o[0], o[1], o[2]
        x1, y1, z1 = ends[k, 0], ends[k, 1], ends[k, 2]
        cx, cy, cz = int(math.floor(x0)), int(math.floor(y0)), int(math.floor(z0))
        ex, ey, ez = int(math.floor(x1)), int(math.floor(y1)), int(math.floor(z1))
        dx, dy, dz = x1 - x0, y1 - y0, z1 - z0
        sx = 1 if dx > 0 else -1
        sy = 1 if dy > 0 else -1
        sz = 1 if dz > 0 else -1
        tdx = abs(1.0 / dx) if dx != 0 else np.inf
        tdy = abs(1.0 / dy) if dy != 0 else np.inf
        tdz = abs(1.0 / dz) if dz != 0 else np.inf
        tmx = ((cx + 1 - x0) if dx > 0 else (x0 - cx)) * tdx if dx != 0 else np.inf
        tmy = ((cy + 1 - y0) if dy > 0 else (y0 - cy)) * tdy if dy != 0 else np.inf
        tmz = ((cz + 1 - z0) if dz > 0 else (z0 - cz)) * tdz if dz != 0 else np.inf
        steps = abs(ex - cx) + abs(ey - cy) + abs(ez - cz)
        last = steps if hit[k] else steps + 1
        for s in range(last):
            if 0 <= cy < ny and 0 <= cx < nx and 0 <= cz < nz and mark[cy, cx, cz] != frame_id:
                mark[cy, cx, cz] = frame_id
                logodds[cy, cx, cz] = max(logodds[cy, cx, cz] + l_miss, l_min)
            if s == steps:
                break
            if tmx < tmy and tmx < tmz:
                cx += sx
                tmx += tdx
            elif tmy < tmz:
                cy += sy
                tmy += tdy
            else:
                cz += sz
                tmz += tdz


@numba.njit(cache=True, nogil=True)
def _first_per_voxel(lin, hit, stamp, frame_id):  # pragma: no cover - compiled
    """Mask of the first return in each end voxel (code `lin` >= -1), else of its first free end."""
    keep = np.zeros(lin.shape[0], np.bool_)
    for want in (True, False):
        for k in range(lin.shape[0]):
            if hit[k] == want and stamp[lin[k] + 1] != frame_id:
                stamp[lin[k] + 1] = frame_id
                keep[k] = True
    return keep


@numba.njit(cache=True, nogil=True)
def _cell_range(ends, origin, voxel):  # pragma: no cover - compiled
    """Smallest and largest (row, col) cell of the points' and the origin's x, y, in one pass."""
    r, c = math.floor(origin[1] / voxel), math.floor(origin[0] / voxel)
    lo = np.array([r, c], np.int64)
    hi = lo.copy()
    for k in range(ends.shape[0]):
        r, c = math.floor(ends[k, 1] / voxel), math.floor(ends[k, 0] / voxel)
        lo[0], lo[1] = min(lo[0], r), min(lo[1], c)
        hi[0], hi[1] = max(hi[0], r), max(hi[1], c)
    return lo, hi


@numba.njit(cache=True, nogil=True)
def _voxel_codes(ends, voxel, row0, col0, zv, nx, nz):  # pragma: no cover - compiled
    """`to_voxels` of the points and each one's end-voxel code (layer clipped to [-1, nz]), with
    the smallest and largest code: the same operations in the same order as the array version."""
    v = np.empty((ends.shape[0], 3))
    lin = np.empty(ends.shape[0], np.int64)
    lo, hi = np.iinfo(np.int64).max, np.iinfo(np.int64).min
    for k in range(ends.shape[0]):
        a = ends[k, 0] / voxel - col0
        b = ends[k, 1] / voxel - row0
        c = ends[k, 2] / voxel - zv
        v[k, 0], v[k, 1], v[k, 2] = a, b, c
        code = (math.floor(b) * nx + math.floor(a)) * (nz + 2) + min(max(math.floor(c), -1), nz)
        lin[k] = code
        lo, hi = min(lo, code), max(hi, code)
    return v, lin, lo, hi


class GrowingVoxels:
    """Log-odds voxels, (ny, nx, nz) float32, over heights [z0, z0 + nz * voxel); unobserved voxels are 0."""

    def __init__(self, voxel: float, z0: float, height: float, *, l_hit: float = 0.85, l_miss: float = -0.4,
                 l_min: float = -2.0, l_max: float = 3.5, chunk_m: float = 8.0) -> None:
        self.voxel = float(voxel)
        self.z0 = float(z0)
        self.nz = max(int(math.ceil(height / self.voxel)), 1)
        self.l_hit, self.l_miss, self.l_min, self.l_max = l_hit, l_miss, l_min, l_max
        self.chunk = max(int(round(chunk_m / self.voxel)), 8)
        self.offset = np.zeros(2, np.int64)  # world (row, col) of voxel (0, 0, .)
        self.logodds = np.zeros((0, 0, self.nz), np.float32)
        # the frame tag (1-255) that last updated each voxel: a byte keeps the rays' working set small
        self.mark = np.zeros((0, 0, self.nz), np.uint8)
        self._stamp = np.zeros(0, np.int32)  # frame that last claimed each end-voxel code
        self.frames = 0

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.logodds.shape  # type: ignore[return-value]

    def to_voxels(self, xyz: np.ndarray) -> np.ndarray:
        """(K, 3) continuous local voxel coordinates (x, y, z order) of world points."""
        v = np.asarray(xyz, np.float64).reshape(-1, 3) / self.voxel
        v[:, 0] -= self.offset[1]
        v[:, 1] -= self.offset[0]
        v[:, 2] -= self.z0 / self.voxel
        return v

    def centres(self, i: np.ndarray, j: np.ndarray, k: np.ndarray) -> np.ndarray:
        """(K, 3) world centres of local voxels (row i, column j, layer k)."""
        return np.column_stack([(j + self.offset[1] + 0.5) * self.voxel, (i + self.offset[0] + 0.5) * self.voxel,
                                self.z0 + (k + 0.5) * self.voxel])

    def _fit(self, lo: np.ndarray, hi: np.ndarray) -> None:
        ny, nx, _ = self.shape
        if ny and np.all(lo >= self.offset) and np.all(hi < self.offset + (ny, nx)):
            return
        if ny == 0:
            new_lo, new_hi = lo - self.chunk, hi + self.chunk
        else:
            new_lo = np.minimum(self.offset, lo - self.chunk)
            new_hi = np.maximum(self.offset + (ny, nx) - 1, hi + self.chunk)
        nny, nnx = (new_hi - new_lo + 1).astype(int)
        lod = np.zeros((nny, nnx, self.nz), np.float32)
        mk = np.zeros((nny, nnx, self.nz), np.uint8)
        r0, c0 = (self.offset - new_lo).astype(int)
        if ny:
            lod[r0:r0 + ny, c0:c0 + nx] = self.logodds
            mk[r0:r0 + ny, c0:c0 + nx] = self.mark
        self.logodds, self.mark, self.offset = lod, mk, new_lo.astype(np.int64)

    def frame_tag(self) -> np.uint8:
        """The current frame's tag in `mark`: 1-255 in turn, every tag cleared before it comes back."""
        tag = (self.frames - 1) % 255 + 1
        if tag == 1 and self.frames > 1:
            self.mark[...] = 0
        return np.uint8(tag)

    def integrate(self, origin: np.ndarray, ends: np.ndarray, hit: np.ndarray) -> None:
        """Rays from the world point `origin` (3,) to each of the (K, 3) world points; `hit` marks returns."""
        ends = np.ascontiguousarray(ends, np.float64).reshape(-1, 3)
        lo, hi = _cell_range(ends, np.asarray(origin, np.float64), self.voxel)
        self._fit(lo - 1, hi + 1)
        # one ray per end voxel: a return wins over a free end
        v, lin, lmin, lmax = _voxel_codes(ends, self.voxel, float(self.offset[0]), float(self.offset[1]),
                                          self.z0 / self.voxel, self.shape[1], self.nz)
        hit = np.ascontiguousarray(np.asarray(hit, bool))
        size = self.shape[0] * self.shape[1] * (self.nz + 2) + 1
        if len(lin) and (lmin < -1 or lmax >= size - 1):
            raise AssertionError("an end voxel lies outside the grown map")  # _fit keeps a margin: cannot happen
        if len(self._stamp) != size:
            self._stamp = np.zeros(size, np.int32)
        self.frames += 1
        sel = np.flatnonzero(_first_per_voxel(lin, hit, self._stamp, np.int32(self.frames)))
        _integrate3(self.logodds, self.mark, self.frame_tag(), self.to_voxels(np.asarray(origin)[None])[0],
                    np.ascontiguousarray(v[sel]), np.ascontiguousarray(hit[sel]),
                    self.l_hit, self.l_miss, self.l_min, self.l_max)
