"""The `localgrid` mapper's graph: its locations, free-space vertices seen from them, and the edges
whose straight segment both ends' grids show clear.

An edge needs its two ends within `edge_length`, joined by a short chain of pose-graph
constraints (so that their relative pose is trustworthy), and a segment that keeps the robot's
clearance from every occupied cell in both ends' grids, over cells one of them saw free. Where
free space lies farther than `satellite_spacing` from every vertex (a room's far corner, the far
side of a table), a vertex is placed there, owned by the location whose grid saw it: it shares
that location's anchor time and pose, and joins it and nearby locations by the same test. Where
free space's nearest vertex is out of sight (behind a wall or a corner), vertices are added until
it sees one (`sight_vertices`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numba
import numpy as np

from ...graph import TopoGraph
from .grid import LocalGrid, clear_from_centre, segment_check
from .pose_graph import Constraint, between, chain_lengths, inverse, transform

_LATTICE = 0.5      # candidate free-space vertices, m apart around each location
_TAKEN_CELL = 0.25  # raster of space that already has a vertex near it, and of the places tested for sight, m
_BLOCK = 1.0  # side of the blocks places are grouped in, m
_TRIES = 16  # candidate places tried per vertex added (the most votes first, then the deepest)


def segment_free(xy0: np.ndarray, xy1: np.ndarray, owners: Sequence[int], poses: np.ndarray, grids: Sequence[LocalGrid],
                 radius: float, p) -> bool:
    """The map-frame segment xy0-xy1 keeps `radius` (m) from occupied cells in the grids of
    `owners`, and each of its samples is observed free in at least one of them."""
    union = None
    for i in owners:
        g = grids[i]
        h = g.n / 2.0
        ends = transform(inverse(poses[i]), np.array([xy0, xy1])) / g.resolution + h
        blocked, known = segment_check(g.logodds, ends[0, 0], ends[0, 1], ends[1, 0], ends[1, 1], radius / g.resolution,
                                       p.occupied_threshold, p.free_threshold)
        if blocked:
            return False
        union = known if union is None else union[:len(known)] | known[:len(union)]
    return union is not None and bool(union.mean() >= 0.95)


def satellites(poses: np.ndarray, grids: Sequence[LocalGrid], field_of: Callable[[int], np.ndarray],
               p) -> list[tuple[int, np.ndarray]]:
    """Vertices for free space far from every location: (owner, map-frame xy) each.

    Candidates lie on a lattice around each location, in free space its grid saw, reachable from
    it in a straight line with the robot's clearance; taken in the locations' order, nearest
    first, each where no vertex is within `satellite_spacing` yet.
    """
    if p.satellite_spacing <= 0 or len(poses) == 0:
        return []
    local = _lattice(p.satellite_range, p.satellite_spacing * 0.75)
    cell = _TAKEN_CELL
    lo = poses[:, :2].min(axis=0) - p.satellite_range - 1.0
    hi = poses[:, :2].max(axis=0) + p.satellite_range + 1.0
    shape = tuple(np.ceil((hi - lo) / cell).astype(int)[::-1] + 1)
    taken = np.zeros(shape, bool)
    rad = int(math.ceil(p.satellite_spacing / cell))
    dr, dc = np.mgrid[-rad:rad + 1, -rad:rad + 1]
    disc = (dr ** 2 + dc ** 2) * cell * cell <= p.satellite_spacing ** 2
    dr, dc = dr[disc], dc[disc]

    def cell_of(xy: np.ndarray) -> tuple[int, int]:
        return int((xy[1] - lo[1]) / cell), int((xy[0] - lo[0]) / cell)

    def stamp(xy: np.ndarray) -> None:
        r0, c0 = cell_of(xy)
        taken[np.clip(r0 + dr, 0, shape[0] - 1), np.clip(c0 + dc, 0, shape[1] - 1)] = True

    for xy in poses[:, :2]:
        stamp(xy)
    out = []
    for i in range(len(poses)):
        g = grids[i]
        ok = clear_from_centre(g.logodds, field_of(i), g.to_cells(local), p.robot_radius, p.free_threshold)
        for xy in transform(poses[i], local[ok]):
            if not taken[cell_of(xy)]:
                out.append((i, xy))
                stamp(xy)
    return out


def trail_vertices(count: int, edges: list, trails: dict, poses: np.ndarray, grids: Sequence[LocalGrid], radius: float,
                   p) -> tuple[list[tuple[int, np.ndarray]], list[tuple[int, int]]]:
    """Vertices and edges that join each tracking link's ends where `edges` (over `count` vertices)
    leave them in different components: along the robot's trail (parent-frame points, centre to
    centre), each edge as long as the parent's grid keeps it clear by `radius`. The robot drove
    there, so where no straight piece is clear the next trail point is taken as it is.

    Returns ([(owner, map-frame xy)], [(a, b)]) with new vertices numbered from `count`."""
    parent = list(range(count))

    def root(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for a, b in edges:
        parent[root(a)] = root(b)
    extra, new_edges = [], []
    for (i, j), local in trails.items():
        if root(i) == root(j):
            continue
        pts = transform(poses[i], local)
        pts[0], pts[-1] = poses[i, :2], poses[j, :2]
        at, prev = 0, i
        while at < len(pts) - 1:
            nxt = at + 1
            for k in range(len(pts) - 1, at, -1):
                if segment_free(pts[at], pts[k], (i,), poses, grids, radius, p):
                    nxt = k
                    break
            if nxt == len(pts) - 1:
                v = j
            else:
                v = count + len(extra)
                extra.append((i, pts[nxt]))
            new_edges.append((prev, v))
            prev, at = v, nxt
        parent.extend(range(len(parent), count + len(extra)))
        parent[root(i)] = root(j)
    return extra, new_edges


def sight_vertices(vertex_xy: np.ndarray, vertex_owner: np.ndarray, poses: np.ndarray, grids: Sequence[LocalGrid],
                   field_of: Callable[[int], np.ndarray], p) -> list[tuple[int, np.ndarray]]:
    """Vertices for free space whose nearest vertex is out of sight: (owner, map-frame xy) each.

    A robot put down somewhere heads for its nearest vertex in a straight line (docs/methodology.md,
    "Navigation": the strict legs). The places tested are the points of a `_TAKEN_CELL` lattice
    that a location's grid saw free, within the laser's range and the grid; each is judged in the
    grid of the nearest such location. A place fails when the straight way to its nearest vertex
    (of `vertex_xy`, owned by `vertex_owner`, and those added so far) comes closer to an occupied
    cell of that grid, or of the vertex's owner's, than the place itself is (at most
    `robot_radius`), or runs over space neither saw free. Greedily, the largest cluster of failing
    places gets a vertex: of the `_TRIES` places nearer to the most of its members than their
    nearest vertex is (the deepest, farthest from obstacles, first among equals), the one that
    fixes the most failing places net of those it would take from a vertex they see. A vertex stands only where a location within `satellite_range` sees it in a
    straight line with the robot's clearance (its owner). A cluster no vertex helps is left, so
    the loop ends. Open space, whose nearest vertex is in sight, gets none.
    """
    from scipy import ndimage
    from scipy.spatial import cKDTree

    n = len(poses)
    if n == 0:
        return []
    step = _TAKEN_CELL
    radius = p.robot_radius
    vxy = np.asarray(vertex_xy, np.float64).reshape(-1, 2)
    vowner = np.asarray(vertex_owner, np.int64)
    reach = min(p.grid_radius, p.max_range)
    lo = poses[:, :2].min(axis=0) - reach
    hi = poses[:, :2].max(axis=0) + reach
    shape = tuple(np.ceil((hi - lo) / step).astype(int)[::-1] + 1)  # rows (y), cols (x)
    # per lattice cell: the nearest location that saw it free (the place's judge) and its room
    # there, and the nearest within satellite_range with a clear straight way to it (a vertex's owner)
    own_d = np.full(shape, np.inf)
    own = np.full(shape, -1, np.int64)
    host_d = np.full(shape, np.inf)
    host = np.full(shape, -1, np.int64)
    depth = np.zeros(shape)
    room_of = np.zeros(shape)
    k = int(reach / step)
    ox, oy = (a.ravel() for a in np.meshgrid(np.arange(-k, k + 1), np.arange(-k, k + 1)))
    for i in range(n):
        c0 = np.rint((poses[i, :2] - lo) / step).astype(int)
        cols, rows = c0[0] + ox, c0[1] + oy
        inb = (rows >= 0) & (rows < shape[0]) & (cols >= 0) & (cols < shape[1])
        rows, cols = rows[inb], cols[inb]
        world = lo + np.column_stack([cols, rows]) * step
        d = np.hypot(world[:, 0] - poses[i, 0], world[:, 1] - poses[i, 1])
        g = grids[i]
        cells = g.to_cells(transform(inverse(poses[i]), world))
        inside = (d <= reach) & (cells.min(axis=1) >= 1) & (cells.max(axis=1) < g.n - 1)
        rows, cols, d, cells = rows[inside], cols[inside], d[inside], cells[inside]
        ci = cells.astype(int)
        field = field_of(i)
        room = (g.logodds[ci[:, 1], ci[:, 0]] < p.free_threshold)
        rows, cols, d, cells, depth_i = rows[room], cols[room], d[room], cells[room], field[ci[room, 1], ci[room, 0]]
        better = d < own_d[rows, cols]
        own_d[rows[better], cols[better]] = d[better]
        own[rows[better], cols[better]] = i
        room_of[rows[better], cols[better]] = depth_i[better]
        near = (d <= p.satellite_range) & (d < host_d[rows, cols])
        if near.any():
            ok = clear_from_centre(g.logodds, field, cells[near], p.robot_radius, p.free_threshold)
            r, c = rows[near][ok], cols[near][ok]
            host_d[r, c] = d[near][ok]
            host[r, c] = i
            depth[r, c] = depth_i[near][ok]
    rc = np.argwhere(own >= 0)
    if len(rc) == 0 or len(vxy) == 0:
        return []
    pts = lo + rc[:, ::-1] * step
    powner = own[rc[:, 0], rc[:, 1]]
    res = grids[0].resolution
    # a place keeps as much clearance on its way as it has, up to the robot's
    prad = np.clip(room_of[rc[:, 0], rc[:, 1]] - 0.5 * res, 0.5 * res, radius) / res
    dnear, vnear = cKDTree(vxy).query(pts)

    inv = np.array([inverse(q) for q in poses])
    half = grids[0].n / 2.0

    def cells_in(xy: np.ndarray, who: np.ndarray) -> np.ndarray:
        """(K, 2) cell coordinates of map-frame points xy in the grids of locations `who`."""
        c, s_ = np.cos(inv[who, 2]), np.sin(inv[who, 2])
        x = c * xy[:, 0] - s_ * xy[:, 1] + inv[who, 0]
        y = s_ * xy[:, 0] + c * xy[:, 1] + inv[who, 1]
        return np.column_stack([x, y]) / res + half

    def sees(idx: np.ndarray, target: np.ndarray, towner: np.ndarray) -> np.ndarray:
        """Whether each place idx sees the map-frame point target (owned by towner)."""
        out = np.zeros(len(idx), bool)
        if len(idx) == 0:
            return out
        a_of = powner[idx]
        ends_a = np.hstack([cells_in(pts[idx], a_of), cells_in(target, a_of)])
        ends_b = np.hstack([cells_in(pts[idx], towner), cells_in(target, towner)])
        keys = a_of * (n + 1) + towner
        order = np.argsort(keys, kind="stable")
        bounds = np.flatnonzero(np.diff(keys[order])) + 1
        for sel in np.split(order, bounds):
            a, b = int(a_of[sel[0]]), int(towner[sel[0]])
            out[sel] = _sight(grids[a].logodds, grids[b].logodds, ends_a[sel], ends_b[sel], prad[idx[sel]],
                              p.occupied_threshold, p.free_threshold)
        return out

    failing = (dnear > 1e-6) & ~sees(np.arange(len(pts)), vxy[vnear], vowner[vnear])
    tree = cKDTree(pts)
    hosted = host[rc[:, 0], rc[:, 1]]
    out: list[tuple[int, np.ndarray]] = []
    # blocks of places and the largest distance to a nearest vertex in each (it only shrinks), so
    # that the places a new vertex could be nearest to are looked for in the blocks it can reach
    keys = np.floor((pts - lo) / _BLOCK).astype(np.int64)
    ids, block = np.unique(keys[:, 0] * (shape[0] + 1) + keys[:, 1], return_inverse=True)
    block = block.ravel()
    bmid = lo + (np.column_stack([ids // (shape[0] + 1), ids % (shape[0] + 1)]) + 0.5) * _BLOCK
    bmax = np.zeros(len(ids))
    np.maximum.at(bmax, block, dnear)
    by_block = np.argsort(block, kind="stable")
    bstart = np.searchsorted(block[by_block], np.arange(len(ids)))
    bend = np.searchsorted(block[by_block], np.arange(len(ids)), side="right")

    def fix(members: np.ndarray) -> bool:
        """Add the vertex that helps the failing `members` most; False when none helps."""
        # candidates: places a location sees, nearer to many members than their nearest vertex
        near = tree.query_ball_point(pts[members], dnear[members])
        votes = np.bincount(np.concatenate([np.asarray(q, np.int64) for q in near]), minlength=len(pts))
        votes[hosted < 0] = 0
        cands = np.flatnonzero(votes)
        cands = cands[np.lexsort((-depth[rc[cands, 0], rc[cands, 1]], -votes[cands]))[:_TRIES]]
        # the places each candidate would become the nearest vertex of, all judged in one go
        sels = []
        for c in cands.tolist():
            gap = np.hypot(np.maximum(np.abs(pts[c, 0] - bmid[:, 0]) - _BLOCK / 2, 0.0),
                           np.maximum(np.abs(pts[c, 1] - bmid[:, 1]) - _BLOCK / 2, 0.0))
            reach_b = np.flatnonzero(gap < bmax)
            counts = bend[reach_b] - bstart[reach_b]
            sel = by_block[np.repeat(bstart[reach_b] - np.cumsum(counts) + counts, counts) + np.arange(counts.sum())]
            sels.append(sel[np.hypot(pts[sel, 0] - pts[c, 0], pts[sel, 1] - pts[c, 1]) < dnear[sel]])
        lens = [len(q) for q in sels]
        every = np.concatenate(sels) if sels else np.zeros(0, np.int64)
        seen = sees(every, np.repeat(pts[cands], lens, axis=0), np.repeat(hosted[cands], lens))
        best, best_gain, best_sel, best_ok = -1, 0, every, seen
        for c, sel, ok in zip(cands.tolist(), sels, np.split(seen, np.cumsum(lens)[:-1])):
            ok = ok | (sel == c)
            gain = int(np.sum(failing[sel] & ok)) - int(np.sum(~failing[sel] & ~ok))
            if gain > best_gain:
                best, best_gain, best_sel, best_ok = c, gain, sel, ok
        if best < 0:
            failing[members] = False  # nothing a vertex could do here helps
            return False
        out.append((int(hosted[best]), pts[best].copy()))
        dnear[best_sel] = np.hypot(pts[best_sel, 0] - pts[best, 0], pts[best_sel, 1] - pts[best, 1])
        failing[best_sel] = ~best_ok
        return True

    grid_fail = np.zeros(shape, bool)
    while failing.any():
        # clusters of failing places, largest first; each is worked on until it is fixed or left
        grid_fail[:] = False
        grid_fail[rc[failing, 0], rc[failing, 1]] = True
        labels = ndimage.label(grid_fail, structure=np.ones((3, 3), bool))[0][rc[:, 0], rc[:, 1]]
        todo = np.flatnonzero(failing)
        todo = todo[np.argsort(labels[todo], kind="stable")]
        groups = np.split(todo, np.flatnonzero(np.diff(labels[todo])) + 1)
        for cluster in sorted(groups, key=len, reverse=True):
            while True:
                members = cluster[failing[cluster]]
                if len(members) == 0 or not fix(members):
                    break
    return out


@numba.njit(cache=True, nogil=True)
def _sight(la, lb, ea, eb, radius, occupied, free):  # pragma: no cover - compiled
    """(K,) whether each segment (ea in grid la's cells, eb the same in lb's) keeps `radius` cells
    from the occupied cells of both grids and runs over cells one of them saw free (95%)."""
    out = np.zeros(ea.shape[0], np.bool_)
    for k in range(ea.shape[0]):
        blocked, ka = segment_check(la, ea[k, 0], ea[k, 1], ea[k, 2], ea[k, 3], radius[k], occupied, free)
        if blocked:
            continue
        blocked, kb = segment_check(lb, eb[k, 0], eb[k, 1], eb[k, 2], eb[k, 3], radius[k], occupied, free)
        if blocked:
            continue
        m = min(len(ka), len(kb))
        seen = 0
        for s in range(m):
            if ka[s] or kb[s]:
                seen += 1
        out[k] = seen >= 0.95 * m
    return out


def _lattice(reach: float, inner: float) -> np.ndarray:
    """Points of the `_LATTICE` lattice from `inner` to `reach` m from the origin, nearest first."""
    k = int(reach / _LATTICE)
    gx, gy = np.meshgrid(np.arange(-k, k + 1) * _LATTICE, np.arange(-k, k + 1) * _LATTICE)
    local = np.column_stack([gx.ravel(), gy.ravel()])
    r = np.hypot(local[:, 0], local[:, 1])
    local = local[(r <= reach) & (r >= inner)]
    return local[np.argsort(np.hypot(local[:, 0], local[:, 1]), kind="stable")]


def _transform_attr(frm: np.ndarray, to: np.ndarray) -> dict:
    return {"transform": [round(float(v), 5) for v in between(frm, to)]}


def build_graph(poses: np.ndarray, times: Sequence[float], grids: Sequence[LocalGrid], field_of: Callable[[int], np.ndarray],
                constraints: list[Constraint], floor_z: float, p, meta: dict,
                bridges: Sequence[tuple[int, int, np.ndarray]] = (),
                trails: dict[tuple[int, int], np.ndarray] | None = None) -> TopoGraph:
    """The graph of `poses` (N, 3) with anchor `times`, their `grids`, and the pose graph's
    `constraints`; vertex positions and `anchor_pose`s are the poses, edge attributes the
    relative transforms (x, y, yaw of the far end in the near end's frame). `bridges`: (parent,
    child, xy in the parent's frame) vertices whose way to both was found clear in the parent's
    grid when the child was made; they are joined to both, and to others by the edge test.
    `trails`: per tracking link (parent, child), the way the robot drove in the parent's frame;
    where the edges leave the two apart, vertices along it join them (`trail_vertices`)."""
    n = len(poses)
    if n == 0:
        return TopoGraph((), np.zeros((0, 3)), np.zeros(0), np.zeros((0, 2), np.int64), np.zeros(0), meta=meta)
    # tracking links: the robot drove between their ends, and the way was clear when each was made
    driven = {(min(c.i, c.j), max(c.i, c.j)) for c in constraints if not c.loop}
    strict, tolerant = p.robot_radius, max(p.robot_radius - p.clearance_tolerance, 0.0)
    d = np.hypot(poses[:, None, 0] - poses[None, :, 0], poses[:, None, 1] - poses[None, :, 1])
    limit = p.edge_chain * p.edge_length + 2.0
    chain = chain_lengths(n, constraints, np.arange(n), limit)
    edges, attrs = [], []
    for a, b in zip(*np.nonzero(np.triu(d <= p.edge_length, 1))):
        a, b = int(a), int(b)
        if chain[a, b] > p.edge_chain * d[a, b] + 2.0:
            continue
        # a shortcut, whose sides nobody drove along, keeps the full radius
        radius = tolerant if (a, b) in driven else strict
        if segment_free(poses[a, :2], poses[b, :2], (a, b), poses, grids, radius, p):
            edges.append((a, b))
            attrs.append(_transform_attr(poses[a], poses[b]))
    sats = [(i, transform(poses[i], np.asarray(xy)[None])[0]) for i, _, xy in bridges]
    sats += satellites(poses, grids, field_of, p)
    if p.satellite_sight and p.satellite_spacing > 0:
        seen = np.vstack([poses[:, :2], np.array([s for _, s in sats]).reshape(-1, 2)])
        owner = np.r_[np.arange(n), np.array([i for i, _ in sats], np.int64)]
        sats += sight_vertices(seen, owner, poses, grids, field_of, p)
    for k, (i, xy) in enumerate(sats):
        here = np.array([xy[0], xy[1], poses[i, 2]])
        edges.append((i, n + k))
        attrs.append(_transform_attr(poses[i], here))
        if k < len(bridges):
            child = bridges[k][1]
            edges.append((child, n + k))
            attrs.append(_transform_attr(poses[child], here))
        dj = np.hypot(poses[:, 0] - xy[0], poses[:, 1] - xy[1])
        for j in np.flatnonzero(dj <= p.edge_length).tolist():
            if j == i or (k < len(bridges) and j == bridges[k][1]):
                continue
            if chain[i, j] <= p.edge_chain * dj[j] + 2.0 and segment_free(xy, poses[j, :2], (i, j), poses, grids, strict, p):
                edges.append((j, n + k))
                attrs.append(_transform_attr(poses[j], here))
    extra, extra_edges = trail_vertices(n + len(sats), edges, trails or {}, poses, grids, tolerant, p)
    sats = sats + extra

    def vpose(k: int) -> np.ndarray:
        return poses[k] if k < n else np.array([*sats[k - n][1], poses[sats[k - n][0], 2]])

    for a, b in extra_edges:
        edges.append((a, b))
        attrs.append(_transform_attr(vpose(a), vpose(b)))
    owners = [i for i, _ in sats]
    xy = np.vstack([poses[:, :2], np.array([s for _, s in sats]).reshape(-1, 2)])
    pos = np.column_stack([xy, np.full(len(xy), floor_z)])
    t = np.concatenate([np.asarray(times, np.float64), np.asarray([times[i] for i in owners], np.float64)])
    anchor = [[float(v) for v in poses[i]] for i in range(n)]
    vattrs = tuple({"anchor_pose": anchor[i]} for i in range(n))
    vattrs += tuple({"anchor_pose": anchor[i], "seen_from": i} for i in owners)
    e = np.array(edges, np.int64).reshape(-1, 2)
    return TopoGraph(tuple(range(len(xy))), pos, t, e, np.full(len(e), np.nan), "estimate", vattrs, tuple(attrs), meta)
