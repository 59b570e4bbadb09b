"""Deliberately simple, slow reference implementations of the metrics, for cross-checks.

Exact rational geometry (fractions.Fraction) and brute force everywhere; no code shared with
topoeval.metrics beyond the data types.
"""

from __future__ import annotations

import heapq
import math
from fractions import Fraction as F
from itertools import combinations

import networkx as nx
import numpy as np


def _blk(blocked, r, c):
    h, w = blocked.shape
    return not (0 <= r < h and 0 <= c < w) or bool(blocked[r, c])


def _open_interval(a, d, lo, hi):
    """Parameters t (as an open interval (l, u), maybe empty) where lo < a + t d < hi."""
    if d == 0:
        return (F(-10**9), F(10**9)) if lo < a < hi else None
    t1, t2 = (lo - a) / d, (hi - a) / d
    return (min(t1, t2), max(t1, t2))


def _hits_open_box(ax, ay, dx, dy, x0, y0, x1, y1):
    ix = _open_interval(ax, dx, x0, x1)
    iy = _open_interval(ay, dy, y0, y1)
    if ix is None or iy is None:
        return False
    lo, hi = max(ix[0], iy[0]), min(ix[1], iy[1])
    return lo < hi and lo < 1 and hi > 0


def _on_segment(ax, ay, bx, by, px, py):
    cross = (bx - ax) * (py - ay) - (by - ay) * (px - ax)
    if cross != 0:
        return False
    return min(ax, bx) <= px <= max(ax, bx) and min(ay, by) <= py <= max(ay, by)


def _hits_open_unit_edge(ax, ay, bx, by, px, py, horizontal):
    """Does the closed segment a-b meet the open unit edge from lattice point p (+x or +y)?"""
    qx, qy = (px + 1, py) if horizontal else (px, py + 1)
    dx, dy = bx - ax, by - ay
    ex, ey = qx - px, qy - py
    den = dx * ey - dy * ex
    if den == 0:  # parallel (or a point): the segment must lie on the edge's line
        if horizontal and not (ay == py == by) or not horizontal and not (ax == px == bx):
            return False
        if horizontal:
            lo, hi = max(min(ax, bx), px), min(max(ax, bx), qx)
        else:
            lo, hi = max(min(ay, by), py), min(max(ay, by), qy)
        if lo < hi:
            return True
        return lo == hi and (px < lo < qx if horizontal else py < lo < qy)
    t = ((px - ax) * ey - (py - ay) * ex) / den
    s = ((px - ax) * dy - (py - ay) * dx) / den
    return 0 <= t <= 1 and 0 < s < 1


def _on_lattice(v) -> F:
    """A coordinate as an exact fraction; within 1e-9 cells of a grid line it lies on it (the
    metrics' stated convention, docs/metrics.md: rounding noise must not open a pinch)."""
    k = round(v)
    return F(k) if abs(v - k) < 1e-9 else F(v)


def segment_blocked(blocked, a, b):
    """Does segment a-b (cell units) leave free space? Exact, by checking every nearby cell,
    lattice point and unit edge."""
    ax, ay, bx, by = (_on_lattice(v) for v in (a[0], a[1], b[0], b[1]))
    dx, dy = bx - ax, by - ay
    c0, c1 = math.floor(min(ax, bx)) - 1, math.floor(max(ax, bx)) + 1
    r0, r1 = math.floor(min(ay, by)) - 1, math.floor(max(ay, by)) + 1
    for r in range(r0, r1 + 1):
        for c in range(c0, c1 + 1):
            if _blk(blocked, r, c) and _hits_open_box(ax, ay, dx, dy, c, r, c + 1, r + 1):
                return True
            # the segment as a point set may touch the box only at a degenerate point: handled below
    for j in range(r0, r1 + 2):
        for i in range(c0, c1 + 2):
            sw, se, nw, ne = _blk(blocked, j - 1, i - 1), _blk(blocked, j - 1, i), _blk(blocked, j, i - 1), _blk(blocked, j, i)
            if ((sw and ne) or (nw and se)) and _on_segment(ax, ay, bx, by, i, j):
                return True
            # vertical edge from (i, j) to (i, j+1) separates cells (j, i-1) and (j, i)
            if _blk(blocked, j, i - 1) and _blk(blocked, j, i) and _hits_open_unit_edge(ax, ay, bx, by, i, j, False):
                return True
            # horizontal edge from (i, j) to (i+1, j) separates cells (j-1, i) and (j, i)
            if _blk(blocked, j - 1, i) and _blk(blocked, j, i) and _hits_open_unit_edge(ax, ay, bx, by, i, j, True):
                return True
    return False


