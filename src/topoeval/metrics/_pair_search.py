"""The pair searches over the visibility graph of `_visibility`: exact any-angle shortest path
lengths between points, by A* over the convex corners.

The searches are A* with, besides the straight line, optional landmark lower bounds
(`landmarks`, the ALT technique): graph distances from a few corners spread over the map bound the
remaining length through the triangle inequality (the evaluation gives none: `world.LANDMARKS`). Its
heap holds each corner at most once (a shorter way lowers the corner's key). It does not go along
an edge after which no edge of the far corner keeps the path taut (`extendable`) unless that corner
may finish at the goal. Each corner's edges are stored in angular order (`_visibility._csr`): coming
in from one of the corner's two free quadrants, a search reads only the edges of the other that keep
the path taut, a tail of that quadrant's edges that a binary search finds (`_taut_range`): all of
them are taut, so there the search tests no tautness edge by edge. Its inner loop reads each edge as
one int32 (the far corner and `extendable`, `_pack_edges`) and, without landmarks, computes the
straight-line bound rather than caching it. Its heap is 8-ary (a third of the levels of a binary
one, the smallest of eight children picked without a branch), which takes equal keys out in another
order than a binary heap would: the lengths do not depend on that order (`_one_pair`), though where
two ways to a corner are equally long up to rounding the one kept may differ, and with it the last
bits of a length.

A search's start and goal scans (a quarter of its time on the large SLAM-like floors, a third to
three quarters on the real maps, whose scans see far down corridors) first cover only the ellipse
round the pair in which a path up to `ELLIPSE` times the straight line bends, and the rest only
when the search gets past that length (`pair_shortest_paths`).

Coordinates are continuous cell coordinates (x = col, y = row), as in `_kernels`.
"""

from __future__ import annotations

import math

import numpy as np
import numba
from numba import njit, prange

from ._kernels import _heap_pop, _heap_push, segment_blocked_fast
from ._visibility import _blocked_side, _in_oct, _scan_into, _tangent, _taut, _visible, scan_within

#: a pair search's heap entries to start with (more when a search needs them)
HEAP_ROOM = 1 << 14
#: a search first scans from its ends only for the corners of paths up to this many times the straight
#: line (`pair_shortest_paths`); 1.2 and 2 measured slower
ELLIPSE = 1.5


# --- landmarks ------------------------------------------------------------------------------------
@njit(cache=True)
def graph_distances(indptr, indices, weights, source):
    """Dijkstra on the visibility graph from one corner, ignoring tautness: (C,) lengths, inf
    where unreachable."""
    n = indptr.shape[0] - 1
    dist = np.full(n, np.inf)
    dist[source] = 0.0
    hk = np.empty(indices.shape[0] + 1, dtype=np.float64)
    hv = np.empty(indices.shape[0] + 1, dtype=np.int64)
    size = _heap_push(hk, hv, 0, 0.0, source)
    while size > 0:
        d, c, size = _heap_pop(hk, hv, size)
        if d > dist[c]:
            continue
        for e in range(indptr[c], indptr[c + 1]):
            nb = indices[e]
            nd = d + weights[e]
            if nd < dist[nb]:
                dist[nb] = nd
                size = _heap_push(hk, hv, size, nd, nb)
    return dist


def landmarks(indptr: np.ndarray, indices: np.ndarray, weights: np.ndarray, k: int) -> np.ndarray:
    """(C, k) graph distances from k landmark corners spread farthest-first over the graph (a
    corner unreachable from every landmark so far counts as farthest), for `pair_shortest_paths`'
    lower bounds. Deterministic: the first landmark is the corner farthest from corner 0."""
    n = len(indptr) - 1
    out = np.full((n, k), np.inf)
    if n == 0 or k == 0:
        return out
    far = graph_distances(indptr, indices, weights, 0)
    for col in range(k):
        src = int(np.argmax(np.where(np.isfinite(far), far, np.inf)))
        out[:, col] = graph_distances(indptr, indices, weights, src)
        far = out[:, col] if col == 0 else np.minimum(far, out[:, col])
        if not far.max() > 0:  # every corner is a landmark already
            out[:, col + 1:] = out[:, col:col + 1]
            break
    return out


