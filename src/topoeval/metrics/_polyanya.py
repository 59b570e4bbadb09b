"""Exact any-angle shortest paths without a visibility graph: Polyanya over the rectangle mesh.

Polyanya (Cui, Harabor and Grastien, IJCAI 2017) is A* over search nodes (root, interval): the
interval is a piece of an edge of the mesh (`_mesh.RectMesh`), every point of which is seen from
the root through the polygons behind it, and the root is the start or a convex corner (a lattice
point with exactly one blocked cell round it, where a shortest path may bend). Expanding a node
projects the interval through the polygon beyond it: the edges seen from the root through the
interval give nodes with the same root; when an end of the interval is a corner, the edges behind
it (out of the root's sight) give nodes rooted at that corner. f is g (the length to the root)
plus the shortest way from the root through the interval to the goal (the goal mirrored across the
interval's line when it lies on the root's side). The first goal node taken off the heap is the
shortest path. A node whose root was reached by a shorter way is dropped (root-level pruning),
and so is a node that would enter what hangs from the mesh by that one edge (`_mesh._pendant_forest`:
dead ends, pockets along a jagged wall) without the goal there: a shortest path never goes in and
out across the same edge.
A node that is the only one its parent made is expanded at once, without the heap.

Paths run along rectangle sides too: a side seen edge-on from the root holds no interval, so a
corner on it where the path can turn into the rectangle across the side starts a node that sees the
whole of that rectangle ("full view", as the start sees its own rectangles).

The cone of a node is bounded by two rays from the root, each kept as a direction through a
lattice point, so that with a lattice root the side tests are exact; an expansion tests only the
edges from where one ray leaves the rectangle to where the other does (and those behind a corner
end). Coordinates are continuous cell coordinates (x = col, y = row), as in `_kernels`.

Optionally (`Polyanya.lengths(landmarks=K)`), K searches without a goal from landmark points give
exact lengths d(L, .) to every corner and to every start and goal, and the bound on the rest of
the way from a root r becomes the larger of the above and max |d(L, t) - d(L, r)| (the ALT bound,
exact by the triangle inequality): fewer nodes per pair, at the cost of K searches over the whole
map.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import njit, prange

from ._kernels import _heap_pop, _heap_push

#: a search's nodes to start with (more when a search needs them)
NODE_ROOM = 1 << 12
#: a search without a goal's nodes to start with
FLOOD_ROOM = 1 << 16
_TINY = 1e-12  # intervals shorter than this (in edge parameter) are points: their neighbours cover them
_EPS = 1e-12  # root lengths within this are ties

# node layout: nf[i] = rx, ry, g, ax, ay, bx, by, dax, day, dbx, dby; ni[i] = root id, root key, poly, edge
# edge = -1: a full-view node (the root sees all of `poly`); poly = -1: the goal, f its length


@njit(cache=True, inline="always")
def _cross(ax, ay, bx, by):
    return ax * by - ay * bx


@njit(cache=True, inline="always")
def _dist(ax, ay, bx, by):
    return math.sqrt((ax - bx) ** 2 + (ay - by) ** 2)


@njit(cache=True, inline="always")
def _h(rx, ry, ax, ay, bx, by, dax, day, dbx, dby, px, py, qx, qy, tx, ty):
    """The shortest way from root r through the interval [a, b] (on the line p-q, r on its left)
    to t: the goal mirrored to the far side when on r's side, then straight or through an end."""
    if _cross(qx - px, qy - py, tx - px, ty - py) > 0.0:
        if py == qy:
            ty = 2.0 * py - ty
        else:
            tx = 2.0 * px - tx
    if _cross(dax, day, tx - rx, ty - ry) <= 0.0 and _cross(dbx, dby, tx - rx, ty - ry) >= 0.0:
        return _dist(rx, ry, tx, ty)
    return min(_dist(rx, ry, ax, ay) + _dist(ax, ay, tx, ty), _dist(rx, ry, bx, by) + _dist(bx, by, tx, ty))


@njit(cache=True, inline="always")
def _corner_id(lattice, x, y):
    return lattice[int(y), int(x)]


@njit(cache=True, inline="always")
def _is_goal(gpolys, p):
    for i in range(gpolys.shape[0]):
        if gpolys[i] == p:
            return True
    return False


