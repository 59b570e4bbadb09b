"""Exact any-angle shortest paths on the grid: a visibility graph of convex corners, built by scans.

A shortest path among grid obstacles bends only at convex corners (lattice points with exactly one
blocked incident cell), and only where it is taut: its segments on both sides stay out of the
corner's blocked quadrant. The visibility graph keeps an edge between two corners when their
segment is free and tangent at both ends (`_tangent`).

Testing every pair of corners costs O(C^2) segment tests, and boundary noise (jagged walls,
speckle) multiplies C. Instead each corner finds its candidate neighbours with a shadow-casting
scan (`scan_candidates`): it sweeps the lattice columns outward in four 90-degree cones and drops
the open cone of directions shadowed by every run of blocked cells met. The scan never drops a
visible point (it removes only open shadow cones, shrunk by a tolerance), so it returns a superset
of the visible corners; each candidate is then confirmed with the exact segment test of `_kernels`,
or, where the scan kept the segment clear by a margin up to the last strip before the corner, by
the one cell the segment crosses there (`_last_cell_free`). The graph is therefore the same as the
all-pairs one, at a cost proportional to what each corner can see. A scan jumps over strips where
the box round each interval still in view holds no blocked cell (a summed-area table tells), since
there nothing changes and no corner can lie; the runs of blocked cells it reads are int16 where they
fit, since memory traffic is much of its cost. Each corner scans only the directions towards later
corners (the graph is symmetric), and only the octants in which a shortest path can bend there
(`bend_octants`: a cell beyond the corner's free cell that is blocked rules out the directions that
would cross into it, and with them those that a taut bend would pair only with them; a corner on a
straight staircase keeps none), and it lists only the corners that see it in their own octants
(`_scan_into`). An edge whose segment passes through another corner that a path may pass straight
through is left out (`through_corner`): the two shorter edges make the same path.

The pair searches over this graph are in `_pair_search`.

Coordinates are continuous cell coordinates (x = col, y = row), as in `_kernels`.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import njit, prange

from ._kernels import _cell_blocked, _near_grid, _point_blocked, _snap, segment_blocked_fast

_SLOPE_EPS = 1e-9  # shadow cones shrink by this (slope units): the scan errs on the visible side
_ROW_EPS = 1e-7  # lattice points within this many cells of a visible ray are candidates
_MARGIN = 1e-6  # slope margin inside a visible interval that no blocked cell's edge can be within
_INF = np.inf
#: neighbours stored per corner in one pass (corners with more are scanned again), and corners per pass
#: (each pass wakes the threads once: on a busy machine that can cost a time slice)
NEIGHBOUR_ROOM, CORNER_BLOCK = 256, 32768


def convex_corners(blocked: np.ndarray, region: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Lattice points where exactly one of the four incident cells is blocked: the only places a
    shortest path can bend. Returns (C, 2) float coordinates (x, y) and (C,) quadrant codes of the
    blocked cell (0 SW, 1 SE, 2 NW, 3 NE). With `region`, keep corners touching a region cell."""
    h, w = blocked.shape
    pad = np.ones((h + 2, w + 2), dtype=np.bool_)
    pad[1:-1, 1:-1] = blocked != 0
    rp = np.zeros((h + 2, w + 2) if region is not None else (1, 1), dtype=np.bool_)
    if region is not None:
        rp[1:-1, 1:-1] = region
    return _corner_points(pad, rp, region is not None)


@njit(cache=True)
def _corner_points(pad, rp, use_region):
    """`convex_corners` on the grid padded with blocked cells (pad) and region cells (rp, with
    use_region): lattice point (y=j, x=i) has cells SW (j-1, i-1), SE (j-1, i), NW (j, i-1) and
    NE (j, i), in pad at + 1. Row by row, as np.nonzero gives them."""
    nj, ni = pad.shape[0] - 1, pad.shape[1] - 1
    code = np.empty((nj, ni), np.int8)  # the blocked cell's quadrant, -1 where not a corner
    n = 0
    for j in range(nj):
        for i in range(ni):
            sw, se, nw, ne = pad[j, i], pad[j, i + 1], pad[j + 1, i], pad[j + 1, i + 1]
            q = -1
            if sw + se + nw + ne == 1:
                q = 0 if sw else 1 if se else 2 if nw else 3
                if use_region and not (rp[j, i] or rp[j, i + 1] or rp[j + 1, i] or rp[j + 1, i + 1]):
                    q = -1
            code[j, i] = q
            n += q >= 0
    xy = np.empty((n, 2))
    quad = np.empty(n, np.int8)
    k = 0
    for j in range(nj):
        for i in range(ni):
            if code[j, i] >= 0:
                xy[k, 0] = i
                xy[k, 1] = j
                quad[k] = code[j, i]
                k += 1
    return xy, quad


