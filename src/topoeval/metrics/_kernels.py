"""Compiled grid geometry: exact segment tests, line-of-sight coverage, any-angle visibility graphs.

All kernels work in continuous cell coordinates of the map frame: point (u, v) = (col, row) in
cells, cell (r, c) covering [c, c + 1) x [r, r + 1). `blocked` is an (H, W) uint8 array (1 = a path
may not enter); everything outside the grid is blocked.

Free space is the union of the closed free cells, minus "pinch" lattice points where two blocked
cells touch diagonally. A segment is free when every point of it lies in free space: it may run
along an obstacle's side or touch a single obstacle corner, but never enters an obstacle cell,
never runs between two blocked cells, and never slips through a diagonal pinch.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

EPS = 1e-9  # coordinates within EPS cells of a grid line are on it


@njit(cache=True, inline="always")
def _cell_blocked(blocked, r, c):
    if r < 0 or c < 0 or r >= blocked.shape[0] or c >= blocked.shape[1]:
        return True
    return blocked[r, c] != 0


@njit(cache=True)
def _snap(x):
    k = math.floor(x + 0.5)
    if abs(x - k) < EPS:
        return float(k)
    return x


@njit(cache=True)
def _point_blocked(blocked, x, y):
    """Is the point (x, y) outside free space? x, y already snapped."""
    xi = x == math.floor(x)
    yi = y == math.floor(y)
    c = int(math.floor(x))
    r = int(math.floor(y))
    if xi and yi:
        sw = _cell_blocked(blocked, r - 1, c - 1)
        se = _cell_blocked(blocked, r - 1, c)
        nw = _cell_blocked(blocked, r, c - 1)
        ne = _cell_blocked(blocked, r, c)
        return (sw and ne) or (nw and se)
    if xi:
        return _cell_blocked(blocked, r, c - 1) and _cell_blocked(blocked, r, c)
    if yi:
        return _cell_blocked(blocked, r - 1, c) and _cell_blocked(blocked, r, c)
    return _cell_blocked(blocked, r, c)


@njit(cache=True)
def _piece_blocked(blocked, ax, ay, dx, dy, on_vline, on_hline, t0, t1):
    """Is the open piece of the segment between parameters t0 < t1 (no grid crossing inside) blocked?"""
    tm = 0.5 * (t0 + t1)
    mx = ax + tm * dx
    my = ay + tm * dy
    if on_vline:
        c = int(ax)
        r = int(math.floor(my))
        return _cell_blocked(blocked, r, c - 1) and _cell_blocked(blocked, r, c)
    if on_hline:
        r = int(ay)
        c = int(math.floor(mx))
        return _cell_blocked(blocked, r - 1, c) and _cell_blocked(blocked, r, c)
    return _cell_blocked(blocked, int(math.floor(my)), int(math.floor(mx)))


@njit(cache=True)
def segment_blocked(blocked, ax, ay, bx, by):
    """True when the segment (ax, ay)-(bx, by) (cell units) leaves free space anywhere."""
    ax = _snap(ax)
    ay = _snap(ay)
    bx = _snap(bx)
    by = _snap(by)
    if _point_blocked(blocked, ax, ay) or _point_blocked(blocked, bx, by):
        return True
    dx = bx - ax
    dy = by - ay
    if dx == 0.0 and dy == 0.0:
        return False
    on_vline = dx == 0.0 and ax == math.floor(ax)
    on_hline = dy == 0.0 and ay == math.floor(ay)
    # next grid line crossed in x and in y, as integers, and their parameters
    inf = np.inf
    if dx > 0:
        nx = math.floor(ax) + 1.0
        sx = 1.0
    elif dx < 0:
        nx = math.ceil(ax) - 1.0
        sx = -1.0
    else:
        nx = 0.0
        sx = 0.0
    if dy > 0:
        ny = math.floor(ay) + 1.0
        sy = 1.0
    elif dy < 0:
        ny = math.ceil(ay) - 1.0
        sy = -1.0
    else:
        ny = 0.0
        sy = 0.0
    tx = (nx - ax) / dx if dx != 0.0 else inf
    ty = (ny - ay) / dy if dy != 0.0 else inf
    # parameter tolerance equivalent to EPS cells along the longer axis
    teps = EPS / max(abs(dx), abs(dy))
    t = 0.0
    while True:
        tn = min(tx, ty)
        if tn >= 1.0 - teps:
            return _piece_blocked(blocked, ax, ay, dx, dy, on_vline, on_hline, t, 1.0)
        if _piece_blocked(blocked, ax, ay, dx, dy, on_vline, on_hline, t, tn):
            return True
        hit_x = abs(tx - tn) <= teps
        hit_y = abs(ty - tn) <= teps
        px = nx if hit_x else _snap(ax + tn * dx)
        py = ny if hit_y else _snap(ay + tn * dy)
        if _point_blocked(blocked, px, py):
            return True
        if hit_x:
            nx += sx
            tx = (nx - ax) / dx
        if hit_y:
            ny += sy
            ty = (ny - ay) / dy
        t = tn


@njit(cache=True, parallel=True)
def segments_blocked(blocked, a, b):
    """(M,) bool: segment_blocked for each row of the (M, 2) endpoint arrays a, b."""
    m = a.shape[0]
    out = np.zeros(m, dtype=np.bool_)
    for i in prange(m):
        out[i] = segment_blocked(blocked, a[i, 0], a[i, 1], b[i, 0], b[i, 1])
    return out


@njit(cache=True, parallel=True)
def coverage_mask(blocked, region, points, radius):
    """Cells of `region` whose centre is visible (free segment) from some point within `radius`.

    points: (K, 2) viewpoints in cell units; radius in cells. Returns an (H, W) bool array.
    """
    h, w = region.shape
    covered = np.zeros((h, w), dtype=np.bool_)
    r2 = radius * radius
    for k in prange(points.shape[0]):
        px = points[k, 0]
        py = points[k, 1]
        if _point_blocked(blocked, _snap(px), _snap(py)):
            continue
        r0 = max(0, int(math.floor(py - radius - 0.5)))
        r1 = min(h - 1, int(math.ceil(py + radius - 0.5)))
        c0 = max(0, int(math.floor(px - radius - 0.5)))
        c1 = min(w - 1, int(math.ceil(px + radius - 0.5)))
        for r in range(r0, r1 + 1):
            cy = r + 0.5
            for c in range(c0, c1 + 1):
                if covered[r, c] or not region[r, c]:
                    continue
                cx = c + 0.5
                if (cx - px) ** 2 + (cy - py) ** 2 > r2:
                    continue
                if not segment_blocked(blocked, px, py, cx, cy):
                    covered[r, c] = True
    return covered


# --- exact any-angle shortest paths -----------------------------------------------------------
def convex_corners(blocked: np.ndarray, region: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Lattice points where exactly one of the four incident cells is blocked: the only places a
    shortest path can bend. Returns (C, 2) float coordinates (x, y) and (C,) quadrant codes of the
    blocked cell (0 SW, 1 SE, 2 NW, 3 NE). With `region`, keep corners touching a region cell."""
    h, w = blocked.shape
    pad = np.ones((h + 2, w + 2), dtype=bool)
    pad[1:-1, 1:-1] = blocked != 0
    # lattice point (y=j, x=i) has cells SW (j-1, i-1), SE (j-1, i), NW (j, i-1), NE (j, i); in pad +1
    sw = pad[:-1, :-1]
    se = pad[:-1, 1:]
    nw = pad[1:, :-1]
    ne = pad[1:, 1:]
    count = sw.astype(np.int8) + se + nw + ne
    one = count == 1
    if region is not None:
        rp = np.zeros((h + 2, w + 2), dtype=bool)
        rp[1:-1, 1:-1] = region
        one &= rp[:-1, :-1] | rp[:-1, 1:] | rp[1:, :-1] | rp[1:, 1:]
    j, i = np.nonzero(one)
    quad = np.where(sw[j, i], 0, np.where(se[j, i], 1, np.where(nw[j, i], 2, 3))).astype(np.int8)
    return np.column_stack([i, j]).astype(np.float64), quad