@njit(cache=True, inline="always")
def _goal_below(tree, gpolys, q):
    """Does the goal lie in what hangs from rectangle q (`_mesh._pendant_forest`)?"""
    for i in range(gpolys.shape[0]):
        p = gpolys[i]
        if p >= 0 and tree[q, 1] <= tree[p, 1] <= tree[q, 2]:
            return True
    return False


@njit(cache=True, inline="always")
def _new_root(best, bkey, stamp, tag, rid, g, key):
    """Root-level pruning: may a node rooted at corner rid with length g (created by node `key`) go on?"""
    if stamp[rid] == tag:
        if g >= best[rid] - _EPS and bkey[rid] != key:
            return False
        if g < best[rid]:
            best[rid] = g
            bkey[rid] = key
        return True
    stamp[rid] = tag
    best[rid] = g
    bkey[rid] = key
    return True


@njit(cache=True, inline="always")
def _alloc(free, nfree, n, cap):
    """A node slot: a freed one, else the next fresh one (cap when there is none)."""
    if nfree > 0:
        return free[nfree - 1], nfree - 1, n
    if n == cap:
        return cap, nfree, n
    return n, nfree, n + 1


@njit(cache=True, inline="always")
def _landmark_bound(lm, lt, ls, rid):
    """max over landmarks L of |d(L, t) - d(L, root)|: the root is a corner (rid) or the start."""
    best = 0.0
    for i in range(lt.shape[0]):
        dr = lm[i, rid] if rid >= 0 else ls[i]
        if dr < np.inf and lt[i] < np.inf:
            best = max(best, abs(lt[i] - dr))
    return best


@njit(cache=True, inline="always")
def _reach(full, rx, ry, g, ax, ay, bx, by, dax, day, dbx, dby, ga, gb, a_id, b_id, px, py):
    """The length of the way to point p (in the polygon being expanded) that the node gives: straight
    from the root when p is in its view, else round the corner at a or b; inf when it gives none."""
    if full:
        return g + _dist(rx, ry, px, py)
    oa = _cross(dax, day, px - rx, py - ry)
    ob = _cross(dbx, dby, px - rx, py - ry)
    if oa <= 0.0 and ob >= 0.0:
        return g + _dist(rx, ry, px, py)
    if oa > 0.0 and a_id >= 0:
        return ga + _dist(ax, ay, px, py)
    if ob < 0.0 and b_id >= 0:
        return gb + _dist(bx, by, px, py)
    return np.inf


@njit(cache=True, inline="always")
def _exit_step(rects, vs, p0, m, kk, P, rx, ry, dx, dy):
    """How many edges after the entry edge kk lies the edge where the ray from r along d leaves
    rectangle P (to within one: the edges next to it are tested exactly anyway); -1 for a ray
    parallel to the axes, which may run along a side."""
    if dx == 0.0 or dy == 0.0:
        return -1
    x0, y0, x1, y1 = float(rects[P, 0]), float(rects[P, 1]), float(rects[P, 2]), float(rects[P, 3])
    w = x1 - x0
    h = y1 - y0
    tx = ((x1 if dx > 0.0 else x0) - rx) / dx
    ty = ((y1 if dy > 0.0 else y0) - ry) / dy
    if tx <= ty:
        y = ry + tx * dy
        s = w + (y - y0) if dx > 0.0 else 2.0 * w + h + (y1 - y)
    else:
        x = rx + ty * dx
        s = w + h + (x1 - x) if dy > 0.0 else x - x0
    lo = p0
    hi = p0 + m
    while hi - lo > 1:  # the last vertex at or before s
        mid = (lo + hi) >> 1
        if vs[mid] <= s:
            lo = mid
        else:
            hi = mid
    return (lo - p0 - kk) % m


@njit(cache=True, inline="always")
def _offer(hk, hv, size, made, held, held_f, node, f):
    """A new successor `node` with key `f`: the first is held back (a node's only successor is
    expanded at once, without the heap); once there is a second, both go on the heap.
    Returns (size, made, held, held_f)."""
    made += 1
    if made == 1:
        return size, made, node, f
    if made == 2:
        size = _heap_push(hk, hv, size, held_f, held)
    return _heap_push(hk, hv, size, f, node), made, held, held_f