# Directions are grouped in eight closed octants, bit 2*o + h: o the scan cone (0 east, 1 west,
# 2 north, 3 south; `_scan_cone`), h = 1 for the half where the across coordinate is >= 0.
def bend_octants(blocked: np.ndarray, corners: np.ndarray, quad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(narrow, wide): (C,) uint8 octant masks of the directions in which a shortest path bending
    at the corner may leave it.

    A path bending at a corner wraps its blocked cell B: one segment leaves in the closed quadrant
    of each free cell F beside B. Each such quadrant is two octants, "near" (along B's side) and
    "far", and a segment that leaves F (or ends on another lattice point) in an octant's open
    interior crosses one side of F into the cell beyond, its exit cell; along B's side it meets a
    diagonal pinch when that cell is blocked, and through F's far corner it can pass only when the
    two exit cells of F are not both blocked (so the shared diagonal belongs to a kept octant).
    `wide` keeps the octants whose exit cell is free: enough when the path's other segment ends
    inside the F on the other side (a start or goal there). A strict bend also turns by less than
    180 degrees round B, so a far octant needs the near octant on the other side open, and a near
    octant needs either octant on the other side open: `narrow` keeps those, enough for a bend
    between corners and points off the corner's two cells F (`pair_shortest_paths` adds the rest).
    Straight passes through a corner need no vertex there: the straight segment is free.
    """
    h, w = blocked.shape
    pad = np.ones((h + 4, w + 4), dtype=np.bool_)
    pad[2:-2, 2:-2] = blocked != 0
    return _bend_octants(pad, corners, quad)


@njit(cache=True, inline="always")
def _octant_bit(o_pos, o_neg, toward, across):
    """The octant of cone `toward` (+1: o_pos, else o_neg), half `across` (`bend_octants`)."""
    o = o_pos if toward > 0 else o_neg
    return np.uint8(1 << (2 * o + (1 if across > 0 else 0)))


@njit(cache=True)
def _bend_octants(pad, corners, quad):
    """`bend_octants` corner by corner, on the grid padded by two blocked cells (pad)."""
    n = corners.shape[0]
    narrow = np.empty(n, np.uint8)
    wide = np.empty(n, np.uint8)
    for c in range(n):
        x = int(corners[c, 0]) + 2
        y = int(corners[c, 1]) + 2
        sx = -1 if quad[c] == 0 or quad[c] == 2 else 1  # B lies towards (sx, sy) from the corner
        sy = -1 if quad[c] <= 1 else 1
        # is the cell whose centre is at corner + (dx, dy) / 2 free (odd dx, dy)? F2 across B's
        # x-side (towards (sx, -sy)): its near octant exits into w2 (3 sx, -sy), its far one into n2
        # (sx, -3 sy); F1 across B's y-side (towards (-sx, sy)): near into s1, far into e1
        w2 = not pad[y + (-sy - 1) // 2, x + (3 * sx - 1) // 2]
        n2 = not pad[y + (-3 * sy - 1) // 2, x + (sx - 1) // 2]
        s1 = not pad[y + (3 * sy - 1) // 2, x + (-sx - 1) // 2]
        e1 = not pad[y + (sy - 1) // 2, x + (-3 * sx - 1) // 2]
        a_near, a_far = _octant_bit(0, 1, sx, -sy), _octant_bit(2, 3, -sy, sx)
        b_near, b_far = _octant_bit(2, 3, sy, -sx), _octant_bit(0, 1, -sx, sy)
        wi = np.uint8(0)
        na = np.uint8(0)
        if w2:
            wi |= a_near
            if s1 or e1:
                na |= a_near
        if n2:
            wi |= a_far
            if s1:
                na |= a_far
        if s1:
            wi |= b_near
            if w2 or n2:
                na |= b_near
        if e1:
            wi |= b_far
            if w2:
                na |= b_far
        narrow[c] = na
        wide[c] = wi
    return narrow, wide


def _runs(blocked):
    """For each cell (r, s) of an (L, S) grid, the first r' >= r in its column s that is blocked,
    and the first that is free (L when none): (L + 1, S) each, row L all L; int16 where they fit,
    since the scans read them all over (less memory traffic: the scans 5-8% faster)."""
    n, m = blocked.shape
    dt = np.int16 if n < 2 ** 15 else np.int32
    nb = np.empty((n + 1, m), dt)
    fr = np.empty((n + 1, m), dt)
    _fill_runs(blocked, nb, fr)
    return nb, fr


@njit(cache=True)
def _fill_runs(blocked, nb, fr):
    n, m = blocked.shape
    nb[n, :] = n
    fr[n, :] = n
    for r in range(n - 1, -1, -1):
        for s in range(m):
            if blocked[r, s] != 0:
                nb[r, s] = r
                fr[r, s] = fr[r + 1, s]
            else:
                nb[r, s] = nb[r + 1, s]
                fr[r, s] = r


def scan_index(blocked: np.ndarray, corners: np.ndarray) -> tuple:
    """What the scans read: blocked runs along the columns and along the rows, the corners on
    each lattice column (sorted by y) and each lattice row (sorted by x) as CSR, and for each
    lattice line and position along it the first of the line's corners at or after it (counted
    from the line's first corner), and the blocked cells' summed-area table."""
    h, w = blocked.shape
    nbc, frc = _runs(blocked)
    nbr, frr = _runs(blocked.T)  # (a view: read across, with no transposed copy)
    x = corners[:, 0].astype(np.int64)
    y = corners[:, 1].astype(np.int64)
    by_row = _stable_order(y, h + 2, _stable_order(x, w + 2, np.arange(len(x))))  # by y, then x
    by_col = _stable_order(x, w + 2, by_row)
    cptr = np.searchsorted(x[by_col], np.arange(w + 2)).astype(np.int64)
    rptr = np.searchsorted(y[by_row], np.arange(h + 2)).astype(np.int64)
    ycol, xrow = np.ascontiguousarray(y[by_col]), np.ascontiguousarray(x[by_row])
    return (nbc, frc, cptr, ycol, by_col.astype(np.int64),
            nbr, frr, rptr, xrow, by_row.astype(np.int64),
            _first_at(x, y, w, h), _first_at(y, x, h, w), _summed_area(blocked))


@njit(cache=True)
def _stable_order(key, n_keys, order):
    """`order` stably sorted by key[order] (integers in 0..n_keys-1): a counting sort."""
    start = np.zeros(n_keys + 1, np.int64)
    for i in order:
        start[key[i] + 1] += 1
    for k in range(n_keys):
        start[k + 1] += start[k]
    out = np.empty(order.shape[0], np.int64)
    for i in order:
        out[start[key[i]]] = i
        start[key[i]] += 1
    return out


@njit(cache=True)
def _summed_area(blocked):
    """(H + 1, W + 1) int32: the blocked cells in rows < r and columns < c."""
    h, w = blocked.shape
    sat = np.zeros((h + 1, w + 1), np.int32)
    for r in range(h):
        run = 0
        for c in range(w):
            run += blocked[r, c] != 0
            sat[r + 1, c + 1] = sat[r, c + 1] + run
    return sat


def _first_at(line_of, pos_of, n_lines, n_pos):
    """(n_pos + 2, n_lines + 1): at [q, l], where the first corner on lattice line l at position q
    or after comes among the line's corners: how many lie before q (add ptr[l] for its index in the
    order sorted by line, then position); neighbouring lines side by side, as a scan reads them.
    int16 where it fits, since the scans read it all over. From each corner's line and position."""
    out = np.empty((n_pos + 2, n_lines + 1), np.int16 if n_pos + 2 < 2 ** 15 else np.int32)
    _fill_first(line_of, pos_of, out)
    return out


@njit(cache=True)
def _fill_first(line_of, pos_of, out):
    n_q, n_l = out.shape
    out[:] = 0
    for i in range(line_of.shape[0]):  # each corner counts from the position after its own
        out[pos_of[i] + 1, line_of[i]] += 1
    for q in range(1, n_q):  # counts before q: a running sum down the positions, a row at a time
        for l in range(n_l):
            out[q, l] += out[q - 1, l]


@njit(cache=True, inline="always")
def _blocked_side(quad):
    """(qx, qy): the signs of the direction from a corner of quadrant `quad` towards its blocked cell."""
    return (-1.0 if quad == 0 or quad == 2 else 1.0), (-1.0 if quad <= 1 else 1.0)


@njit(cache=True, inline="always")
def _taut(quad, ix, iy, ox, oy):
    """Does a path coming in along (ix, iy) and going on along (ox, oy) bend round the corner's
    blocked quadrant (or go straight on)? Any other bend can be cut short, so is never shortest."""
    qx, qy = _blocked_side(quad)
    return (ix * oy - iy * ox) * (ix * qy - iy * qx) >= 0.0


@njit(cache=True, inline="always")
def _tangent(quad, dx, dy):
    """Does a line with direction (dx, dy) through a corner stay out of its blocked quadrant?"""
    p = dx * dy
    if quad == 0 or quad == 3:
        return p <= 0.0
    return p >= 0.0


@njit(cache=True, inline="always")
def _in_oct(octs, dx, dy):
    """Does direction (dx, dy) lie in one of the closed octants of bitmask `octs`?"""
    ax = abs(dx)
    ay = abs(dy)
    if ay <= ax:
        b = 0 if dx >= 0.0 else 2
        if octs & (1 << b) and dy <= 0.0 or octs & (2 << b) and dy >= 0.0:
            return True
    if ax <= ay:
        b = 4 if dy >= 0.0 else 6
        if octs & (1 << b) and dx <= 0.0 or octs & (2 << b) and dx >= 0.0:
            return True
    return False


# --- the shadow-casting scan ------------------------------------------------------------------
# Cone o has its own coordinates (a, b): a grows outward, b runs across, slope db/da in [-1, 1].
# 0 east (x = a, y = b), 1 west (x = -a, y = b), 2 north (y = a, x = b), 3 south (y = -a, x = b).
# Strip ca (cells between lattice lines ca and ca + 1) is grid column ca (cone 0), -ca - 1 (1),
# grid row ca (2) or -ca - 1 (3); cones 0 and 1 read the column runs of `scan_index`, 2 and 3 the
# row runs.
@njit(cache=True, inline="always")
def _strip(o, ca):
    if o == 0 or o == 2:
        return ca
    return -ca - 1


@njit(cache=True, inline="always")
def _line(o, a):
    if o == 0 or o == 2:
        return a
    return -a


@njit(cache=True, inline="always")
def _next_blocked(nb, s, r):
    """First cell at or after r along strip s that is blocked (everything outside the grid is)."""
    if r < 0 or r >= nb.shape[0] - 1:
        return r
    return nb[r, s]


@njit(cache=True, inline="always")
def _run_end(fr, s, r, cap):
    """End (exclusive) of the run of blocked cells starting at r along strip s; runs that leave
    the grid are cut at max(cap, length)."""
    n = fr.shape[0] - 1
    if r >= n:
        return max(cap, n)
    e = fr[max(r, 0), s]
    return max(cap, n) if e >= n else e


@njit(cache=True, inline="always")
def _free_box(sat, o, a0, a1, s0, s1):
    """Are the cells a0..a1 across and s0..s1 along the strips (grid indices, inclusive) all free?"""
    if o < 2:  # strips are columns, across are rows
        n = sat[a1 + 1, s1 + 1] - sat[a0, s1 + 1] - sat[a1 + 1, s0] + sat[a0, s0]
    else:
        n = sat[s1 + 1, a1 + 1] - sat[s0, a1 + 1] - sat[s1 + 1, a0] + sat[s0, a0]
    return n == 0


@njit(cache=True, inline="always")
def _slope(da, db):
    """Slope of the direction (da, db) with da >= 0; +-inf straight across."""
    if da > 0.0:
        return db / da
    return _INF if db > 0.0 else -_INF


@njit(cache=True)
def _grow_rows(buf):
    out = np.empty((buf.shape[0], 2 * buf.shape[1]), buf.dtype)
    out[:, :buf.shape[1]] = buf
    return out


@njit(cache=True, inline="always")
def _lower_bound_row(vals, row, hi, x):
    """`_lower_bound` in vals[row, :hi]."""
    lo = 0
    while lo < hi:
        mid = (lo + hi) >> 1
        if vals[row, mid] < x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True, inline="always")
