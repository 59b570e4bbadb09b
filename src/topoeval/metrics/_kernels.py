"""Compiled grid geometry: exact segment tests, line-of-sight coverage, graph paths.

All kernels work in continuous cell coordinates of the map frame: point (u, v) = (col, row) in
cells, cell (r, c) covering [c, c + 1) x [r, r + 1). `blocked` is an (H, W) uint8 array (1 = a path
may not enter); everything outside the grid is blocked.

Free space is the union of the closed free cells, minus "pinch" lattice points where two blocked
cells touch diagonally. A segment is free when every point of it lies in free space: it may run
along an obstacle's side or touch a single obstacle corner, but never enters an obstacle cell,
never runs between two blocked cells, and never slips through a diagonal pinch.

The exact any-angle shortest paths on the map are in `_visibility`.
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


@njit(cache=True, inline="always")
def _near_grid(blocked, x, y):
    """Is (x, y) within one cell of the grid? False for NaN. Keeps every index below in range."""
    return -1.0 <= x <= blocked.shape[1] + 1.0 and -1.0 <= y <= blocked.shape[0] + 1.0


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
    if not (_near_grid(blocked, ax, ay) and _near_grid(blocked, bx, by)):
        return True  # an end lies outside the grid (or is not a number): outside is blocked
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


# Clearance below which the exact walk takes over, and the length of one exact piece, in cells.
_JUMP_MIN = 2.0
_PIECE = 3.0


def clearance(blocked: np.ndarray) -> np.ndarray:
    """(H, W) float32 lower bound, in cells, on the distance from any point of a cell to any blocked
    cell (or the grid's outside): the chessboard distance between centres (never more than the
    Euclidean one, and much faster to compute) less sqrt(2)."""
    from scipy import ndimage

    pad = np.zeros((blocked.shape[0] + 2, blocked.shape[1] + 2), dtype=bool)
    pad[1:-1, 1:-1] = blocked == 0
    d = ndimage.distance_transform_cdt(pad, metric="chessboard")[1:-1, 1:-1]
    return np.ascontiguousarray((d - math.sqrt(2.0)).astype(np.float32))


@njit(cache=True)
def segment_blocked_fast(blocked, clear, ax, ay, bx, by):
    """`segment_blocked`, skipping ahead through open space.

    Freedom is pointwise, so a segment is free exactly when all of its pieces are: pieces within a
    disc known to be free (radius `clear`) are skipped, the rest are walked exactly.
    """
    if not (_near_grid(blocked, ax, ay) and _near_grid(blocked, bx, by)):
        return True
    dx = bx - ax
    dy = by - ay
    length = math.sqrt(dx * dx + dy * dy)
    if length <= 2.0 * _PIECE:
        return segment_blocked(blocked, ax, ay, bx, by)
    h, w = blocked.shape
    t = 0.0
    px, py = ax, ay
    while True:
        c = int(math.floor(px))
        r = int(math.floor(py))
        cl = clear[r, c] if 0 <= r < h and 0 <= c < w else -1.0
        if cl > _JUMP_MIN:
            t += (cl - 1.0) / length
            if t >= 1.0:
                return False
        else:
            t1 = min(1.0, t + _PIECE / length)
            qx = bx if t1 >= 1.0 else ax + t1 * dx
            qy = by if t1 >= 1.0 else ay + t1 * dy
            if segment_blocked(blocked, px, py, qx, qy):
                return True
            if t1 >= 1.0:
                return False
            t = t1
        px = ax + t * dx
        py = ay + t * dy


#: below this many segments one thread tests them: waking the others costs more (milliseconds on a busy machine)
PARALLEL_SEGMENTS = 20000


def segments_blocked(blocked, clear, a, b):
    """(M,) bool: segment_blocked for each row of the (M, 2) endpoint arrays a, b."""
    if len(a) < PARALLEL_SEGMENTS:
        return _segments_blocked_one(blocked, clear, a, b)
    return _segments_blocked_all(blocked, clear, a, b)


@njit(cache=True)
def _segments_blocked_one(blocked, clear, a, b):
    out = np.zeros(a.shape[0], dtype=np.bool_)
    for i in range(a.shape[0]):
        out[i] = segment_blocked_fast(blocked, clear, a[i, 0], a[i, 1], b[i, 0], b[i, 1])
    return out


@njit(cache=True, parallel=True)
def _segments_blocked_all(blocked, clear, a, b):
    m = a.shape[0]
    out = np.zeros(m, dtype=np.bool_)
    for i in prange(m):
        out[i] = segment_blocked_fast(blocked, clear, a[i, 0], a[i, 1], b[i, 0], b[i, 1])
    return out


@njit(cache=True, parallel=True)
def coverage_blocks(blocked, clear, region, points, radius, block, cand_ptr, cand_idx):
    """Cells of `region` whose centre is visible (free segment) from some point within `radius`.

    The grid is cut into `block` x `block` tiles; tile i tests only its candidate viewpoints
    cand_idx[cand_ptr[i]:cand_ptr[i + 1]], nearest first, and stops at the first that sees the
    cell. points: (K, 2) in cell units; radius in cells. Returns an (H, W) bool array.
    """
    h, w = region.shape
    covered = np.zeros((h, w), dtype=np.bool_)
    nbx = (w + block - 1) // block
    nby = (h + block - 1) // block
    r2 = radius * radius
    for tile in prange(nbx * nby):
        lo = cand_ptr[tile]
        hi = cand_ptr[tile + 1]
        if lo == hi:
            continue
        ty = tile // nbx
        tx = tile % nbx
        last = lo  # the viewpoint that saw the previous cell: neighbours usually see the same one
        for r in range(ty * block, min(h, (ty + 1) * block)):
            cy = r + 0.5
            for c in range(tx * block, min(w, (tx + 1) * block)):
                if not region[r, c]:
                    continue
                cx = c + 0.5
                for jj in range(lo - 1, hi):
                    j = last if jj < lo else jj
                    if jj == last:
                        continue
                    p = cand_idx[j]
                    px = points[p, 0]
                    py = points[p, 1]
                    if (cx - px) ** 2 + (cy - py) ** 2 > r2:
                        continue
                    if not segment_blocked_fast(blocked, clear, px, py, cx, cy):
                        covered[r, c] = True
                        last = j
                        break
    return covered


@njit(cache=True, parallel=True)
def tile_candidates(points, h, w, block, reach):
    """For each `block` x `block` tile of an (h, w) grid, the points within `reach` cells of its
    centre, nearest first, as CSR arrays (ptr, idx)."""
    nbx = (w + block - 1) // block
    nby = (h + block - 1) // block
    nt = nbx * nby
    k = points.shape[0]
    # points bucketed by tile (points outside the grid go to the nearest edge tile)
    ptile = np.empty(k, dtype=np.int64)
    for i in range(k):
        # clipped as floats before the int conversion: any position, even inf or NaN, is safe
        tx = int(min(max(math.floor(points[i, 0] / block), 0.0), nbx - 1.0)) if points[i, 0] == points[i, 0] else 0
        ty = int(min(max(math.floor(points[i, 1] / block), 0.0), nby - 1.0)) if points[i, 1] == points[i, 1] else 0
        ptile[i] = ty * nbx + tx
    order = np.argsort(ptile, kind="mergesort")
    start = np.searchsorted(ptile[order], np.arange(nt + 1))
    # tiles within reach, at most the whole grid (a radius of 1e20 cells must not overflow)
    span = int(min(math.ceil(reach / block) + 1.0, float(max(nbx, nby)))) if reach == reach else 0
    r2 = reach * reach
    counts = np.zeros(nt, dtype=np.int64)
    for t in prange(nt):
        ty = t // nbx
        tx = t % nbx
        cx = (tx + 0.5) * block
        cy = (ty + 0.5) * block
        n = 0
        for yy in range(max(0, ty - span), min(nby, ty + span + 1)):
            for xx in range(max(0, tx - span), min(nbx, tx + span + 1)):
                u = yy * nbx + xx
                for j in range(start[u], start[u + 1]):
                    p = order[j]
                    if (points[p, 0] - cx) ** 2 + (points[p, 1] - cy) ** 2 <= r2:
                        n += 1
        counts[t] = n
    ptr = np.zeros(nt + 1, dtype=np.int64)
    ptr[1:] = np.cumsum(counts)
    idx = np.empty(ptr[nt], dtype=np.int64)
    for t in prange(nt):
        if counts[t] == 0:
            continue
        ty = t // nbx
        tx = t % nbx
        cx = (tx + 0.5) * block
        cy = (ty + 0.5) * block
        d = np.empty(counts[t])
        ids = np.empty(counts[t], dtype=np.int64)
        n = 0
        for yy in range(max(0, ty - span), min(nby, ty + span + 1)):
            for xx in range(max(0, tx - span), min(nbx, tx + span + 1)):
                u = yy * nbx + xx
                for j in range(start[u], start[u + 1]):
                    p = order[j]
                    dd = (points[p, 0] - cx) ** 2 + (points[p, 1] - cy) ** 2
                    if dd <= r2:
                        d[n] = dd
                        ids[n] = p
                        n += 1
        o = np.argsort(d, kind="mergesort")
        for j in range(n):
            idx[ptr[t] + j] = ids[o[j]]
    return ptr, idx


# --- coverage: a visibility sweep per viewpoint ------------------------------------------------
# The sweep answers "seen" or "hidden" only where the answer holds with a margin: the segment stays
# _DELTA cells away from every blocked cell, or passes _DELTA deep through one. Those answers are
# the segment test's own (its tolerances are 1e-9 cells); every other cell gets the segment test.
_DELTA = 1e-5
_STOL = 1e-10  # on slopes: far above their rounding, far below _DELTA / the longest view
_SPAN = 1.0 + 1e-6  # a cone holds the directions with |v| <= u


@njit(cache=True, inline="always")
def _cone_square(cone, r, c, px, py):
    """Cell (r, c) as [u0, u1] x [v0, v1] in the cone's frame: u along its axis, outward from
    (px, py), v across (x or y, not mirrored). Cones: 0 +x, 1 -x, 2 +y, 3 -y."""
    if cone == 0:
        return c - px, c + 1.0 - px, r - py, r + 1.0 - py
    if cone == 1:
        return px - (c + 1.0), px - c, r - py, r + 1.0 - py
    if cone == 2:
        return r - py, r + 1.0 - py, c - px, c + 1.0 - px
    return py - (r + 1.0), py - r, c - px, c + 1.0 - px


@njit(cache=True, inline="always")
def _slopes(u0, u1, v0, v1, grow):
    """Slopes v / u of the rays from the origin into u > 0 that meet the square grown by _DELTA
    (closed interval, widened by _STOL), or its _DELTA-shrunk interior (open, narrowed by _STOL).
    Empty when lo > hi."""
    d = _DELTA if grow else -_DELTA
    t = _STOL if grow else -_STOL
    u0 -= d
    u1 += d
    v0 -= d
    v1 += d
    if u1 <= 0.0:
        return 1.0, -1.0
    if u0 > 0.0:
        lo = min(v0 / u0, v0 / u1)
        hi = max(v1 / u0, v1 / u1)
    elif v0 > 0.0:
        lo = v0 / u1
        hi = np.inf
    elif v1 < 0.0:
        lo = -np.inf
        hi = v1 / u1
    elif grow:
        return -np.inf, np.inf
    else:
        return 1.0, -1.0
    return lo - t, hi + t


@njit(cache=True, inline="always")
def _merge(alo, ahi, na, blo, bhi, nb, olo, ohi, closed):
    """Union of two lists of intervals sorted by start (the first disjoint) into olo, ohi; closed
    intervals join when they touch, open ones only when they overlap."""
    i = 0
    j = 0
    n = 0
    while i < na or j < nb:
        if j >= nb or (i < na and alo[i] <= blo[j]):
            lo = alo[i]
            hi = ahi[i]
            i += 1
        else:
            lo = blo[j]
            hi = bhi[j]
            j += 1
        if n > 0 and (lo < ohi[n - 1] or (closed and lo == ohi[n - 1])):
            if hi > ohi[n - 1]:
                ohi[n - 1] = hi
        else:
            olo[n] = lo
            ohi[n] = hi
            n += 1
    return n


@njit(cache=True, inline="always")
def _merge_in(lo, hi, n, nlo, nhi, nn, tlo, thi, closed):
    """Add the nn unsorted intervals nlo, nhi to the n sorted disjoint ones lo, hi (as `_merge`,
    through the scratch tlo, thi). Returns the new count."""
    _sort_intervals(nlo, nhi, nn)
    n = _merge(lo, hi, n, nlo, nhi, nn, tlo, thi, closed)
    for i in range(n):
        lo[i] = tlo[i]
        hi[i] = thi[i]
    return n


_TILE = 5  # cells to be seen are counted per 32 x 32 tile


@njit(cache=True)
def _todo_in(todo, c0, c1, r0, r1):
    """Does any tile meeting columns c0..c1 and rows r0..r1 hold a cell still to be seen?"""
    for tr in range(r0 >> _TILE, (r1 >> _TILE) + 1):
        for tc in range(c0 >> _TILE, (c1 >> _TILE) + 1):
            if todo[tr, tc] > 0:
                return True
    return False


@njit(cache=True, inline="always")
def _see(blocked, clear, st, stt, todo, px, py, r, c, r2):
    """The plain rule for one cell not yet seen: within the radius and a free segment to its centre."""
    if st[r, c] == 2:
        cx = c + 0.5
        cy = r + 0.5
        if (cx - px) ** 2 + (cy - py) ** 2 <= r2 and not segment_blocked_fast(blocked, clear, px, py, cx, cy):
            st[r, c] = 0
            stt[c, r] = 0
            todo[r >> _TILE, c >> _TILE] -= 1


@njit(cache=True, inline="always")
def _sort_intervals(lo, hi, n):
    for i in range(1, n):
        a = lo[i]
        b = hi[i]
        j = i - 1
        while j >= 0 and lo[j] > a:
            lo[j + 1] = lo[j]
            hi[j + 1] = hi[j]
            j -= 1
        lo[j + 1] = a
        hi[j + 1] = b


@njit(cache=True)
def _sweep_cone(blocked, clear, st, stt, todo, px, py, radius, r2, cone, buf):
    """Mark the cells of one cone (|v| <= u, outside p's 3x3 cells) that p sees. Columns are
    swept outward, keeping the open slope intervals (v / u) certainly hidden (hlo, hhi) and the
    closed ones that pass within _DELTA of a blocked cell (glo, ghi); a column visits only the rows
    not certainly hidden."""
    h, w = blocked.shape
    r0 = int(math.floor(py))
    c0 = int(math.floor(px))
    horizontal = cone < 2
    m0 = c0 if horizontal else r0
    n0 = r0 if horizontal else c0
    sgn = 1 if cone % 2 == 0 else -1
    mlen = w if horizontal else h
    nlen = h if horizontal else w
    pn = py if horizontal else px
    hlo, hhi, glo, ghi, tlo, thi, nhlo, nhhi, nglo, nghi, tally = buf
    lines = stt if horizontal else st  # line m holds the cells of column (or row) m, contiguous
    words = lines.view(np.uint64)  # eight cells at a time: most are seen already
    # the cells beside p, behind and in its column, before any column ahead
    nnh = 0
    nng = 0
    for m in (m0 - sgn, m0):
        if m < 0 or m >= mlen:
            continue
        for n in range(max(0, n0 - 2), min(nlen, n0 + 3)):
            r = n if horizontal else m
            c = m if horizontal else n
            if blocked[r, c]:
                u0, u1, v0, v1 = _cone_square(cone, r, c, px, py)
                a, b = _slopes(u0, u1, v0, v1, True)
                if a <= b:
                    nglo[nng] = a
                    nghi[nng] = b
                    nng += 1
                a, b = _slopes(u0, u1, v0, v1, False)
                if a < b:
                    nhlo[nnh] = a
                    nhhi[nnh] = b
                    nnh += 1
    _sort_intervals(nglo, nghi, nng)
    _sort_intervals(nhlo, nhhi, nnh)
    nh = _merge(hlo, hhi, 0, nhlo, nhhi, nnh, hlo, hhi, False)  # into empty lists: in place
    ng = _merge(glo, ghi, 0, nglo, nghi, nng, glo, ghi, True)
    # the rest of the cone lies in this box: once its tiles hold no cell to be seen, stop
    reach = int(min(math.ceil(radius), float(max(h, w)))) + 2
    m_end = min(max(m0 + sgn * reach, 0), mlen - 1)
    n_first = max(n0 - reach, 0)
    n_last = min(n0 + reach, nlen - 1)
    check = m0 + sgn
    m = m0
    while True:
        m += sgn
        if m < 0 or m >= mlen:
            break
        if m == check:
            a, b = min(m, m_end), max(m, m_end)
            if not (_todo_in(todo, a, b, n_first, n_last) if horizontal else _todo_in(todo, n_first, n_last, a, b)):
                break
            # tiles in the box / 8 columns (at least 8) till the next look
            check = m + sgn * max(8, ((b - a) >> _TILE) * ((n_last - n_first) >> _TILE) // 8)
        u0, u1, _, _ = _cone_square(cone, m if not horizontal else 0, m if horizontal else 0, px, py)
        if u0 > radius:
            break
        # only rows whose cells come within the radius matter: a cell farther away hides none nearer
        vmax = math.sqrt(max(0.0, (radius + 1e-3) ** 2 - u0 * u0))
        n_lo = int(math.floor(pn - vmax)) - 1
        n_hi = int(math.floor(pn + vmax)) + 1
        nnh = 0
        nng = 0
        last = -1  # the last row visited in this column
        hp = 0
        gp = 0
        cur = -_SPAN
        k = 0
        any_gap = False
        while cur <= _SPAN:
            while k < nh and hhi[k] <= cur:
                k += 1
            if k < nh and hlo[k] < cur:  # cur is hidden: the gap starts where this interval ends
                cur = hhi[k]
                k += 1
                continue
            end = min(hlo[k], _SPAN) if k < nh else _SPAN
            any_gap = True
            # the rows whose cells meet the gap's directions within this column, and one more each side
            vlo = min(cur * u0, cur * u1)
            vhi = max(end * u0, end * u1)
            lo_n = max(int(math.floor(pn + vlo)) - 1, last + 1, n_lo, 0)
            hi_n = min(int(math.floor(pn + vhi)) + 1, n_hi, nlen - 1)
            tally[0] += max(0, hi_n - lo_n + 1)
            n = lo_n - 1
            while n < hi_n:
                n += 1
                if n & 7 == 0 and n + 7 <= hi_n and words[m, n >> 3] == 0:
                    n += 7
                    continue
                state = lines[m, n]
                if state == 0:
                    continue  # free and seen already, or not scored
                r = n if horizontal else m
                c = m if horizontal else n
                if state == 1:
                    b0, b1, b2, b3 = _cone_square(cone, r, c, px, py)
                    a, b = _slopes(b0, b1, b2, b3, True)
                    if a <= b and b >= -_SPAN and a <= _SPAN:
                        nglo[nng] = a
                        nghi[nng] = b
                        nng += 1
                    a, b = _slopes(b0, b1, b2, b3, False)
                    if a < b and b >= -_SPAN and a <= _SPAN:
                        nhlo[nnh] = a
                        nhhi[nnh] = b
                        nnh += 1
                    continue
                if abs(r - r0) <= 1 and abs(c - c0) <= 1:
                    continue
                cx = c + 0.5
                cy = r + 0.5
                du = cx - px
                dv = cy - py
                if cone == 0:
                    if not (du > 0.0 and abs(dv) <= du):
                        continue
                    s = dv / du
                elif cone == 1:
                    if not (du < 0.0 and abs(dv) <= -du):
                        continue
                    s = dv / -du
                elif cone == 2:
                    if not (dv > 0.0 and abs(du) < dv):
                        continue
                    s = du / dv
                else:
                    if not (dv < 0.0 and abs(du) < -dv):
                        continue
                    s = du / -dv
                if (cx - px) ** 2 + (cy - py) ** 2 > r2:
                    continue
                while hp < nh and hhi[hp] <= s:
                    hp += 1
                if hp < nh and hlo[hp] < s:
                    continue  # certainly hidden
                while gp < ng and ghi[gp] < s:
                    gp += 1
                if (not (gp < ng and glo[gp] <= s) and abs(s) <= 1.0 - 3.0 * _DELTA) or \
                        not segment_blocked_fast(blocked, clear, px, py, cx, cy):  # certainly seen, or seen
                    st[r, c] = 0
                    stt[c, r] = 0
                    todo[r >> _TILE, c >> _TILE] -= 1
            last = max(last, hi_n)
            if k >= nh or end >= _SPAN:
                break
            cur = hhi[k]
            k += 1
        if not any_gap:
            break
        if nnh:
            nh = _merge_in(hlo, hhi, nh, nhlo, nhhi, nnh, tlo, thi, False)
        if nng:
            ng = _merge_in(glo, ghi, ng, nglo, nghi, nng, tlo, thi, True)
        if max(nh, ng) + nlen + 16 > hlo.shape[0]:  # room for the next column's intervals
            size = 2 * (max(nh, ng) + nlen + 16)
            hlo = _grown(hlo, nh, size)
            hhi = _grown(hhi, nh, size)
            glo = _grown(glo, ng, size)
            ghi = _grown(ghi, ng, size)
            tlo = np.empty(size)
            thi = np.empty(size)
    return hlo, hhi, glo, ghi, tlo, thi, nhlo, nhhi, nglo, nghi, tally


@njit(cache=True)
def _grown(a, n, size):
    b = np.empty(size)
    b[:n] = a[:n]
    return b


@njit(cache=True)
def _sweep_view(blocked, clear, st, stt, todo, px, py, radius, r2, buf):
    """Clear in st (and stt, its transpose) the cells still to be seen that (px, py) sees within the radius."""
    h, w = blocked.shape
    if not _near_grid(blocked, px, py) or _point_blocked(blocked, _snap(px), _snap(py)):
        return buf  # every segment from here is blocked
    rlo = int(max(0.0, math.floor(py - radius) - 1.0))
    rhi = int(min(h - 1.0, math.floor(py + radius) + 1.0))
    clo = int(max(0.0, math.floor(px - radius) - 1.0))
    chi = int(min(w - 1.0, math.floor(px + radius) + 1.0))
    if rlo > rhi or clo > chi or not _todo_in(todo, clo, chi, rlo, rhi):
        return buf  # nothing left to see within the radius
    d = 2.0 * _DELTA
    near = not (d <= px <= w - d and d <= py <= h - d)
    if not near:
        for r in range(int(math.floor(py - d)), int(math.floor(py + d)) + 1):
            for c in range(int(math.floor(px - d)), int(math.floor(px + d)) + 1):
                near = near or _cell_blocked(blocked, r, c)
    if near:  # within 2 _DELTA of a blocked cell or the grid's edge: the plain rule everywhere
        for r in range(rlo, rhi + 1):
            for c in range(clo, chi + 1):
                _see(blocked, clear, st, stt, todo, px, py, r, c, r2)
        return buf
    r0 = int(math.floor(py))
    c0 = int(math.floor(px))
    for r in range(max(0, r0 - 1), min(h, r0 + 2)):
        for c in range(max(0, c0 - 1), min(w, c0 + 2)):
            _see(blocked, clear, st, stt, todo, px, py, r, c, r2)
    for cone in range(4):
        buf = _sweep_cone(blocked, clear, st, stt, todo, px, py, radius, r2, cone, buf)
    return buf


def coverage_sweep(blocked, clear, region, points, radius, order, chunk_ptr):
    """Cells of `region` whose centre some point sees (free segment) within `radius` (cells):
    the same cells as `coverage_blocks`, found by a visibility sweep from each point; and the
    number of cells the sweeps looked at (what they cost).

    Points order[chunk_ptr[i]:chunk_ptr[i + 1]] are swept in chunk i, which keeps each cell's state
    (0 nothing to do, 1 blocked, 2 still to be seen) in the grid's layout and transposed (a cell
    seen is not looked at again); the chunks' seen cells are joined at the end, so the result does
    not depend on the chunks. One chunk runs on this thread alone.
    """
    h, w = region.shape
    nch = len(chunk_ptr) - 1
    base = _sweep_base(blocked, region)
    states = np.empty((max(nch, 1), h, base.shape[1]), dtype=np.uint8)
    visited = np.zeros(max(nch, 1))
    (_sweep_all if nch > 1 else _sweep_one)(blocked, clear, base, points, radius, order, chunk_ptr, states, visited)
    return _sweep_join(base, states, nch, w), float(visited.sum())


@njit(cache=True)
def _sweep_base(blocked, region):
    h, w = region.shape
    base = np.zeros((h, (w + 7) // 8 * 8), dtype=np.uint8)  # lines padded to whole words
    for r in range(h):
        for c in range(w):
            base[r, c] = 1 if blocked[r, c] else (2 if region[r, c] else 0)
    return base


@njit(cache=True)
def _sweep_join(base, states, nch, w):
    h = base.shape[0]
    out = np.zeros((h, w), dtype=np.bool_)
    for r in range(h):
        for c in range(w):
            if base[r, c] == 2:
                for ch in range(nch):
                    if states[ch, r, c] == 0:
                        out[r, c] = True
                        break
    return out


@njit(cache=True)
def _sweep_chunk(blocked, clear, base, points, radius, order, lo, hi, st, w):
    h = base.shape[0]
    st[:, :] = base
    stt = np.zeros((w, (h + 7) // 8 * 8), dtype=np.uint8)
    todo = np.zeros(((h >> _TILE) + 1, (w >> _TILE) + 1), dtype=np.int64)
    for r in range(h):
        for c in range(w):
            stt[c, r] = base[r, c]
            if base[r, c] == 2:
                todo[r >> _TILE, c >> _TILE] += 1
    size = 2 * max(h, w) + 32
    buf = (np.empty(size), np.empty(size), np.empty(size), np.empty(size), np.empty(size),
           np.empty(size), np.empty(size), np.empty(size), np.empty(size), np.empty(size), np.zeros(1))
    r2 = radius * radius
    for j in range(lo, hi):
        p = order[j]
        buf = _sweep_view(blocked, clear, st, stt, todo, points[p, 0], points[p, 1], radius, r2, buf)
    return buf[10][0]


@njit(cache=True)
def _sweep_one(blocked, clear, base, points, radius, order, chunk_ptr, states, visited):
    w = blocked.shape[1]
    for ch in range(len(chunk_ptr) - 1):
        visited[ch] = _sweep_chunk(blocked, clear, base, points, radius, order, chunk_ptr[ch], chunk_ptr[ch + 1],
                                   states[ch], w)


@njit(cache=True, parallel=True)
def _sweep_all(blocked, clear, base, points, radius, order, chunk_ptr, states, visited):
    w = blocked.shape[1]
    for ch in prange(len(chunk_ptr) - 1):
        visited[ch] = _sweep_chunk(blocked, clear, base, points, radius, order, chunk_ptr[ch], chunk_ptr[ch + 1],
                                   states[ch], w)


# --- graph paths -------------------------------------------------------------------------------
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


@njit(cache=True, parallel=True)
def graph_paths(indptr, indices, weights, edge_id, xy, edge_blocked, us, vs, component, chunks):
    """Shortest path u -> v in a graph with Euclidean edge lengths, for each pair (A*, Euclidean
    heuristic). Returns the path lengths (inf when v is unreachable) and the id of the first
    blocked edge met walking back from v (-1 when the path is free or missing). `component`: each
    vertex's connected component; a pair in two components has no path and is not searched.

    Pairs i, i + chunks, ... share one chunk's scratch arrays, which each search leaves as it found
    them; each result is written at its pair's index, so they do not depend on the chunks."""
    n = xy.shape[0]
    m = us.shape[0]
    lengths = np.full(m, np.inf)
    first_blocked = np.full(m, -1, dtype=np.int64)
    cap = indices.shape[0] + 1
    for ch in prange(chunks):
        dist = np.full(n, np.inf)
        pred = np.full(n, -1, dtype=np.int64)
        pred_e = np.full(n, -1, dtype=np.int64)
        done = np.zeros(n, dtype=np.bool_)
        touched = np.empty(n, dtype=np.int64)
        hk = np.empty(cap, dtype=np.float64)
        hv = np.empty(cap, dtype=np.int64)
        for i in range(ch, m, chunks):
            u = us[i]
            v = vs[i]
            if u == v:
                lengths[i] = 0.0
                continue
            if component[u] != component[v]:
                continue
            vx, vy = xy[v, 0], xy[v, 1]
            dist[u] = 0.0
            touched[0] = u
            nt = 1
            size = _heap_push(hk, hv, 0, math.sqrt((xy[u, 0] - vx) ** 2 + (xy[u, 1] - vy) ** 2), u)
            while size > 0:
                f, c, size = _heap_pop(hk, hv, size)
                if done[c]:
                    continue
                done[c] = True
                if c == v:
                    break
                dc = dist[c]
                for e in range(indptr[c], indptr[c + 1]):
                    nb = indices[e]
                    if done[nb]:
                        continue
                    nd = dc + weights[e]
                    if nd < dist[nb]:
                        if dist[nb] == np.inf:
                            touched[nt] = nb
                            nt += 1
                        dist[nb] = nd
                        pred[nb] = c
                        pred_e[nb] = edge_id[e]
                        hgt = math.sqrt((xy[nb, 0] - vx) ** 2 + (xy[nb, 1] - vy) ** 2)
                        size = _heap_push(hk, hv, size, nd + hgt, nb)
            if done[v]:
                lengths[i] = dist[v]
                node = v
                while node != u:
                    if edge_blocked[pred_e[node]]:
                        first_blocked[i] = pred_e[node]
                        break
                    node = pred[node]
            for j in range(nt):
                dist[touched[j]] = np.inf
                done[touched[j]] = False
    return lengths, first_blocked