@njit(cache=True, inline="always")
def _bound(lm, dg, hc, c, gx, gy, cx, cy):
    """Lower bound on the remaining length from corner c to the goal: the straight line, and for
    each landmark L, D(L, goal) - d(L, c) (triangle inequality on graph distances). Cached in hc."""
    if lm.shape[1] == 0:  # the straight line alone: cheaper than a cache read at random
        return math.sqrt((gx - cx) ** 2 + (gy - cy) ** 2)
    h = hc[c]
    if h >= 0.0:
        return h
    h = math.sqrt((gx - cx) ** 2 + (gy - cy) ** 2)
    for j in range(lm.shape[1]):
        d = lm[c, j]
        if d < np.inf:
            b = dg[j] - d
            if b > h:
                h = b
    hc[c] = h
    return h


@njit(cache=True)
def _specials(lattice, corners, quad, narrow, wide, px, py):
    """Corners whose two free cells beside the blocked one (closed) hold point p and that keep
    fewer octants in `narrow` than in `wide`: there a path from p may bend off the graph's edges."""
    out = np.empty(9, np.int64)
    n = 0
    if not (0.0 <= px <= lattice.shape[1] - 1 and 0.0 <= py <= lattice.shape[0] - 1):
        return out[:0]
    for j in range(int(math.ceil(py - 1.0)), int(math.floor(py + 1.0)) + 1):
        for i in range(int(math.ceil(px - 1.0)), int(math.floor(px + 1.0)) + 1):
            if not (0 <= j < lattice.shape[0] and 0 <= i < lattice.shape[1]):
                continue
            c = lattice[j, i]
            if c < 0 or (wide[c] & ~narrow[c]) == 0:
                continue
            sx, sy = _blocked_side(quad[c])
            # F2 spans towards (sx, -sy) from the corner, F1 towards (-sx, sy)
            in2 = (px - i) * sx >= 0.0 and (py - j) * sy <= 0.0
            in1 = (px - i) * sx <= 0.0 and (py - j) * sy >= 0.0
            if in1 or in2:
                out[n] = c
                n += 1
    return out[:n]


@njit(cache=True)
def _off_graph(blocked, clear, idx, corners, quad, narrow, wide, x, ex, ey, stamp, tag, cands, sure):
    """The corners c that a path from point e, bending at corner x (e in x's cells F), reaches
    along segments the graph leaves out: in x's wide but not narrow octants, c's wide ones, free
    and taut at x. Returns (ids, |x - c|)."""
    cx, cy = corners[x, 0], corners[x, 1]
    nc = _scan_into(idx, cx, cy, wide[x] & ~narrow[x], stamp, tag, False, cands, sure, wide, 1)
    ids = np.empty(nc, np.int64)
    lens = np.empty(nc)
    k = 0
    for j in range(nc):
        c = cands[j]
        dx = corners[c, 0] - cx
        dy = corners[c, 1] - cy
        if c == x or not _in_oct(wide[c], -dx, -dy) or not _taut(quad[x], cx - ex, cy - ey, dx, dy):
            continue
        if _visible(blocked, clear, cx, cy, corners[c, 0], corners[c, 1], sure[j]):
            ids[k] = c
            lens[k] = math.sqrt(dx * dx + dy * dy)
            k += 1
    return ids[:k], lens[:k]