def _lower_bound(vals, lo, hi, x):
    while lo < hi:
        mid = (lo + hi) >> 1
        if vals[mid] < x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True)
def _scan_cone(idx, o, pa, pb, lo0, hi0, out, sure, n_out, stamp, tag, keep, kmode, reach):
    """Append to `out` (from n_out) the corners whose direction from p = (pa, pb) (cone
    coordinates) has a slope in [lo0, hi0] and that no run of blocked cells shadows, up to the
    lattice line `reach` cells beyond p along the cone's axis (at least; inf: all). Returns the
    new n_out. `out` and `sure` have room for every corner (a scan lists each at most once): an
    array that may be reassigned in the loop costs reference counting there (a third longer).

    With kmode 1, only the corners from which the way back to p lies in their octants keep[c].

    sure[j] is set when the corner's ray keeps clear, by a margin, of every blocked cell before
    the last strip: then only the segment's piece in that strip needs the exact test (`_last_cell_free`)."""
    if o < 2:
        nb, fr, ptr, bval, ids, first = idx[0], idx[1], idx[2], idx[3], idx[4], idx[10]
    else:
        nb, fr, ptr, bval, ids, first = idx[5], idx[6], idx[7], idx[8], idx[9], idx[11]
    n_pos = first.shape[0] - 2
    sat = idx[12]
    if lo0 > hi0:
        return n_out
    n_strips = nb.shape[1]
    n_across = nb.shape[0] - 1
    # the intervals in view: rows h, h + 1 of iv (low and high slopes) for this strip, rows g, g + 1
    # for the strip before; one buffer, never swapped, since reassigning arrays in the loop costs
    # reference counting
    iv = np.empty((4, 64))
    h = 0
    g = 2
    iv[0, 0] = lo0
    iv[1, 0] = hi0
    k = 1
    iv[2, 0] = lo0
    iv[3, 0] = hi0
    ko = 1  # intervals before the last strip (rows g, g + 1 after the strip)
    c = int(math.floor(pa))
    x0 = pa
    step = 2  # strips to try to jump at once
    retry = c  # the first strip to try a jump at again
    while k > 0 and c - pa <= reach:
        s = _strip(o, c)
        if s < 0 or s >= n_strips:
            break  # outside the grid: all blocked
        # jump over `step` strips when the box round each interval in view there is free: they
        # shadow nothing, and their lattice lines hold no corner in view (all its cells would be free)
        jump = False
        if x0 == c and c >= retry:
            last = _strip(o, c + step - 1)
            if 0 <= last < n_strips:
                d0 = c - pa
                dk = c + step - pa
                s0 = min(s, last)
                s1 = max(s, last)
                jump = True
                for i in range(k):
                    l = iv[h, i]
                    u = iv[h + 1, i]
                    a0 = int(math.floor(pb + min(l * d0, l * dk))) - 2
                    a1 = int(math.floor(pb + max(u * d0, u * dk))) + 2
                    if a0 < 0 or a1 >= n_across or not _free_box(sat, o, a0, a1, s0, s1):
                        jump = False
                        break
            if jump:
                for i in range(k):
                    iv[g, i] = iv[h, i]
                    iv[g + 1, i] = iv[h + 1, i]
                ko = k
                c += step
                step = min(2 * step, 256)
            else:
                step = 2
                retry = c + 1
        if not jump:
            # the strip of cells c, from x0 to c + 1: each run of blocked cells shadows a cone beyond it
            x1 = c + 1.0
            d0 = x0 - pa
            d1 = x1 - pa
            nk = 0
            for i in range(k):
                l = iv[h, i]
                u = iv[h + 1, i]
                r = int(math.floor(pb + min(l * d0, l * d1))) - 1
                r1 = int(math.floor(pb + max(u * d0, u * d1))) + 1
                cur = l
                while cur <= u:
                    r = _next_blocked(nb, s, r)
                    if r > r1:
                        break
                    r0 = float(r)
                    r = _run_end(fr, s, r, r1 + 1)
                    top = float(r)
                    # the open rectangle [x0, x1] x [r0, top] is blocked: it shadows the open cone (a, b)
                    if d0 == 0.0 and r0 < pb < top:  # p on its near side: every direction
                        a = -_INF
                        b = _INF
                    else:  # the extreme slopes of its four corners: below p seen from x0, above from x1
                        a = _slope(d0, r0 - pb) if r0 < pb else (r0 - pb) / d1
                        b = _slope(d0, top - pb) if top > pb else (top - pb) / d1
                    a += _SLOPE_EPS
                    b -= _SLOPE_EPS
                    if a >= b:
                        continue
                    if a > u:
                        break
                    if a >= cur:
                        if nk == iv.shape[1]:
                            iv = _grow_rows(iv)
                        iv[g, nk] = cur
                        iv[g + 1, nk] = a
                        nk += 1
                    if b > cur:
                        cur = b
                if cur <= u:
                    if nk == iv.shape[1]:
                        iv = _grow_rows(iv)
                    iv[g, nk] = cur
                    iv[g + 1, nk] = u
                    nk += 1
            h, g = g, h
            ko = k
            k = nk
            c += 1
        # the corners on the next lattice line that are still in view
        x0 = float(c)
        line = _line(o, c)
        if line < 0 or line > n_strips:
            break
        p0 = ptr[line]
        p1 = ptr[line + 1]
        if p0 == p1:
            continue
        d = c - pa
        j = p0  # the intervals run up the line: each goes on from where the one before stopped
        for i in range(k):
            if j == p1:
                break
            b1 = int(math.floor(pb + iv[h + 1, i] * d + _ROW_EPS))
            if bval[j] > b1:
                continue
            q = min(max(int(math.ceil(pb + iv[h, i] * d - _ROW_EPS)), 0), n_pos + 1)
            j = max(j, p0 + first[q, line])
            while j < p1 and bval[j] <= b1:
                cj = ids[j]
                db = bval[j] - pb
                j += 1
                if kmode == 1 and not _way_back_in_octants(keep[cj], o, d, db):
                    continue  # never an edge: not worth the listing and the tests
                if stamp[cj] == tag:
                    continue
                sl = db / d
                stamp[cj] = tag
                out[n_out] = cj
                # the interval holding the slope before the last strip, and the margins to its ends
                m = _lower_bound_row(iv, g + 1, ko, sl)
                sure[n_out] = m < ko and iv[g, m] + _MARGIN < sl and sl + _MARGIN < iv[g + 1, m] and c - 1 > pa
                n_out += 1
    return n_out


