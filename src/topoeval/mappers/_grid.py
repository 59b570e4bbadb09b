"""A 2D log-odds occupancy grid that grows with the robot's travel, fed with rays at given poses.

Cell (r, c) covers [c, c + 1) x [r, r + 1) in cells from the grid's lower-left corner; the corner
sits on a multiple of the resolution, so cell keys (row, col) + offset are stable world indices
while the grid grows. A frame updates each cell at most once: a cell holding a return is a hit,
a cell only crossed by rays is a miss.
"""

from __future__ import annotations

import math

import numpy as np

from .._raster import integrate_rays


class GrowingGrid:
    """Log-odds occupancy on a grid that extends itself (by `chunk_m` at a time) to fit new rays.

    logodds: (H, W) float32; stamp: (H, W) float64 seconds of the last update of each cell (NaN
    where never observed). offset: world cell index (row, col) of cell (0, 0).
    """

    def __init__(self, resolution: float, *, l_hit: float = 0.85, l_miss: float = -0.4, l_min: float = -2.0,
                 l_max: float = 3.5, chunk_m: float = 8.0) -> None:
        self.resolution = float(resolution)
        self.l_hit, self.l_miss, self.l_min, self.l_max = l_hit, l_miss, l_min, l_max
        self.chunk = max(int(round(chunk_m / self.resolution)), 8)
        self.offset = np.zeros(2, np.int64)
        self.logodds = np.zeros((0, 0), np.float32)
        self.stamp = np.zeros((0, 0), np.float64)
        self.mark = np.zeros((0, 0), np.int32)
        self.frames = 0
        # cells changed since the last `take_changes` (local rows/cols, inclusive)
        self._changed: list[int] | None = None

    @property
    def shape(self) -> tuple[int, int]:
        return self.logodds.shape  # type: ignore[return-value]

    def cells_of(self, xy: np.ndarray) -> np.ndarray:
        """(K, 2) continuous local cell coordinates (col, row) of world points (K, 2)."""
        return np.asarray(xy, np.float64) / self.resolution - self.offset[::-1]

    def cell_centres(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """(K, 2) world xy of the centres of local cells."""
        return np.column_stack([(cols + self.offset[1] + 0.5) * self.resolution,
                                (rows + self.offset[0] + 0.5) * self.resolution])

    def _fit(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """Grow so that world cells lo..hi (row, col), inclusive, are inside."""
        h, w = self.shape
        if h and np.all(lo >= self.offset) and np.all(hi < self.offset + (h, w)):
            return
        if h == 0:
            new_lo = lo - self.chunk
            new_hi = hi + self.chunk
        else:
            new_lo = np.minimum(self.offset, lo - self.chunk)
            new_hi = np.maximum(self.offset + (h, w) - 1, hi + self.chunk)
        nh, nw = (new_hi - new_lo + 1).astype(int)
        lod = np.zeros((nh, nw), np.float32)
        st = np.full((nh, nw), np.nan)
        mk = np.full((nh, nw), -1, np.int32)
        r0, c0 = (self.offset - new_lo).astype(int)
        if h:
            lod[r0:r0 + h, c0:c0 + w] = self.logodds
            st[r0:r0 + h, c0:c0 + w] = self.stamp
            mk[r0:r0 + h, c0:c0 + w] = self.mark
            if self._changed is not None:
                self._changed = [self._changed[0] + r0, self._changed[1] + c0, self._changed[2] + r0, self._changed[3] + c0]
        self.logodds, self.stamp, self.mark, self.offset = lod, st, mk, new_lo.astype(np.int64)

    def integrate(self, origin_xy: tuple[float, float], ends_xy: np.ndarray, hit: np.ndarray, t: float,
                  footprint_radius: float = 0.0) -> None:
        """Rays from `origin_xy` to each of the (K, 2) world points; `hit` (K,) marks returns."""
        ends_xy = np.asarray(ends_xy, np.float64).reshape(-1, 2)
        o = np.asarray(origin_xy, np.float64).reshape(1, 2)
        allp = np.vstack([ends_xy, o])
        wcell = np.floor(allp / self.resolution).astype(np.int64)[:, ::-1]  # (row, col)
        pad = int(math.ceil(footprint_radius / self.resolution)) + 1
        self._fit(wcell.min(axis=0) - pad, wcell.max(axis=0) + pad)
        ends = self.cells_of(ends_xy)
        start = self.cells_of(o)[0]
        self.frames += 1
        hit = np.ascontiguousarray(hit, dtype=np.bool_)
        integrate_rays(self.logodds, self.mark, np.int32(self.frames), float(start[0]), float(start[1]),
                       np.ascontiguousarray(ends), hit, np.ones(len(hit), np.bool_), self.l_hit, self.l_miss,
                       self.l_min, self.l_max, footprint_radius / self.resolution, self.stamp, float(t))
        loc = wcell - self.offset
        r0, c0 = loc.min(axis=0) - pad
        r1, c1 = loc.max(axis=0) + pad
        if self._changed is None:
            self._changed = [int(r0), int(c0), int(r1), int(c1)]
        else:
            ch = self._changed
            self._changed = [min(ch[0], int(r0)), min(ch[1], int(c0)), max(ch[2], int(r1)), max(ch[3], int(c1))]

    def take_changes(self) -> tuple[int, int, int, int] | None:
        """(r0, c0, r1, c1) local cells changed since the last call (inclusive), or None; resets it."""
        ch, self._changed = self._changed, None
        if ch is None:
            return None
        h, w = self.shape
        return max(ch[0], 0), max(ch[1], 0), min(ch[2], h - 1), min(ch[3], w - 1)
