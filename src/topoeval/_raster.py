"""The cell walk shared by everything that traces rays through a grid."""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def walk_length(x0, y0, x1, y1):  # pragma: no cover - compiled
    """How many cells `walk` visits from (x0, y0) to (x1, y1): moves + 1."""
    return abs(int(math.floor(x1)) - int(math.floor(x0))) + abs(int(math.floor(y1)) - int(math.floor(y0))) + 1


@numba.njit(cache=True, nogil=True)
def walk(x0, y0, x1, y1, cols, rows):  # pragma: no cover - compiled
    """The cells a ray from (x0, y0) to (x1, y1) (cell units) crosses, in order (Amanatides-Woo),
    start cell first and the walk's last cell last, written to `cols`, `rows`; returns their count.
    Cells outside any grid are included: callers clip."""
    cx, cy = int(math.floor(x0)), int(math.floor(y0))
    ex, ey = int(math.floor(x1)), int(math.floor(y1))
    dx, dy = x1 - x0, y1 - y0
    sx = 1 if dx > 0 else -1
    sy = 1 if dy > 0 else -1
    tdx = abs(1.0 / dx) if dx != 0 else np.inf
    tdy = abs(1.0 / dy) if dy != 0 else np.inf
    tmx = ((cx + 1 - x0) if dx > 0 else (x0 - cx)) * tdx if dx != 0 else np.inf
    tmy = ((cy + 1 - y0) if dy > 0 else (y0 - cy)) * tdy if dy != 0 else np.inf
    steps = abs(ex - cx) + abs(ey - cy)
    for i in range(steps + 1):
        cols[i] = cx
        rows[i] = cy
        if i == steps:
            break
        if tmx < tmy:
            cx += sx
            tmx += tdx
        else:
            cy += sy
            tmy += tdy
    return steps + 1


@numba.njit(cache=True, nogil=True)
def walk_buffers(x0, y0, ends):  # pragma: no cover - compiled
    """(cols, rows) buffers long enough for the walk from (x0, y0) to any of `ends` (K, 2)."""
    n = 1
    for k in range(ends.shape[0]):
        n = max(n, walk_length(x0, y0, ends[k, 0], ends[k, 1]))
    return np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