@njit(cache=True)
def scan_candidates(idx, px, py, octs, stamp, tag, upper=False):
    """Corners possibly visible from point (px, py): a superset of those joined to it by a free
    segment, in the directions of the closed octants of bitmask `octs` (`bend_octants`; -1 for
    all). With `upper`, only directions (dx, dy) with dy > 0, or dy = 0 and dx > 0 (the corners
    after p in `convex_corners`' row-major order, and some others). `stamp` (C,) int64 marks
    corners already listed in scan `tag`; `idx` is `scan_index`. Returns (corners, sure)."""
    out = np.empty(stamp.shape[0], np.int64)
    sure = np.empty(stamp.shape[0], np.bool_)
    n = _scan_into(idx, px, py, octs, stamp, tag, upper, out, sure, np.empty(0, np.uint8), 0)
    return out[:n], sure[:n]


@njit(cache=True, inline="always")
def _way_back_in_octants(octs, o, da, db):
    """Does the way back from a corner at (da, db) in cone o's coordinates (integers, so exact)
    lie in its octants `octs` (`_in_oct`)?"""
    if o == 0:
        dx, dy = da, db
    elif o == 1:
        dx, dy = -da, db
    elif o == 2:
        dx, dy = db, da
    else:
        dx, dy = db, -da
    return _in_oct(octs, -dx, -dy)