@njit(cache=True)
def _search(ptr, vx, vy, nbr, twin, degree, tree, rects, vs, lattice, label, sx, sy, tx, ty, lm, lt, ls, flood, pt_ptr, pt_idx,
            pts, reached, nf, ni, hk, hv, free, best, bkey, stamp, tag, stats):
    """The exact shortest path length from s to t (both in free space), inf when there is none,
    or -1 when the node arrays (nf, ni, hk, hv, free) ran out of room.

    lm (K, C): landmark distances to the corners (inf where unknown), lt and ls (K,) to t and s;
    they tighten the bound on the rest of the way (K = 0: none). With `flood`, there is no goal:
    the search runs until no node is left, and `reached` gets the exact length to each of the
    points `pts` listed per polygon in pt_ptr, pt_idx (tested as the goal is). tree: the mesh's
    pendant forest. stats (2,) gains the peak number of nodes held and the number expanded."""
    cap = nf.shape[0]
    h, w = label.shape
    # the rectangles holding s (seen whole from s) and t
    gpolys = np.full(4, -1, np.int64)
    spolys = np.full(4, -1, np.int64)
    for which in range(2):
        px, py = (sx, sy) if which == 0 else (tx, ty)
        out = spolys if which == 0 else gpolys
        if which == 1 and flood:
            break
        cx = int(math.floor(px))
        cy = int(math.floor(py))
        k = 0
        for dy in range(2):
            for dx in range(2):
                c = cx - dx
                r = cy - dy
                if dx == 1 and px != cx or dy == 1 and py != cy:
                    continue
                if 0 <= c < w and 0 <= r < h and label[r, c] >= 0:
                    lab = label[r, c]
                    if not _is_goal(out, lab):
                        out[k] = lab
                        k += 1
    n = 0
    nfree = 0
    serial = 0  # numbers the expansions: the key of the roots each creates
    pops = 0
    size = 0
    h0 = 0.0 if flood else max(_dist(sx, sy, tx, ty), _landmark_bound(lm, lt, ls, -1))
    for i in range(4):
        if spolys[i] < 0:
            continue
        nn, nfree, n = _alloc(free, nfree, n, cap)
        if nn == cap:
            return -1.0
        nf[nn, 0], nf[nn, 1], nf[nn, 2] = sx, sy, 0.0
        ni[nn, 0], ni[nn, 1], ni[nn, 2], ni[nn, 3] = -1, -1, spolys[i], -1
        size = _heap_push(hk, hv, size, h0, nn)
    chain = -1  # a node to expand next without the heap: the only one its parent made
    while size > 0 or chain >= 0:
        if chain >= 0:
            cur = chain
            chain = -1
        else:
            f, cur, size = _heap_pop(hk, hv, size)
        free[nfree] = cur  # its slot is free once it is expanded (nothing refers to it)
        nfree += 1
        P = ni[cur, 2]
        if P < 0:
            stats[0] += n
            stats[1] += pops
            return f  # the goal
        rid = ni[cur, 0]
        if rid >= 0 and bkey[rid] != ni[cur, 1]:
            continue  # its root was reached by a shorter way since
        pops += 1
        serial += 1
        rx, ry, g = nf[cur, 0], nf[cur, 1], nf[cur, 2]
        rkey = ni[cur, 1]
        p0 = ptr[P]
        m = ptr[P + 1] - p0
        k = ni[cur, 3]
        full = k < 0
        ax = ay = bx = by = dax = day = dbx = dby = 0.0
        ga = gb = g
        a_id = b_id = -1
        kk = 0
        if not full:  # an interval [a, b] on edge k (from vertex k to k + 1 of P), root r on its right
            kk = k - p0
            ax, ay, bx, by = nf[cur, 3], nf[cur, 4], nf[cur, 5], nf[cur, 6]
            dax, day, dbx, dby = nf[cur, 7], nf[cur, 8], nf[cur, 9], nf[cur, 10]
            k1 = p0 + (kk + 1) % m
            a_id = _corner_id(lattice, ax, ay) if ax == vx[k] and ay == vy[k] else -1
            b_id = _corner_id(lattice, bx, by) if bx == vx[k1] and by == vy[k1] else -1
            ga = g + _dist(rx, ry, ax, ay)
            gb = g + _dist(rx, ry, bx, by)
            if a_id >= 0 and not _new_root(best, bkey, stamp, tag, a_id, ga, serial):
                a_id = -1
            if b_id >= 0 and not _new_root(best, bkey, stamp, tag, b_id, gb, serial):
                b_id = -1
        if flood:
            for e in range(pt_ptr[P], pt_ptr[P + 1]):
                i = pt_idx[e]
                d = _reach(full, rx, ry, g, ax, ay, bx, by, dax, day, dbx, dby, ga, gb, a_id, b_id, pts[i, 0],
                           pts[i, 1])
                if d < reached[i]:
                    reached[i] = d
        elif _is_goal(gpolys, P):
            d = _reach(full, rx, ry, g, ax, ay, bx, by, dax, day, dbx, dby, ga, gb, a_id, b_id, tx, ty)
            if d < np.inf:
                nn, nfree, n = _alloc(free, nfree, n, cap)
                if nn == cap:
                    return -1.0
                ni[nn, 2] = -1
                size = _heap_push(hk, hv, size, d, nn)
        first, last = 0, m - 1
        if not full:  # only the edges the cone meets, and those behind a corner end
            sb = _exit_step(rects, vs, p0, m, kk, P, rx, ry, dbx, dby)
            sa = _exit_step(rects, vs, p0, m, kk, P, rx, ry, dax, day)
            first = 1 if b_id >= 0 or sb < 0 else max(1, sb - 1)
            last = m - 1 if a_id >= 0 or sa <= 0 else min(m - 1, sa + 1)  # 0: out through vertex k
            if first > last:
                first, last = 1, m - 1
        held = -1  # the first node made here, held back: pushed once another is made
        held_f = 0.0
        made = 0
        for step in range(first, last + 1):
            j = p0 + (kk + step) % m
            q = nbr[j]
            if q < 0:
                continue
            if flood:
                if degree[q] == 1 and pt_ptr[q + 1] == pt_ptr[q]:
                    continue  # a dead end without a point to reach
            elif tree[q, 0] == P and not _goal_below(tree, gpolys, q):
                continue  # what hangs from P by this edge only: a shortest path goes in only to the goal
            j1 = p0 + (kk + step + 1) % m
            px, py, qx, qy = vx[j], vy[j], vx[j1], vy[j1]
            for who in range(3):  # seen from r; behind a (rooted at a); behind b (rooted at b)
                if who == 0:
                    ox, oy, og, oid = rx, ry, g, rid
                elif who == 1:
                    if a_id < 0:
                        continue
                    ox, oy, og, oid = ax, ay, ga, a_id
                else:
                    if b_id < 0:
                        continue
                    ox, oy, og, oid = bx, by, gb, b_id
                if _cross(px - ox, py - oy, qx - ox, qy - oy) == 0.0:
                    # seen edge-on from o: a corner at its near end may turn into q (o itself too, but
                    # not the root of a full view, whose own rectangles are all seen already)
                    if who == 0 and not full and not (_cross(dax, day, px - rx, py - ry) <= 0.0
                                                      and _cross(dbx, dby, px - rx, py - ry) >= 0.0
                                                      and _cross(dax, day, qx - rx, qy - ry) <= 0.0
                                                      and _cross(dbx, dby, qx - rx, qy - ry) >= 0.0):
                        continue
                    ux, uy = (px, py) if _dist(ox, oy, px, py) <= _dist(ox, oy, qx, qy) else (qx, qy)
                    if full and ux == ox and uy == oy:
                        continue
                    u = _corner_id(lattice, ux, uy)
                    if u < 0:
                        continue
                    gu = og + _dist(ox, oy, ux, uy)
                    if u == oid:
                        ukey = rkey if who == 0 else serial
                    elif _new_root(best, bkey, stamp, tag, u, gu, serial):
                        ukey = serial
                    else:
                        continue
                    nn, nfree, n = _alloc(free, nfree, n, cap)
                    if nn == cap:
                        return -1.0
                    nf[nn, 0], nf[nn, 1], nf[nn, 2] = ux, uy, gu
                    ni[nn, 0], ni[nn, 1], ni[nn, 2], ni[nn, 3] = u, ukey, q, -1
                    hh = 0.0 if flood else max(_dist(ux, uy, tx, ty), _landmark_bound(lm, lt, ls, u))
                    size, made, held, held_f = _offer(hk, hv, size, made, held, held_f, nn, gu + hh)
                    continue
                lo, hi = 0.0, 1.0
                lo_by, hi_by = 0, 0  # which bounds each end: 0 the edge's vertex, 1 ray a, 2 ray b
                if not full:
                    oap = _cross(dax, day, px - rx, py - ry)
                    oaq = _cross(dax, day, qx - rx, qy - ry)
                    obp = _cross(dbx, dby, px - rx, py - ry)
                    obq = _cross(dbx, dby, qx - rx, qy - ry)
                    if who == 0:  # ob >= 0 and oa <= 0
                        if obp < 0.0 and obq < 0.0 or oap > 0.0 and oaq > 0.0:
                            continue
                        if obp < 0.0:
                            lo, lo_by = obp / (obp - obq), 2
                        elif obq < 0.0:
                            hi, hi_by = obp / (obp - obq), 2
                        if oap > 0.0:
                            t = oap / (oap - oaq)
                            if t > lo:
                                lo, lo_by = t, 1
                        elif oaq > 0.0:
                            t = oap / (oap - oaq)
                            if t < hi:
                                hi, hi_by = t, 1
                    elif who == 1:  # oa > 0
                        if oap <= 0.0 and oaq <= 0.0:
                            continue
                        if oap <= 0.0:
                            lo, lo_by = oap / (oap - oaq), 1
                        elif oaq <= 0.0:
                            hi, hi_by = oap / (oap - oaq), 1
                    else:  # ob < 0
                        if obp >= 0.0 and obq >= 0.0:
                            continue
                        if obp >= 0.0:
                            lo, lo_by = obp / (obp - obq), 2
                        elif obq >= 0.0:
                            hi, hi_by = obp / (obp - obq), 2
                    if hi - lo <= _TINY:
                        continue
                # in q, the interval runs from the end at hi (its a) to the end at lo (its b)
                if hi_by == 0:
                    nax, nay = qx, qy
                else:
                    nax, nay = px + hi * (qx - px), py + hi * (qy - py)
                if lo_by == 0:
                    nbx, nby = px, py
                else:
                    nbx, nby = px + lo * (qx - px), py + lo * (qy - py)
                if hi_by == 1:
                    ndax, nday = dax, day
                elif hi_by == 2:
                    ndax, nday = dbx, dby
                else:
                    ndax, nday = nax - ox, nay - oy
                if lo_by == 1:
                    ndbx, ndby = dax, day
                elif lo_by == 2:
                    ndbx, ndby = dbx, dby
                else:
                    ndbx, ndby = nbx - ox, nby - oy
                nn, nfree, n = _alloc(free, nfree, n, cap)
                if nn == cap:
                    return -1.0
                nf[nn, 0], nf[nn, 1], nf[nn, 2] = ox, oy, og
                nf[nn, 3], nf[nn, 4], nf[nn, 5], nf[nn, 6] = nax, nay, nbx, nby
                nf[nn, 7], nf[nn, 8], nf[nn, 9], nf[nn, 10] = ndax, nday, ndbx, ndby
                ni[nn, 0], ni[nn, 1], ni[nn, 2], ni[nn, 3] = oid, rkey if who == 0 else serial, q, twin[j]
                if flood:
                    hh = 0.0
                else:
                    hh = max(_h(ox, oy, nax, nay, nbx, nby, ndax, nday, ndbx, ndby, px, py, qx, qy, tx, ty),
                             _landmark_bound(lm, lt, ls, oid))
                size, made, held, held_f = _offer(hk, hv, size, made, held, held_f, nn, og + hh)
        if made == 1:
            # the only way on: expanded at once, without the heap (exactness does not need the order:
            # every open node is on the heap when one is taken off, and the bounds are lower bounds)
            chain = held
    stats[0] += n
    stats[1] += pops
    return np.inf