def pair_shortest_paths(blocked, clear, idx, corners, quad, narrow, wide, lattice, indptr, indices, weights, ext,
                        split, lm, starts, goals, chunks, room, ellipse=ELLIPSE):
    """Exact any-angle shortest path length for each (start, goal) pair (cell units; inf if none).

    A* on the visibility graph (CSR: indptr, indices, weights) of the convex corners, going on
    from a corner only along edges that keep the path taut there (`_taut`), and along an edge that
    cannot go on taut at its far end (`ext` False, `extendable`) only to a corner that may finish at
    the goal (the goal's scan lists it, or a c-x-g way starts there). The start is joined
    lazily to the corners its scan lists, in increasing order of |s-c| + h(c), and only while that
    is below the best path found; whether a corner sees the goal is tested when the corner is
    settled, and only for corners the goal's scan lists.

    Without landmarks, both scans first list only the corners of the ellipse |s - c| + |c - g| <=
    `ellipse` times |s - g| (where a path that long can bend), as far as it reaches in each scan's
    four cones, and the search runs on them until its next corner lies outside the ellipse with no
    path that short found; then it scans in full (`_widen`) and goes on. Up to then it settles only
    corners inside the ellipse, whose goal test the short scan made complete, and it keeps every
    edge to a corner outside, since whether that corner sees the goal is not known yet: the search
    settles the same corners at the same distances as one with full scans (inf: scans in full
    from the start).

    The graph holds the edges in `narrow` octants at both ends (`bend_octants`); a bend at a corner
    x next to the start or goal (`_specials`) may also use x's `wide` octants: the start is joined
    to what x sees there through x (s-x-c, as one more start segment), and a corner c that a goal
    corner x sees there may finish through x (c-x-g), as the goal's own corners do.

    h is the larger of the straight line to the goal and the landmark bounds D(L, g) - d(L, c),
    where lm (C, K) holds the graph distances d(L, .) from K landmarks and D(L, g) is the least
    d(L, c) + (length from c to g) over the ways the search may finish: the corners the goal's
    scan lists that are tangent towards it, and the c-x-g ways. Both bounds are consistent along
    graph edges and these last steps, so the first time a corner is settled its distance is final,
    and the search is exact.

    Each pair is independent: the pairs are dealt round a few chunks (a few per thread, for
    balance), and the chunks round one group per thread run in parallel (numba's threads), each
    group with its own scratch arrays (allocating them per chunk cost a few percent of the time) that
    a pair leaves as it found them (it resets only the entries it touched); each result is written at
    its pair's index, so the lengths do not depend on the number of threads or of `chunks`. Each
    group's heap starts with `room` entries; a search that fills it is run again with four times
    more.
    """
    chunks = max(1, min(len(starts), chunks))
    groups = max(1, min(chunks, numba.get_num_threads()))  # (read here: in compiled code it stops caching)
    return _pair_searches(blocked, clear, idx, corners, quad, narrow, wide, lattice, indptr,
                          _pack_edges(indices, ext, len(corners)), weights, split, lm, starts, goals, chunks, groups,
                          room, float(ellipse))


@njit(cache=True, parallel=True)
def _pair_searches(blocked, clear, idx, corners, quad, narrow, wide, lattice, indptr, nbrs, weights, split, lm, starts,
                   goals, chunks, groups, room, ellipse):
    """`pair_shortest_paths` with the edges packed (`_pack_edges`), in `groups` parallel groups."""
    n = corners.shape[0]
    m = starts.shape[0]
    out = np.full(m, np.inf)
    for grp in prange(groups):
        # scratch: stamp, stamp2 (tags), dist, pred, done, hc, gfirst, touched, each pair leaves them
        # clean; what the start's, the goal's and the off-graph scans list
        ws = (np.zeros(n, np.int64), np.zeros(n, np.int64), np.full(n, np.inf), np.full(n, -1, np.int64),
              np.zeros(n, np.bool_), np.full(n, -1.0), np.full(n, -1, np.int64), np.empty(n, np.int64),
              np.empty(n, np.int64), np.empty(n, np.bool_), np.empty(n, np.int64), np.empty(n, np.bool_),
              np.empty(n, np.int64), np.empty(n, np.bool_), np.full(n, -1, np.int32))
        hk = np.empty(max(room, 1), np.float64)
        hv = np.empty(max(room, 1), np.int32)
        q = 0
        for t in range(grp, chunks, groups):
            for i in range(t, m, chunks):
                while True:  # a pair whose heap runs out of room is searched again with more
                    q += 1
                    d = _one_pair(blocked, clear, idx, corners, quad, narrow, wide, lattice, indptr, nbrs, weights,
                                  split, lm, starts[i, 0], starts[i, 1], goals[i, 0], goals[i, 1], q, ws, hk, hv,
                                  ellipse)
                    if d >= 0.0:
                        break
                    hk = np.empty(4 * hk.shape[0], np.float64)
                    hv = np.empty(4 * hv.shape[0], np.int32)
                out[i] = d
    return out