@njit(cache=True)
def _scan_into(idx, px, py, octs, stamp, tag, upper, out, sure, keep, kmode):
    """`scan_candidates` into the caller's out and sure (room for every corner): returns how many.
    With kmode 1, it lists only the corners c that see p in their octants keep[c] (a corner's
    `bend_octants`), since only those can be its neighbours (less than half of all it sees)."""
    return _scan_cones(idx, px, py, octs, stamp, tag, upper, out, sure, keep, kmode, _INF, _INF, _INF, _INF, 0)


@njit(cache=True)
def scan_within(idx, px, py, stamp, tag, out, sure, r_xp, r_xn, r_yp, r_yn, n0):
    """What `scan_candidates` lists in every direction from point (px, py), at least the corners up
    to r_xp cells along +x in the directions within 45 degrees of +x, and likewise along -x, +y and
    -y (inf: all of them), appended to out and sure from n0; corners stamped with the same tag are
    not listed again. Returns the new count."""
    return _scan_cones(idx, px, py, -1, stamp, tag, False, out, sure, np.empty(0, np.uint8), 0,
                       r_xp, r_xn, r_yp, r_yn, n0)


@njit(cache=True, inline="always")
def _scan_cones(idx, px, py, octs, stamp, tag, upper, out, sure, keep, kmode, r0, r1, r2, r3, n0):
    """`_scan_into` with the cones along +x, -x, +y and -y cut at r0..r3, listing from n0 on."""
    n = n0
    if not (0.0 <= px <= idx[0].shape[1] and 0.0 <= py <= idx[5].shape[1]):
        return n  # outside the grid (or not a number): nothing is in view
    for o in range(4):
        if upper and o == 3:
            continue  # south: every direction has dy < 0
        if o == 0:
            pa, pb = px, py
        elif o == 1:
            pa, pb = -px, py
        elif o == 2:
            pa, pb = py, px
        else:
            pa, pb = -py, px
        # the cone's half with slope <= 0 and the one with slope >= 0
        want_l = (octs >> (2 * o)) & 1
        want_h = (octs >> (2 * o + 1)) & 1
        if not want_l and not want_h:
            continue
        lo = -1.0 - _SLOPE_EPS if want_l else 0.0
        hi = 1.0 + _SLOPE_EPS if want_h else 0.0
        if upper and o < 2:
            lo = max(lo, 0.0)  # east and west: dy >= 0
        reach = r0 if o == 0 else r1 if o == 1 else r2 if o == 2 else r3
        n = _scan_cone(idx, o, pa, pb, lo, hi, out, sure, n, stamp, tag, keep, kmode, reach)
    return n


@njit(cache=True)
def _visible(blocked, clear, ax, ay, bx, by, sure):
    """Exact: is the segment from a to corner b free? With `sure` (from a's scan), only its piece
    in the last strip before b can meet a blocked cell (`_last_cell_free`)."""
    if not sure:
        return not segment_blocked_fast(blocked, clear, ax, ay, bx, by)
    return _last_cell_free(blocked, bx - ax, by - ay, bx, by)


@njit(cache=True, inline="always")
def _last_cell_free(blocked, dx, dy, bx, by):
    """Is the piece in the last strip (between the lattice lines one and zero cells before b along
    the scan's axis) of a segment arriving at corner b along (dx, dy) free, when the scan kept the
    segment clear by a margin of every blocked cell before that strip (`_scan_cone`'s sure)?

    Since |slope| <= 1 in the scan's cone, the piece's inside lies in one cell: the one with corner b
    that the direction comes from, whichever cone listed b (on a diagonal both give the same cell).
    Its end on the strip's near lattice line is free: a point on a cell side is blocked only with
    both cells beside it blocked, a lattice point only with two diagonal cells blocked, and the cells
    before the strip that touch that end are free. Its end b is free (a corner has one blocked cell).
    Along a lattice line (dx or dy zero) the piece runs between two cells at b, not both blocked."""
    if dx == 0.0 or dy == 0.0:
        return True
    c = int(bx) - 1 if dx > 0.0 else int(bx)
    r = int(by) - 1 if dy > 0.0 else int(by)
    return not _cell_blocked(blocked, r, c)