@njit(cache=True)
def _scratch(cap):
    return np.empty((cap, 11)), np.empty((cap, 4), np.int64), np.empty(cap), np.empty(cap, np.int64), np.empty(cap, np.int64)


@njit(cache=True, parallel=True)
def landmark_floods(ptr, vx, vy, nbr, twin, degree, tree, rects, vs, lattice, label, n_corners, sources, pt_ptr, pt_idx, pts, room):
    """For each source point (K, 2): the exact lengths to each point of `pts` (K, M; inf where not
    reached), one search without a goal per source, in parallel."""
    k = sources.shape[0]
    reached = np.full((k, pts.shape[0]), np.inf)
    none = np.zeros((0, 1))
    none1 = np.zeros(0)
    flood = k >= 0  # a run-time value, not a literal: one compiled `_search` serves both callers
    for i in prange(k):
        best = np.empty(max(n_corners, 1))
        bkey = np.empty(max(n_corners, 1), np.int64)
        stamp = np.zeros(max(n_corners, 1), np.int64)
        stats = np.zeros(2, np.int64)
        cap = max(room, 16)
        tag = 0
        while True:
            tag += 1
            nf, ni, hk, hv, free = _scratch(cap)
            reached[i, :] = np.inf
            d = _search(ptr, vx, vy, nbr, twin, degree, tree, rects, vs, lattice, label, sources[i, 0], sources[i, 1], 0.0, 0.0, none,
                        none1, none1, flood, pt_ptr, pt_idx, pts, reached[i], nf, ni, hk, hv, free, best, bkey,
                        stamp, tag, stats)
            if d >= 0.0:
                break
            cap *= 4
    return reached