@njit(cache=True, inline="always")
def _tangent(quad, dx, dy):
    """Does a line with direction (dx, dy) through a corner stay out of its blocked quadrant?"""
    p = dx * dy
    if quad == 0 or quad == 3:
        return p <= 0.0
    return p >= 0.0


@njit(cache=True, parallel=True)
def corner_visibility(blocked, corners, quad):
    """Bit-packed upper-triangular visibility among corners, for pairs tangent at both ends."""
    n = corners.shape[0]
    nbytes = (n + 7) // 8
    bits = np.zeros((n, nbytes), dtype=np.uint8)
    for a in prange(n):
        ax = corners[a, 0]
        ay = corners[a, 1]
        qa = quad[a]
        for b in range(a + 1, n):
            dx = corners[b, 0] - ax
            dy = corners[b, 1] - ay
            if not _tangent(qa, dx, dy) or not _tangent(quad[b], dx, dy):
                continue
            if not segment_blocked(blocked, ax, ay, corners[b, 0], corners[b, 1]):
                bits[a, b >> 3] |= np.uint8(1 << (b & 7))
    return bits


@njit(cache=True)
def _heap_push(hk, hv, size, key, val):
    i = size
    hk[i] = key
    hv[i] = val
    while i > 0:
        p = (i - 1) >> 1
        if hk[p] <= hk[i]:
            break
        hk[p], hk[i] = hk[i], hk[p]
        hv[p], hv[i] = hv[i], hv[p]
        i = p
    return size + 1