@njit(cache=True, inline="always")
def _one_pair(blocked, clear, idx, corners, quad, narrow, wide, lattice, indptr, nbrs, weights, split, lm,
              sx, sy, gx, gy, q, ws, hk, hv, ellipse):
    """`pair_shortest_paths` for one pair, the q-th search (from 1) of its group, with the group's
    scratch ws and heap (hk, hv). Returns the length, or -1 when the heap ran out of room.

    Scan tags are unique to the search (8 q + 1.. in stamp, 32 q + 1.. in stamp2), so stamps need
    no reset; dist, pred, done, hc and pos (each corner's place in the heap, which holds a corner
    at most once) are reset for the corners the search touched: with landmarks those whose bound it
    cached (every corner it gave a distance among them), without, those it gave a distance (it
    caches no bound then); gfirst for its goal ways. No array is reassigned here (that
    cost reference counting in the inner loop: twice as slow), and it is inlined into the group's
    loop, where the scratch arrays are allocated (as a call it ran 5-10% slower).

    The length found does not depend on the order in which the heap takes out equal keys. With a
    consistent bound A* settles each corner at its least distance whatever that order; what else
    could depend on it is pred, the way into a corner that its tautness tests read, since the first
    of equally long ways is kept (`nd < dist[nb]`). Take a shortest path s, c1, .., ck, g, taut at
    every bend. Say c1..ci are settled at their distances along it and the kept ways into them,
    followed back, make paths of those lengths (true for c1, whose way in is s or a way round one
    corner next to s). Then the kept path to ci followed by ci+1, .., g has the shortest length too,
    so it is taut at ci (a bend that is not can be cut short, `_taut`), the search goes on along
    ci-ci+1, and ci+1 gets its distance along the shortest path by a kept way that is again a path
    of that length; so on up to ck, from where the goal is tested the same way. Whichever of two
    equally long predecessors is kept, then, loses no shorter path. (Where rounding makes two
    lengths that differ equal, which is kept is as arbitrary in a binary heap's order as in this
    one.)"""
    stamp, stamp2, dist, pred, done, hc, gfirst, touched, bs, bss, bg, bgs, bx, bxs, pos = ws
    n = corners.shape[0]
    nl = lm.shape[1]
    if not segment_blocked_fast(blocked, clear, sx, sy, gx, gy):
        return math.sqrt((gx - sx) ** 2 + (gy - sy) ** 2)
    if n == 0:
        return np.inf
    tag = 8 * q
    # First only the corners of the ellipse |s - c| + |c - g| <= bound, where a path up to bound long
    # bends: the scans see far down corridors, and most of their cost is there. The rest is scanned
    # only if the search gets past bound (`_widen`). Not with landmarks, whose goal distances need
    # every corner that sees the goal.
    d_sg = math.sqrt((gx - sx) ** 2 + (gy - sy) ** 2)
    bound = ellipse * d_sg if nl == 0 else np.inf
    ux, uy = ((gx - sx) / d_sg, (gy - sy) / d_sg) if d_sg > 0.0 else (0.0, 0.0)
    n_s = scan_within(idx, sx, sy, stamp, tag + 1, bs, bss, _reach(d_sg, bound, ux), _reach(d_sg, bound, -ux),
                      _reach(d_sg, bound, uy), _reach(d_sg, bound, -uy), 0)
    n_g = scan_within(idx, gx, gy, stamp, tag + 3, bg, bgs, _reach(d_sg, bound, -ux), _reach(d_sg, bound, ux),
                      _reach(d_sg, bound, -uy), _reach(d_sg, bound, uy), 0)
    if bound == np.inf and (n_s == 0 or n_g == 0):  # (inside the ellipse, `_widen` looks further)
        return np.inf
    # tag + 5 marks the goal's candidates, tag + 6 those its scan is sure about
    dg = np.full(nl, np.inf)
    for j in range(n_g):
        c = bg[j]
        stamp[c] = tag + 6 if bgs[j] else tag + 5
        cx, cy = corners[c, 0], corners[c, 1]
        if _tangent(quad[c], gx - cx, gy - cy):
            r = math.sqrt((gx - cx) ** 2 + (gy - cy) ** 2)
            for k in range(nl):
                if lm[c, k] + r < dg[k]:
                    dg[k] = lm[c, k] + r
    # the ways off the graph next to the start and the goal
    sp_s = _specials(lattice, corners, quad, narrow, wide, sx, sy)
    sp_g = _specials(lattice, corners, quad, narrow, wide, gx, gy)
    via_s = np.empty(0, np.int64)  # start joins: corner, through x, length
    via_sx = np.empty(0, np.int64)
    via_sd = np.empty(0)
    gnext = np.empty(0, np.int64)  # goal ways c-x-g, sorted by c
    gvia = np.empty(0, np.int64)
    glen = np.empty(0)
    if sp_s.shape[0] or sp_g.shape[0]:
        for j in range(sp_s.shape[0]):
            x = sp_s[j]
            if segment_blocked_fast(blocked, clear, sx, sy, corners[x, 0], corners[x, 1]):
                continue
            ids, lens = _off_graph(blocked, clear, idx, corners, quad, narrow, wide, x, sx, sy, stamp2,
                                   32 * q + j + 1, bx, bxs)
            d0 = math.sqrt((sx - corners[x, 0]) ** 2 + (sy - corners[x, 1]) ** 2)
            via_s = np.concatenate((via_s, ids))
            via_sx = np.concatenate((via_sx, np.full(ids.shape[0], x, np.int64)))
            via_sd = np.concatenate((via_sd, d0 + lens))
        for j in range(sp_g.shape[0]):
            x = sp_g[j]
            if segment_blocked_fast(blocked, clear, gx, gy, corners[x, 0], corners[x, 1]):
                continue
            ids, lens = _off_graph(blocked, clear, idx, corners, quad, narrow, wide, x, gx, gy, stamp2,
                                   32 * q + sp_s.shape[0] + j + 1, bx, bxs)
            d0 = math.sqrt((gx - corners[x, 0]) ** 2 + (gy - corners[x, 1]) ** 2)
            gnext = np.concatenate((gnext, ids))
            gvia = np.concatenate((gvia, np.full(ids.shape[0], x, np.int64)))
            glen = np.concatenate((glen, d0 + lens))
        order = np.argsort(gnext)
        gnext, gvia, glen = gnext[order], gvia[order], glen[order]
        for j in range(gnext.shape[0] - 1, -1, -1):
            gfirst[gnext[j]] = j
            for k in range(nl):
                if lm[gnext[j], k] + glen[j] < dg[k]:
                    dg[k] = lm[gnext[j], k] + glen[j]
    ng = gnext.shape[0]
    nt = 0  # corners touched (each at most once)
    # the ways to join the start by: its scan's corners (jp -1), then the ways through a corner x
    # next to it (jp x); with room for as many more as there are corners, for `_widen`
    ns = n_s + via_s.shape[0]
    cap = ns + (n if bound < np.inf else 0)
    js = np.empty(cap, np.int64)
    jp = np.empty(cap, np.int64)
    jsure = np.zeros(cap, np.bool_)
    for j in range(ns):  # (a loop: numba's parallel array analysis misjudges these slices' sizes)
        if j < n_s:
            js[j], jp[j], jsure[j] = bs[j], -1, bss[j]
        else:
            js[j], jp[j] = via_s[j - n_s], via_sx[j - n_s]
    ds = np.empty(cap)
    fs = np.empty(cap)
    for j in range(ns):
        c = js[j]
        cx, cy = corners[c, 0], corners[c, 1]
        ds[j] = math.sqrt((sx - cx) ** 2 + (sy - cy) ** 2) if j < n_s else via_sd[j - n_s]
        if nl and hc[c] < 0.0:  # touched by this search (as is every corner it gives a distance)
            touched[nt] = c
            nt += 1
        fs[j] = ds[j] + _bound(lm, dg, hc, c, gx, gy, cx, cy)
    order = np.empty(cap, np.int64)
    order[:ns] = np.argsort(fs[:ns])
    nxt = 0  # next start candidate in `order`
    size = 0
    best = np.inf
    room = hk.shape[0]
    while best >= 0.0:
        top = hk[0] if size > 0 else np.inf
        # join the start to candidates that could come before the heap's top
        while nxt < ns:
            j = order[nxt]
            c = js[j]
            f = fs[j]
            if f > top or f >= best:
                break
            nxt += 1
            if f == np.inf or ds[j] >= dist[c]:
                continue
            if jp[j] >= 0 or (_tangent(quad[c], sx - corners[c, 0], sy - corners[c, 1]) and
                              _visible(blocked, clear, sx, sy, corners[c, 0], corners[c, 1], jsure[j])):
                if not nl and dist[c] == np.inf:  # without landmarks, touched once given a distance
                    touched[nt] = c
                    nt += 1
                dist[c] = ds[j]
                pred[c] = jp[j]
                if size == room:
                    best = -1.0
                    break
                size = _heap_set(hk, hv, pos, size, f, c)
                top = hk[0]
        if best < 0.0:
            break
        if bound < best and (size == 0 or hk[0] > bound) and (nxt == ns or fs[order[nxt]] > bound):
            # no path up to bound and nothing left inside it (the heap's top, joined or not, is
            # beyond): the rest of what the ends see, before a corner outside is settled
            ns = _widen(idx, corners, lm, dg, hc, sx, sy, gx, gy, stamp, tag, bs, bss, bg, bgs, js, jp, jsure,
                        ds, fs, order, nxt, ns)
            bound = np.inf
            continue
        if size == 0:
            break
        f, c, size = _heap_take(hk, hv, pos, size)
        if f >= best:
            break
        if done[c]:
            continue
        done[c] = True
        dc = dist[c]
        cx, cy = corners[c, 0], corners[c, 1]
        p = pred[c]
        ix = cx - (sx if p < 0 else corners[p, 0])
        iy = cy - (sy if p < 0 else corners[p, 1])
        qc = quad[c]
        if stamp[c] >= tag + 5:
            hg = math.sqrt((gx - cx) ** 2 + (gy - cy) ** 2)
            if dc + hg < best and _tangent(qc, gx - cx, gy - cy) and _taut(qc, ix, iy, gx - cx, gy - cy):
                if _visible(blocked, clear, gx, gy, cx, cy, stamp[c] == tag + 6):
                    best = dc + hg
        if ng and gfirst[c] >= 0:
            j = gfirst[c]
            while j < ng and gnext[j] == c:
                x = gvia[j]
                if dc + glen[j] < best and _taut(qc, ix, iy, corners[x, 0] - cx, corners[x, 1] - cy):
                    best = dc + glen[j]
                j += 1
        if size + indptr[c + 1] - indptr[c] > room:
            best = -1.0
            break
        e0, e1 = indptr[c], indptr[c + 1]
        if p >= 0:  # the way on lies in the other quadrant than p, where the taut edges come last
            e0, e1 = _taut_range(corners, quad, nbrs, split, c, p, e0, e1)
        for e in range(e0, e1):
            nb = nbrs[e] >> 1
            if done[nb]:
                continue
            nd = dc + weights[e]
            ox = corners[nb, 0] - cx
            oy = corners[nb, 1] - cy
            if not nbrs[e] & 1 and stamp[nb] < tag + 5 and (ng == 0 or gfirst[nb] < 0) and (
                    bound == np.inf or nd + math.sqrt((gx - cx - ox) ** 2 + (gy - cy - oy) ** 2) <= bound):
                continue  # a dead end there, unless to finish at the goal (not known yet outside the ellipse)
            if nd < dist[nb] and (p >= 0 or _taut(qc, ix, iy, ox, oy)):  # (the taut range is all taut)
                if nl and hc[nb] < 0.0:
                    touched[nt] = nb
                    nt += 1
                h = _bound(lm, dg, hc, nb, gx, gy, cx + ox, cy + oy)
                if nd + h < best:  # (best only falls, so a way no shorter than it never matters)
                    if not nl and dist[nb] == np.inf:
                        touched[nt] = nb
                        nt += 1
                    dist[nb] = nd
                    pred[nb] = c
                    size = _heap_set(hk, hv, pos, size, nd + h, nb)
    for j in range(nt):  # leave the scratch as it was found
        c = touched[j]
        dist[c] = np.inf
        pred[c] = -1
        done[c] = False
        hc[c] = -1.0
        pos[c] = -1
    for j in range(ng):
        gfirst[gnext[j]] = -1
    return best