@njit(cache=True, parallel=True)
def pair_lengths(ptr, vx, vy, nbr, twin, degree, tree, rects, vs, lattice, label, n_corners, starts, goals, lm, lt, ls, chunks, room,
                 counts):
    """`_search` for each (start, goal) pair, in parallel over a few chunks of pairs, each with its
    own scratch; each length is written at its pair's index, so the result does not depend on the
    number of threads. A search that runs out of room is run again with four times more.
    lt, ls (N, K): the landmarks' lengths to each goal and start; counts (N, 2): each search's peak
    number of nodes held and number of nodes expanded."""
    m = starts.shape[0]
    out = np.full(m, np.inf)
    chunks = max(1, min(m, chunks))
    no_pts = np.zeros((0, 2))
    no_ptr = np.zeros(ptr.shape[0], np.int64)
    no_idx = np.zeros(0, np.int64)
    no_reach = np.zeros(0)
    flood = m < 0
    for c in prange(chunks):
        best = np.empty(max(n_corners, 1))
        bkey = np.empty(max(n_corners, 1), np.int64)
        stamp = np.zeros(max(n_corners, 1), np.int64)
        cap = max(room, 16)
        nf, ni, hk, hv, free = _scratch(cap)
        tag = 0
        for i in range(c, m, chunks):
            while True:
                tag += 1
                d = _search(ptr, vx, vy, nbr, twin, degree, tree, rects, vs, lattice, label, starts[i, 0], starts[i, 1], goals[i, 0],
                            goals[i, 1], lm, lt[i], ls[i], flood, no_ptr, no_idx, no_pts, no_reach,
                            nf, ni, hk, hv, free, best, bkey, stamp, tag, counts[i])
                if d >= 0.0:
                    break
                cap *= 4
                nf, ni, hk, hv, free = _scratch(cap)
            out[i] = d
    return out