# --- the visibility graph -----------------------------------------------------------------------
@njit(cache=True, parallel=True)
def corner_visibility_all_pairs(blocked, clear, corners, live):
    """Bit-packed upper-triangular visibility among corners, for pairs whose segment lies in a live
    octant at both ends (`live`: octant masks, e.g. `bend_octants`' narrow) and passes through no
    corner that makes it redundant (`through_corner`, here by lattice point), by testing every
    pair: O(C^2), kept as the check of `corner_neighbours`."""
    n = corners.shape[0]
    nbytes = (n + 7) // 8
    bits = np.zeros((n, nbytes), dtype=np.uint8)
    lattice = np.full((blocked.shape[0] + 1, blocked.shape[1] + 1), -1, np.int64)
    for c in range(n):
        lattice[int(corners[c, 1]), int(corners[c, 0])] = c
    for a in prange(n):
        ax = corners[a, 0]
        ay = corners[a, 1]
        la = live[a]
        for b in range(a + 1, n):
            dx = corners[b, 0] - ax
            dy = corners[b, 1] - ay
            if not _in_oct(la, dx, dy) or not _in_oct(live[b], -dx, -dy):
                continue
            if _through_lattice(lattice, live, ax, ay, dx, dy):
                continue
            if not segment_blocked_fast(blocked, clear, ax, ay, corners[b, 0], corners[b, 1]):
                bits[a, b >> 3] |= np.uint8(1 << (b & 7))
    return bits


@njit(cache=True, inline="always")
def through_corner(idx, octs_at, live, ax, ay, dx, dy):
    """Does the segment from lattice point (ax, ay) along the lattice vector (dx, dy) pass through
    a corner c (strictly inside) with both directions in its live octants? Then the edges a-c and
    c-b are in the graph whenever a-b would be (a piece of a free segment is free), and a-c-b, a
    straight pass, is as long: a-b is left out. Along a lattice line only the corners on it are
    read (`scan_index`), elsewhere each lattice point inside, in `octs_at` (`octants_at`)."""
    if dx == 0.0 or dy == 0.0:
        if dx == 0.0:  # a lattice column: corners by y
            line, p0, p1 = int(ax), int(min(ay, ay + dy)), int(max(ay, ay + dy))
            ptr, pos, ids, first = idx[2], idx[3], idx[4], idx[10]
        else:
            line, p0, p1 = int(ay), int(min(ax, ax + dx)), int(max(ax, ax + dx))
            ptr, pos, ids, first = idx[7], idx[8], idx[9], idx[11]
        j = ptr[line] + first[p0 + 1, line]
        while j < ptr[line + 1] and pos[j] < p1:
            c = ids[j]
            if _in_oct(live[c], dx, dy) and _in_oct(live[c], -dx, -dy):
                return True
            j += 1
        return False
    g, sx, sy = _lattice_step(dx, dy)
    for k in range(1, g):
        o = octs_at[int(ay) + k * sy, int(ax) + k * sx]
        if o != 0 and _in_oct(o, dx, dy) and _in_oct(o, -dx, -dy):
            return True
    return False


def octants_at(shape: tuple, corners: np.ndarray, live: np.ndarray) -> np.ndarray:
    """(H + 1, W + 1) uint8: each corner's live octants at its lattice point, 0 elsewhere (what
    `through_corner` reads: a quarter of the lattice of corner ids, and no look-up after it)."""
    out = np.zeros(shape, np.uint8)
    out[corners[:, 1].astype(np.int64), corners[:, 0].astype(np.int64)] = live
    return out


@njit(cache=True, inline="always")
def _lattice_step(dx, dy):
    """(g, sx, sy): g = gcd(|dx|, |dy|) of a lattice vector, whose segment holds g - 1 lattice
    points inside, (sx, sy) apart."""
    ux = abs(int(dx))
    uy = abs(int(dy))
    while uy:
        ux, uy = uy, ux % uy
    return ux, int(dx) // max(ux, 1), int(dy) // max(ux, 1)


@njit(cache=True, inline="always")
def _through_lattice(lattice, live, ax, ay, dx, dy):
    """`through_corner` by looking up each lattice point inside the segment in a lattice of
    corner ids (-1 where none)."""
    g, sx, sy = _lattice_step(dx, dy)
    for k in range(1, g):
        c = lattice[int(ay) + k * sy, int(ax) + k * sx]
        if c >= 0 and _in_oct(live[c], dx, dy) and _in_oct(live[c], -dx, -dy):
            return True
    return False


@njit(cache=True)
def _is_neighbour(blocked, clear, idx, corners, live, octs_at, a, b, sure):
    """Is candidate corner b > a a visibility-graph neighbour of a: each lies in a live octant of
    the other, no corner between them makes the edge redundant (`through_corner`), and the segment
    between them is free (`sure`: the scan kept a margin all the way)."""
    if b <= a:
        return False
    dx = corners[b, 0] - corners[a, 0]
    dy = corners[b, 1] - corners[a, 1]
    if not _in_oct(live[a], dx, dy) or not _in_oct(live[b], -dx, -dy):
        return False
    if through_corner(idx, octs_at, live, corners[a, 0], corners[a, 1], dx, dy):
        return False
    return _visible(blocked, clear, corners[a, 0], corners[a, 1], corners[b, 0], corners[b, 1], sure)