@njit(cache=True)
def _widen(idx, corners, lm, dg, hc, sx, sy, gx, gy, stamp, tag, bs, bss, bg, bgs, js, jp, jsure, ds, fs, order,
           nxt, ns):
    """`_one_pair`'s start and goal scans in full, once its search found no path up to its bound
    and has nothing left inside it. Every corner the start sees joins the ways to join it by not yet
    tried (order[nxt:], by their bound; one it listed before comes twice, and the second is no
    shorter); every corner the goal sees is marked. Returns the new count of ways."""
    m = scan_within(idx, sx, sy, stamp, tag + 2, bs, bss, np.inf, np.inf, np.inf, np.inf, 0)
    k = ns
    for j in range(m):
        c = bs[j]
        cx, cy = corners[c, 0], corners[c, 1]
        js[k] = c
        jp[k] = -1
        jsure[k] = bss[j]
        ds[k] = math.sqrt((sx - cx) ** 2 + (sy - cy) ** 2)
        fs[k] = ds[k] + _bound(lm, dg, hc, c, gx, gy, cx, cy)
        k += 1
    rest = np.concatenate((order[nxt:ns], np.arange(ns, k)))
    order[nxt:k] = rest[np.argsort(fs[rest])]
    m = scan_within(idx, gx, gy, stamp, tag + 4, bg, bgs, np.inf, np.inf, np.inf, np.inf, 0)
    for j in range(m):  # (after the start's scan, which restamps what it lists)
        stamp[bg[j]] = tag + 6 if bgs[j] else tag + 5
    return k