def _points_by_polygon(label: np.ndarray, pts: np.ndarray, n_polygons: int) -> tuple[np.ndarray, np.ndarray]:
    """CSR (P + 1, idx): the points lying in each rectangle (a point on a side or a lattice point
    in each rectangle touching it)."""
    h, w = label.shape
    rows, cols = [], []
    fx, fy = np.floor(pts[:, 0]), np.floor(pts[:, 1])
    for dx in (0, 1):
        for dy in (0, 1):
            ok = ((dx == 0) | (pts[:, 0] == fx)) & ((dy == 0) | (pts[:, 1] == fy))
            c, r = fx.astype(np.int64) - dx, fy.astype(np.int64) - dy
            ok &= (c >= 0) & (c < w) & (r >= 0) & (r < h)
            i = np.flatnonzero(ok)
            lab = label[r[i], c[i]]
            keep = lab >= 0
            rows.append(lab[keep].astype(np.int64))
            cols.append(i[keep])
    poly, idx = np.concatenate(rows), np.concatenate(cols)
    pairs = np.unique(np.column_stack([poly, idx]), axis=0) if len(poly) else np.zeros((0, 2), np.int64)
    ptr = np.searchsorted(pairs[:, 0], np.arange(n_polygons + 1)).astype(np.int64)
    return ptr, np.ascontiguousarray(pairs[:, 1], dtype=np.int64)