@njit(cache=True, parallel=True)
def corner_neighbours(blocked, clear, idx, corners, live, octs_at, cap, lo, hi):
    """For each corner a in lo..hi-1, the corners b > a it sees with a segment in a live octant at
    both ends (`octs_at`: `octants_at` of `live`).

    Returns (nb, count): row a - lo of nb (hi - lo, cap) int32 holds the first `cap` of them, of
    count (hi - lo,) the number of them; rows with count > cap are to be redone by
    `corner_neighbours_of` with more room.
    """
    n = corners.shape[0]
    nb = np.empty((hi - lo, cap), np.int32)
    count = np.zeros(hi - lo, np.int64)
    chunks = min(hi - lo, 16)
    for t in prange(chunks):
        stamp = np.zeros(n, np.int64)
        cands = np.empty(n, np.int64)
        sure = np.empty(n, np.bool_)
        for a in range(lo + t, hi, chunks):
            ax = corners[a, 0]
            ay = corners[a, 1]
            nc = _scan_into(idx, ax, ay, live[a], stamp, a + 1, True, cands, sure, live, 1)
            m = 0
            for j in range(nc):
                b = cands[j]
                if _is_neighbour(blocked, clear, idx, corners, live, octs_at, a, b, sure[j]):
                    if m < cap:
                        nb[a - lo, m] = b
                    m += 1
            count[a - lo] = m
    return nb, count


@njit(cache=True, parallel=True)
def corner_neighbours_of(blocked, clear, idx, corners, live, octs_at, rows, offsets):
    """The neighbours that `corner_neighbours` counted for corners `rows` (same rule, full lists):
    those of rows[k] at out[offsets[k]:offsets[k + 1]]."""
    n = corners.shape[0]
    out = np.empty(offsets[-1], np.int32)
    chunks = min(rows.shape[0], 64)
    for t in prange(chunks):
        stamp = np.zeros(n, np.int64)
        cands = np.empty(n, np.int64)
        sure = np.empty(n, np.bool_)
        for r in range(t, rows.shape[0], chunks):
            a = rows[r]
            nc = _scan_into(idx, corners[a, 0], corners[a, 1], live[a], stamp, a + 1, True, cands, sure,
                            live, 1)
            k = offsets[r]
            for j in range(nc):
                b = cands[j]
                if k < offsets[r + 1] and _is_neighbour(blocked, clear, idx, corners, live, octs_at, a, b, sure[j]):
                    out[k] = b
                    k += 1
    return out


@njit(cache=True)
def _gather(nb, count, over, extra, offsets):
    """A block's neighbour lists end to end, row by row (`corner_neighbours`): from nb, except the
    rows `over` (ascending, count above nb's room), whose lists are in extra[offsets[k]:offsets[k + 1]]."""
    out = np.empty(count.sum(), np.int32)
    k = 0
    j = 0
    for r in range(count.shape[0]):
        m = count[r]
        if j < over.shape[0] and over[j] == r:
            out[k:k + m] = extra[offsets[j]:offsets[j + 1]]
            j += 1
        else:
            out[k:k + m] = nb[r, :m]
        k += m
    return out


@njit(cache=True, parallel=True)
def _csr(corners, quad, count, later):
    """The symmetric graph as CSR from each corner's later neighbours (count[a] of them, end to end
    in `later`): indptr, indices, weights (the edges' lengths) and split, each row in angular order
    (`_angle_key`; equal directions by index), its quadrant 1 from split[row] on."""
    n = corners.shape[0]
    indptr = np.zeros(n + 1, np.int64)
    for a in range(n):
        indptr[a + 1] += count[a]
    for i in range(later.shape[0]):
        indptr[later[i] + 1] += 1
    for r in range(n):
        indptr[r + 1] += indptr[r]
    indices = np.empty(indptr[n], np.int64)
    fill = indptr[:-1].copy()
    at = 0
    for a in range(n):  # each edge into its later end's row; the earlier end's own list comes next
        for _ in range(count[a]):
            b = later[at]
            indices[fill[b]] = a
            fill[b] += 1
            at += 1
    start = np.empty(n + 1, np.int64)  # where each corner's list starts in `later`
    start[0] = 0
    for a in range(n):
        start[a + 1] = start[a] + count[a]
    weights = np.empty(indptr[n])
    split = np.empty(n, np.int64)
    for r in prange(n):
        lo, hi = indptr[r], indptr[r + 1]
        indices[fill[r]:hi] = later[start[r]:start[r + 1]]
        key = np.empty(hi - lo)
        for e in range(lo, hi):
            c = indices[e]
            key[e - lo] = _angle_key(quad[r], corners[c, 0] - corners[r, 0], corners[c, 1] - corners[r, 1])
        order = np.argsort(key)
        ids = indices[lo:hi].copy()
        k = lo
        for j in range(hi - lo):
            e = lo + j
            indices[e] = ids[order[j]]
            i = e  # equal directions (rare: collinear edges) by index, whatever order they came in
            while i > lo and key[order[i - lo - 1]] == key[order[j]] and indices[i - 1] > indices[i]:
                indices[i - 1], indices[i] = indices[i], indices[i - 1]
                i -= 1
            if key[order[j]] < 1.5:
                k = e + 1
        split[r] = k
        for e in range(lo, hi):
            c = indices[e]
            weights[e] = np.hypot(corners[r, 0] - corners[c, 0], corners[r, 1] - corners[c, 1])
    return indptr, indices, weights, split


@njit(cache=True, inline="always")
def _angle_key(quad, dx, dy):
    """Where direction (dx, dy) from a corner comes in its row (`_csr`): in quadrant 0 (`_side`),
    0 to 1 turning from its first axis towards the blocked cell, then in quadrant 1, 2 to 3 turning
    away from it. A path coming in from one quadrant goes on taut only into the other
    (`extendable`), and there `_taut` holds for the edges turning at least as far towards the
    blocked cell as the way in: a tail of that quadrant's edges in this order. (A ratio of
    integers: equal directions get equal keys, and distinct ones keep their order.)"""
    qx, qy = _blocked_side(quad)
    fx = -qx * dx  # the frame of `_side`
    fy = -qy * dy
    if fx >= 0.0 and fy <= 0.0:
        return -fy / (fx - fy)  # 0 along +x, 1 along -y
    return 3.0 - fy / (fy - fx)  # 2 along +y, 3 along -x