@njit(cache=True, inline="always")
def _reach(d, bound, u):
    """How far the ellipse of foci s and g (d apart) and major axis bound extends from s along a
    direction whose cosine with g - s is u (its support function), plus a cell against rounding."""
    if bound == np.inf:
        return np.inf
    a2 = 0.25 * bound * bound
    return 0.5 * d * u + math.sqrt(a2 * u * u + (a2 - 0.25 * d * d) * (1.0 - u * u)) + 1.0


@njit(cache=True)
def _pack_edges(indices, ext, n):
    """The CSR edges among n corners as one int32 each, far corner times 2 plus `ext`: the searches
    read a quarter of the bytes along each row they go through, which mostly come from main memory."""
    if n >= 1 << 30:
        raise ValueError("too many corners for int32 edges")
    out = np.empty(indices.shape[0], np.int32)
    for e in range(indices.shape[0]):
        out[e] = np.int32(indices[e]) * np.int32(2) + np.int32(ext[e])
    return out


# --- the pair searches' heap: 8-ary, each corner in it at most once, at pos[corner] (-1 when not in
# it), so that a shorter way to a corner lowers its key instead of adding an entry that must be popped
# too. Eight children a node: a third of a binary heap's levels (fewer moves, each of which writes the
# moved corner's pos at random), the eight keys a step compares in one or two cache lines, and the
# key decreases, as many as the inserts, climb fewer levels; which of equal keys comes out first
# differs from a binary heap, which the searches do not depend on (see `_one_pair`). Positions and
# corners are int32 (halves the bytes written at random). 4-ary measured about half the gain.
@njit(cache=True, inline="always")
def _heap_set(hk, hv, pos, size, key, val):
    """Put val in the heap with `key`, or lower its key to `key` if it is there. Returns the size."""
    i = pos[val]
    if i < 0:
        i = size
        size += 1
    while i > 0:
        p = (i - 1) >> 3
        if hk[p] <= key:
            break
        hk[i] = hk[p]
        hv[i] = hv[p]
        pos[hv[i]] = i
        i = p
    hk[i] = key
    hv[i] = val
    pos[val] = i
    return size