def shortest_path(blocked, s, g):
    """Exact any-angle shortest free path length (cells): Dijkstra on the visibility graph of every
    lattice point of the grid plus s and g."""
    h, w = blocked.shape
    pts = [tuple(s), tuple(g)] + [(i, j) for j in range(h + 1) for i in range(w + 1)]
    n = len(pts)
    adj = {i: [] for i in range(n)}
    for i, j in combinations(range(n), 2):
        if not segment_blocked(blocked, pts[i], pts[j]):
            d = math.dist(pts[i], pts[j])
            adj[i].append((j, d))
            adj[j].append((i, d))
    dist = {0: 0.0}
    heap = [(0.0, 0)]
    while heap:
        d, u = heapq.heappop(heap)
        if u == 1:
            return d
        if d > dist.get(u, math.inf):
            continue
        for v, w_ in adj[u]:
            if d + w_ < dist.get(v, math.inf):
                dist[v] = d + w_
                heapq.heappush(heap, (d + w_, v))
    return math.inf


def grid8_length(blocked, s_cell, g_cell):
    """8-connected grid path between cell centres (no corner cutting), in cells: an upper bound."""
    h, w = blocked.shape
    dist = {s_cell: 0.0}
    heap = [(0.0, s_cell)]
    while heap:
        d, (r, c) = heapq.heappop(heap)
        if (r, c) == g_cell:
            return d
        if d > dist[(r, c)]:
            continue
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                if dr == dc == 0:
                    continue
                nr, nc = r + dr, c + dc
                if _blk(blocked, nr, nc):
                    continue
                if dr and dc and (_blk(blocked, r + dr, c) or _blk(blocked, r, c + dc)):
                    continue
                nd = d + math.hypot(dr, dc)
                if nd < dist.get((nr, nc), math.inf):
                    dist[(nr, nc)] = nd
                    heapq.heappush(heap, (nd, (nr, nc)))
    return math.inf


def components(n, edges, min_size=4):
    g = nx.Graph()
    g.add_nodes_from(range(n))
    g.add_edges_from(map(tuple, edges))
    sizes = sorted((len(c) for c in nx.connected_components(g)), reverse=True)
    return sum(1 for s in sizes if s >= min_size), g


def main_component(n, edges):
    _, g = components(n, edges)
    if n == 0:
        return set()
    comps = sorted(nx.connected_components(g), key=lambda c: (-len(c), min(c)))
    return comps[0]


def regions4(blocked):
    """4-connected free regions as a label array (0 blocked)."""
    h, w = blocked.shape
    lab = np.zeros((h, w), int)
    k = 0
    for r in range(h):
        for c in range(w):
            if blocked[r, c] or lab[r, c]:
                continue
            k += 1
            stack = [(r, c)]
            lab[r, c] = k
            while stack:
                y, x = stack.pop()
                for ny, nx_ in ((y + 1, x), (y - 1, x), (y, x + 1), (y, x - 1)):
                    if 0 <= ny < h and 0 <= nx_ < w and not blocked[ny, nx_] and not lab[ny, nx_]:
                        lab[ny, nx_] = k
                        stack.append((ny, nx_))
    return lab


def coverage(blocked, region_mask, viewpoints, radius):
    """Fraction of region cells whose centre is visible from a viewpoint within radius (cells)."""
    total = int(region_mask.sum())
    if total == 0:
        return 0.0
    covered = 0
    for r, c in zip(*np.nonzero(region_mask)):
        centre = (c + 0.5, r + 0.5)
        for p in viewpoints:
            if math.dist(p, centre) <= radius and not segment_blocked(blocked, p, centre):
                covered += 1
                break
    return covered / total


def consistency(gt, est, delta):
    vals = []
    for i in range(len(gt)):
        for j in range(i + 1, len(gt)):
            d = math.dist(gt[i], gt[j])
            if d < delta:
                de = math.dist(est[i], est[j])
                vals.append(1.0 if de == 0 else min(d, de) / de)
    return (sum(vals) / len(vals) if vals else 1.0), len(vals)


def navigation(blocked, positions, edges, starts, goals, gt_lengths):
    """(success, spl) means: nearest vertices, networkx shortest path, every edge free."""
    g = nx.Graph()
    g.add_nodes_from(range(len(positions)))
    for u, v in edges:
        g.add_edge(int(u), int(v), weight=math.dist(positions[u], positions[v]))
    succ, spl = [], []
    for s, goal, L in zip(starts, goals, gt_lengths):
        u = min(range(len(positions)), key=lambda i: math.dist(positions[i], s))
        v = min(range(len(positions)), key=lambda i: math.dist(positions[i], goal))
        try:
            path = nx.dijkstra_path(g, u, v)
        except nx.NetworkXNoPath:
            succ.append(0.0)
            spl.append(0.0)
            continue
        free = all(not segment_blocked(blocked, positions[a], positions[b]) for a, b in zip(path, path[1:]))
        length = sum(math.dist(positions[a], positions[b]) for a, b in zip(path, path[1:]))
        total = math.dist(s, positions[u]) + length + math.dist(positions[v], goal)
        succ.append(1.0 if free else 0.0)
        spl.append(L / max(L, total) if free else 0.0)
    return float(np.mean(succ)), float(np.mean(spl))