@njit(cache=True)
def extendable(corners, quad, indptr, indices, split):
    """(E,) bool, for each directed CSR edge a->b: can a path coming in along it go on taut at b
    along another of b's edges? A shortest path bending at b (or passing straight through it)
    leaves it once beside each of b's two free cells (`bend_octants`), so the way on must lie in
    the other one of those two quadrants than a. A search needs an edge that cannot go on only to
    finish at the goal.

    In b's own frame (its blocked cell towards (-1, -1)), a way in from the quadrant (+, -) can go
    on to (-, +) only turning towards the blocked cell: the most counter-clockwise of b's edges
    there is the one to try; from (-, +), the most clockwise one in (+, -): in the rows' angular order
    (`_csr`), the last edge of that quadrant. One thread: a pass over the edges, shorter than waking
    the others on a busy machine."""
    n = indptr.shape[0] - 1
    ext = np.zeros(indices.shape[0], np.bool_)
    for a in range(n):
        for e in range(indptr[a], indptr[a + 1]):
            b = indices[e]
            qx, qy = _blocked_side(quad[b])
            fx, fy = -qx, -qy  # b's frame = original times (fx, fy)
            ix = fx * (corners[b, 0] - corners[a, 0])  # the way in, in b's frame
            iy = fy * (corners[b, 1] - corners[a, 1])
            if -ix >= 0.0 and -iy <= 0.0:  # a in (+, -): on into (-, +), b's quadrant 1
                f = indptr[b + 1] - 1 if split[b] < indptr[b + 1] else -1
            else:
                f = split[b] - 1 if split[b] > indptr[b] else -1
            if f >= 0:
                w = indices[f]
                ext[e] = _taut(0, ix, iy, fx * (corners[w, 0] - corners[b, 0]), fy * (corners[w, 1] - corners[b, 1]))
    return ext


# --- the whole graph ------------------------------------------------------------------------------
class VisibilityGraph:
    """Convex corners (C, 2) in cells, their quadrants, octant masks, a lattice index (H+1, W+1;
    -1 where no corner), what their scans read, the graph among them (CSR) and which of its directed
    edges can go on taut (`ext`, `extendable`)."""

    def __init__(self, blocked: np.ndarray, clear: np.ndarray, region: np.ndarray | None = None):
        self.blocked, self.clear = blocked, clear
        corners, quad = convex_corners(blocked, region)
        narrow, wide = bend_octants(blocked, corners, quad)
        self.corners, self.quad, self.narrow, self.wide = corners, quad, narrow, wide
        self.lattice = np.full((blocked.shape[0] + 1, blocked.shape[1] + 1), -1, np.int32)
        self.lattice[corners[:, 1].astype(np.int64), corners[:, 0].astype(np.int64)] = np.arange(len(corners))
        self.idx = idx = scan_index(blocked, corners)
        n = len(corners)
        if not n:
            self.indptr, self.indices, self.weights = np.zeros(1, np.int64), np.zeros(0, np.int64), np.zeros(0)
            self.ext = np.zeros(0, np.bool_)
            self.split = np.zeros(0, np.int64)
            return
        # in blocks of corners, so that room for many neighbours per corner costs little memory
        cap, block = NEIGHBOUR_ROOM, CORNER_BLOCK
        counts, lists = [], []
        octs_at = octants_at(self.lattice.shape, corners, narrow)
        for lo in range(0, n, block):
            nb, count = corner_neighbours(blocked, clear, idx, corners, narrow, octs_at, cap, lo,
                                          min(n, lo + block))
            over = np.flatnonzero(count > cap)
            offsets = np.r_[0, np.cumsum(count[over])].astype(np.int64)
            extra = (corner_neighbours_of(blocked, clear, idx, corners, narrow, octs_at, over + lo, offsets)
                     if len(over) else np.zeros(0, np.int32))
            counts.append(count)
            lists.append(_gather(nb, count, over, extra, offsets))
        self.indptr, self.indices, self.weights, self.split = _csr(corners, quad, np.concatenate(counts),
                                                                   np.concatenate(lists))
        self.ext = extendable(corners, quad, self.indptr, self.indices, self.split)

    @property
    def csr(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.indptr, self.indices, self.weights

    def shortest_paths(self, lm: np.ndarray, starts: np.ndarray, goals: np.ndarray) -> np.ndarray:
        """`pair_shortest_paths` for (N, 2) starts and goals in cells, with landmark distances lm;
        inf for a pair whose start or goal is not in free space."""
        from ._pair_search import HEAP_ROOM, pair_shortest_paths  # the searches build on this module

        starts, goals = np.ascontiguousarray(starts, np.float64), np.ascontiguousarray(goals, np.float64)
        out = pair_shortest_paths(self.blocked, self.clear, self.idx, self.corners, self.quad, self.narrow,
                                  self.wide, self.lattice, self.indptr, self.indices, self.weights, self.ext,
                                  self.split, lm,
                                  starts, goals, 4 * numba.get_num_threads(), HEAP_ROOM)
        out[outside_free_space(self.blocked, starts) | outside_free_space(self.blocked, goals)] = np.inf
        return out


@njit(cache=True)
def outside_free_space(blocked: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Which points (N, 2) in cells lie outside free space (`_point_blocked`; beyond the grid or
    not a number counts as outside). The search assumes its ends are free; this makes a pinch a
    dead end there too."""
    out = np.empty(pts.shape[0], np.bool_)
    for i in range(pts.shape[0]):
        x, y = pts[i, 0], pts[i, 1]
        out[i] = not _near_grid(blocked, x, y) or _point_blocked(blocked, _snap(x), _snap(y))
    return out