@njit(cache=True, inline="always")
def _heap_take(hk, hv, pos, size):
    """Remove the smallest key: returns (key, val, size)."""
    key = hk[0]
    val = hv[0]
    pos[val] = -1
    size -= 1
    if size > 0:
        k = hk[size]
        v = hv[size]
        i = 0
        while True:
            l = 8 * i + 1
            if l + 7 < size:  # eight children: the smallest by a tournament, without a branch
                m = l + (hk[l + 1] < hk[l])
                m2 = l + 2 + (hk[l + 3] < hk[l + 2])
                m3 = l + 4 + (hk[l + 5] < hk[l + 4])
                m4 = l + 6 + (hk[l + 7] < hk[l + 6])
                if hk[m2] < hk[m]:
                    m = m2
                if hk[m4] < hk[m3]:
                    m3 = m4
                if hk[m3] < hk[m]:
                    m = m3
            elif l < size:  # the last node with children has fewer
                m = l
                for j in range(l + 1, size):
                    if hk[j] < hk[m]:
                        m = j
            else:
                break
            if k <= hk[m]:
                break
            hk[i] = hk[m]
            hv[i] = hv[m]
            pos[hv[i]] = i
            i = m
        hk[i] = k
        hv[i] = v
        pos[v] = i
    return key, val, size