@njit(cache=True)
def _heap_pop(hk, hv, size):
    key = hk[0]
    val = hv[0]
    size -= 1
    hk[0] = hk[size]
    hv[0] = hv[size]
    i = 0
    while True:
        l = 2 * i + 1
        if l >= size:
            break
        m = l
        if l + 1 < size and hk[l + 1] < hk[l]:
            m = l + 1
        if hk[i] <= hk[m]:
            break
        hk[m], hk[i] = hk[i], hk[m]
        hv[m], hv[i] = hv[i], hv[m]
        i = m
    return key, val, size


@njit(cache=True)
def _visible_corners(blocked, corners, quad, px, py, out):
    """Indices of corners visible from point p (tangent at the corner end); returns count."""
    k = 0
    for c in range(corners.shape[0]):
        dx = px - corners[c, 0]
        dy = py - corners[c, 1]
        if not _tangent(quad[c], dx, dy):
            continue
        if not segment_blocked(blocked, px, py, corners[c, 0], corners[c, 1]):
            out[k] = c
            k += 1
    return k


@njit(cache=True, parallel=True)
def pair_shortest_paths(blocked, corners, quad, indptr, indices, weights, starts, goals):
    """Exact any-angle shortest path length for each (start, goal) pair (cell units; inf if none).

    A* on the reduced visibility graph (CSR: indptr, indices, weights) of the convex corners,
    with the start and goal joined to the corners they see.
    """
    n = corners.shape[0]
    m = starts.shape[0]
    out = np.full(m, np.inf)
    for i in prange(m):
        sx, sy = starts[i, 0], starts[i, 1]
        gx, gy = goals[i, 0], goals[i, 1]
        if not segment_blocked(blocked, sx, sy, gx, gy):
            out[i] = math.sqrt((gx - sx) ** 2 + (gy - sy) ** 2)
            continue
        if n == 0:
            continue
        vis = np.empty(n, dtype=np.int64)
        ks = _visible_corners(blocked, corners, quad, sx, sy, vis)
        if ks == 0:
            continue
        gvis = np.empty(n, dtype=np.int64)
        kg = _visible_corners(blocked, corners, quad, gx, gy, gvis)
        if kg == 0:
            continue
        to_goal = np.full(n, np.inf)
        for j in range(kg):
            c = gvis[j]
            to_goal[c] = math.sqrt((gx - corners[c, 0]) ** 2 + (gy - corners[c, 1]) ** 2)
        dist = np.full(n, np.inf)
        done = np.zeros(n, dtype=np.bool_)
        cap = indices.shape[0] + ks + 1
        hk = np.empty(cap, dtype=np.float64)
        hv = np.empty(cap, dtype=np.int64)
        size = 0
        for j in range(ks):
            c = vis[j]
            d = math.sqrt((sx - corners[c, 0]) ** 2 + (sy - corners[c, 1]) ** 2)
            if d < dist[c]:
                dist[c] = d
                hgt = math.sqrt((gx - corners[c, 0]) ** 2 + (gy - corners[c, 1]) ** 2)
                size = _heap_push(hk, hv, size, d + hgt, c)
        best = np.inf
        while size > 0:
            f, c, size = _heap_pop(hk, hv, size)
            if f >= best:
                break
            if done[c]:
                continue
            done[c] = True
            dc = dist[c]
            if to_goal[c] < np.inf and dc + to_goal[c] < best:
                best = dc + to_goal[c]
            cx, cy = corners[c, 0], corners[c, 1]
            for e in range(indptr[c], indptr[c + 1]):
                nb = indices[e]
                if done[nb]:
                    continue
                nd = dc + weights[e]
                if nd < dist[nb]:
                    dist[nb] = nd
                    hgt = math.sqrt((gx - corners[nb, 0]) ** 2 + (gy - corners[nb, 1]) ** 2)
                    if size >= cap:
                        continue  # cannot happen: each edge is pushed at most once
                    size = _heap_push(hk, hv, size, nd + hgt, nb)
        out[i] = best
    return out