class Polyanya:
    """Exact shortest path lengths over a `RectMesh` of `blocked` (cells as in `_visibility`)."""

    def __init__(self, blocked: np.ndarray, mesh: str = "runs"):
        from ._mesh import RectMesh
        from ._visibility import convex_corners

        self.blocked = np.ascontiguousarray(blocked)
        self.mesh = RectMesh(self.blocked, mesh)
        corners, _ = convex_corners(self.blocked)
        self.n_corners = len(corners)
        self.corners = corners
        self.lattice = np.full((blocked.shape[0] + 1, blocked.shape[1] + 1), -1, np.int32)
        self.lattice[corners[:, 1].astype(np.int64), corners[:, 0].astype(np.int64)] = np.arange(len(corners))
        self.counts = np.zeros((0, 2), np.int64)

    def landmarks(self, near: np.ndarray, k: int, seed: int = 0) -> np.ndarray:
        """k free cell centres of the rectangles holding the points `near` (cells), spread farthest-first."""
        lab = self.mesh.label
        c = np.clip(np.floor(near).astype(np.int64), 0, np.array(lab.shape[::-1]) - 1)
        polys = np.unique(lab[c[:, 1], c[:, 0]])
        polys = polys[polys >= 0]
        if k <= 0 or not len(polys):
            return np.zeros((0, 2))
        r = self.mesh.rects[polys]
        centres = np.column_stack([(r[:, 0] + r[:, 2]) / 2, (r[:, 1] + r[:, 3]) / 2])
        cell = np.floor(centres).astype(np.int64)
        centres = cell + 0.5  # a free cell's centre: inside the rectangle
        out = [int(np.random.default_rng(seed).integers(len(centres)))]
        d = np.hypot(*(centres - centres[out[0]]).T)
        out = [int(d.argmax())]
        d = np.hypot(*(centres - centres[out[0]]).T)
        while len(out) < min(k, len(centres)):
            out.append(int(d.argmax()))
            d = np.minimum(d, np.hypot(*(centres - centres[out[-1]]).T))
        return centres[out]

    def lengths(self, starts: np.ndarray, goals: np.ndarray, landmarks: int = 0) -> np.ndarray:
        """(N,) lengths in cells between (N, 2) starts and goals in cells; inf where either end is
        outside free space or no path joins them. With landmarks > 0, that many searches without a
        goal first give lower bounds for all the pairs' searches."""
        from ._visibility import outside_free_space

        starts = np.ascontiguousarray(starts, np.float64).reshape(-1, 2)
        goals = np.ascontiguousarray(goals, np.float64).reshape(-1, 2)
        bad = outside_free_space(self.blocked, starts) | outside_free_space(self.blocked, goals)
        s, t = starts.copy(), goals.copy()
        s[bad] = t[bad] = -1.0  # outside the grid: no rectangle holds them, so no search
        m = self.mesh
        n = len(s)
        src = self.landmarks(s[~bad], landmarks) if landmarks and (~bad).any() else np.zeros((0, 2))
        if len(src):
            # the corners as points too: a length reached there is exact (the goal's own test)
            pts = np.ascontiguousarray(np.vstack([s, t, self.corners]))
            pt_ptr, pt_idx = _points_by_polygon(m.label, pts, m.n_polygons)
            reached = landmark_floods(m.ptr, m.vx, m.vy, m.nbr, m.twin, m.degree, m.tree, m.rects, m.vs, self.lattice, m.label,
                                      self.n_corners, src, pt_ptr, pt_idx, pts, FLOOD_ROOM)
            ls, lt = np.ascontiguousarray(reached[:, :n].T), np.ascontiguousarray(reached[:, n:2 * n].T)
            lm = np.ascontiguousarray(reached[:, 2 * n:])
            if not self.n_corners:
                lm = np.zeros((len(src), 1))
        else:
            lm, ls, lt = np.zeros((0, max(self.n_corners, 1))), np.zeros((n, 0)), np.zeros((n, 0))
        self.counts = np.zeros((n, 2), np.int64)
        out = pair_lengths(m.ptr, m.vx, m.vy, m.nbr, m.twin, m.degree, m.tree, m.rects, m.vs, self.lattice, m.label, self.n_corners, s, t,
                           lm, lt, ls, 4 * numba.get_num_threads(), NODE_ROOM, self.counts)
        out[bad] = np.inf
        return out
