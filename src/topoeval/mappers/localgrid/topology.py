"""The `localgrid` mapper's graph: its locations, free-space vertices seen from them, and the edges
whose straight segment both ends' grids show clear.

An edge needs its two ends within `edge_length`, joined by a short chain of pose-graph
constraints (so that their relative pose is trustworthy), and a segment that keeps the robot's
clearance from every occupied cell in both ends' grids, over cells one of them saw free. Where
free space lies farther than `satellite_spacing` from every vertex (a room's far corner, the far
side of a table), a vertex is placed there, owned by the location whose grid saw it: it shares
that location's anchor time and pose, and joins it and nearby locations by the same test.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from ...graph import TopoGraph
from .grid import LocalGrid, clear_from_centre, segment_check
from .pose_graph import Constraint, between, chain_lengths, inverse, transform

_LATTICE = 0.5      # candidate free-space vertices, m apart around each location
_TAKEN_CELL = 0.25  # raster of space that already has a vertex near it, m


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


def sight_satellites(vertex_xy: np.ndarray, vertex_owner: np.ndarray, poses: np.ndarray, grids: Sequence[LocalGrid],
                     field_of: Callable[[int], np.ndarray], p) -> list[tuple[int, np.ndarray]]:
    """Vertices for free space whose nearest vertex is hidden: (owner, map-frame xy) each.

    A robot put down somewhere heads for its nearest vertex in a straight line (docs/methodology.md,
    "Navigation": the strict legs). Candidates are lattice points within `satellite_spacing` of
    each location (farther out `satellites` places vertices by distance) that its grid saw free,
    with a straight clear way from the location; one whose nearest vertex (of `vertex_xy`, owned by
    `vertex_owner`, and those added so far) has an occupied cell on the straight way to it, in this
    location's grid or in that vertex's owner's, gets a vertex. Open space, where the nearest
    vertex is in sight, gets none; nor does space a grid left unobserved (it hides nothing known).
    """
    if len(poses) == 0:
        return []
    local = _lattice(p.satellite_spacing, 0.0)  # farther out, plain satellites fill in
    xy = np.asarray(vertex_xy, np.float64).reshape(-1, 2)
    owner = np.asarray(vertex_owner, np.int64)
    sight = 0.5 * p.resolution
    out = []
    for i in range(len(poses)):
        g = grids[i]
        ok = clear_from_centre(g.logodds, field_of(i), g.to_cells(local), p.robot_radius, p.free_threshold)
        for q in transform(poses[i], local[ok]):
            d = np.hypot(xy[:, 0] - q[0], xy[:, 1] - q[1])
            near = int(np.argmin(d))
            if near == i or d[near] < _LATTICE / 2:  # its own location is in sight by construction
                continue
            o = int(owner[near])
            if _hidden(q, xy[near], poses[i], g, sight, p) or \
                    (o != i and _hidden(q, xy[near], poses[o], grids[o], sight, p)):
                out.append((i, q))
                xy = np.vstack([xy, q[None]])
                owner = np.append(owner, i)
    return out


def _hidden(xy0: np.ndarray, xy1: np.ndarray, pose: np.ndarray, g: LocalGrid, radius: float, p) -> bool:
    """An occupied cell of `g` (the grid of the location at `pose`) lies on the map-frame segment
    xy0-xy1 (within `radius`). Space the grid did not observe hides nothing: it is not known."""
    ends = transform(inverse(pose), np.array([xy0, xy1])) / g.resolution + g.n / 2.0
    margin = radius / g.resolution + 1.0
    if ends.min() < margin or ends.max() > g.n - margin:
        return False
    blocked, _ = segment_check(g.logodds, ends[0, 0], ends[0, 1], ends[1, 0], ends[1, 1], radius / g.resolution,
                               p.occupied_threshold, p.free_threshold)
    return bool(blocked)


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
        sats += sight_satellites(seen, owner, poses, grids, field_of, p)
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