@njit(cache=True, inline="always")
def _side(quad, dx, dy):
    """Which of a corner's two free quadrants holds direction (dx, dy) (`extendable`'s frame: 0 for
    (+, -), 1 for (-, +), with its blocked cell towards (-1, -1); the axes split between them)."""
    qx, qy = _blocked_side(quad)
    return 0 if -qx * dx >= 0.0 and -qy * dy <= 0.0 else 1


@njit(cache=True, inline="always")
def _taut_range(corners, quad, nbrs, split, c, p, e0, e1):
    """The edges e0..e1 of corner c (rows of `_csr`, nbrs from `_pack_edges`) that a path coming
    from corner p may go on along taut: the other quadrant than p's, from its first edge that `_taut`
    accepts (it holds for every edge from there on)."""
    cx, cy = corners[c, 0], corners[c, 1]
    ix, iy = cx - corners[p, 0], cy - corners[p, 1]
    if _side(quad[c], -ix, -iy) == 0:
        e0 = split[c]
    else:
        e1 = split[c]
    hi = e1
    while e0 < hi:  # the first taut edge: `_taut` fails before it and holds from it on
        mid = (e0 + hi) >> 1
        b = nbrs[mid] >> 1
        if _taut(quad[c], ix, iy, corners[b, 0] - cx, corners[b, 1] - cy):
            hi = mid
        else:
            e0 = mid + 1
    return e0, e1
