"""The cell walk shared by everything that traces rays through a grid, and the log-odds ray update
of the mappers' occupancy grids."""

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


@numba.njit(cache=True, nogil=True)
def integrate_rays(logodds, mark, frame_id, x0, y0, ends, hit, ray, l_hit, l_miss, l_min, l_max, foot_rad,
                   stamp, t):  # pragma: no cover - compiled
    """One frame of rays from (x0, y0) to `ends` (K, 2), all in cell coordinates, into `logodds`.

    `hit` marks returns, `ray` the points whose ray is free (up to a return's cell, through a
    free end's cell). Returns go first, so that rays of the same frame do not clear them; then
    the footprint disc of `foot_rad` cells around the start, which is free; then the rays. Each
    cell is updated once per frame (`mark` holds the frame id of its last update). Where `stamp`
    is not empty, every updated cell gets time `t` there.
    """
    h, w = logodds.shape
    timed = stamp.shape[0] > 0
    for k in range(ends.shape[0]):
        if hit[k]:
            c, r = int(math.floor(ends[k, 0])), int(math.floor(ends[k, 1]))
            if 0 <= r < h and 0 <= c < w and mark[r, c] != frame_id:
                mark[r, c] = frame_id
                logodds[r, c] = min(logodds[r, c] + l_hit, l_max)
                if timed:
                    stamp[r, c] = t
    fr, fc = int(math.floor(y0)), int(math.floor(x0))
    rad = int(math.ceil(foot_rad))
    for dr in range(-rad, rad + 1):
        for dc in range(-rad, rad + 1):
            if dr * dr + dc * dc <= foot_rad * foot_rad:
                r, c = fr + dr, fc + dc
                if 0 <= r < h and 0 <= c < w and mark[r, c] != frame_id:
                    mark[r, c] = frame_id
                    logodds[r, c] = max(logodds[r, c] + l_miss, l_min)
                    if timed:
                        stamp[r, c] = t
    cols, rows = walk_buffers(x0, y0, ends)
    for k in range(ends.shape[0]):
        if not ray[k]:
            continue
        n = walk(x0, y0, ends[k, 0], ends[k, 1], cols, rows)
        for i in range(n - 1 if hit[k] else n):
            cx, cy = cols[i], rows[i]
            if 0 <= cx < w and 0 <= cy < h and mark[cy, cx] != frame_id:
                mark[cy, cx] = frame_id
                logodds[cy, cx] = max(logodds[cy, cx] + l_miss, l_min)
                if timed:
                    stamp[cy, cx] = t
