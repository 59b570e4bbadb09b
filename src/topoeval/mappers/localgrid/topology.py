"""The `localgrid` mapper's graph: its locations, free-space vertices seen from them, and the edges
whose straight segment both ends' grids show clear.

An edge needs its two ends within `edge_length`, joined by a short chain of pose-graph
constraints (so that their relative pose is trustworthy), and a segment that keeps the robot's
clearance from every occupied cell in both ends' grids, over cells one of them saw free. Where
free space lies farther than `satellite_spacing` from every vertex (a room's far corner, the far
side of a table), a vertex is placed there, owned by the location whose grid saw it: it shares
that location's anchor time and pose, and joins it and nearby locations by the same test. Where
free space's nearest vertex is out of sight (behind a wall or a corner), vertices are added until
it sees one (`sight_vertices`). Such vertices stand only where their owner saw the way to them
free for the robot's whole width, not only along a ray (`observed_room`); their edges to other
locations likewise (`corridor_seen`), and none crosses an obstacle that another location's grid
holds (`blocked_elsewhere`: a door closed or an object moved on another visit).
"""

from __future__ import annotations

import functools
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
_PAIR_TRIES = 4  # of those, the ones tried with a second vertex where none gains alone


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


def corridor_seen(xy0: np.ndarray, xy1: np.ndarray, owners: Sequence[int], poses: np.ndarray,
                  grids: Sequence[LocalGrid], radius: float, p) -> bool:
    """Every cell within `radius` (m) of the map-frame segment xy0-xy1 is observed free in one of
    the grids of `owners`: the robot's whole width, not only the centre line, was seen empty."""
    level = float(np.nextafter(p.free_threshold, -np.inf))  # cells at or above free_threshold count as obstacles
    for i in owners:
        g = grids[i]
        ends = transform(inverse(poses[i]), np.array([xy0, xy1])) / g.resolution + g.n / 2.0
        if not segment_check(g.logodds, ends[0, 0], ends[0, 1], ends[1, 0], ends[1, 1], radius / g.resolution,
                             level, p.free_threshold)[0]:
            return True
    return False


def blocked_elsewhere(xy0: np.ndarray, xy1: np.ndarray, poses: np.ndarray, grids: Sequence[LocalGrid], radius: float,
                      p) -> bool:
    """Some location's grid that holds the whole segment (with `radius` around it) has an occupied
    cell within `radius` (m) of it: an obstacle one grid saw is one, whenever it was seen."""
    g0 = grids[0]
    half = g0.n / 2.0
    margin = radius / g0.resolution + 1.0
    ends = np.array([xy0, xy1])
    dx = ends[None, :, 0] - poses[:, None, 0]
    dy = ends[None, :, 1] - poses[:, None, 1]
    c, s_ = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
    u = (c * dx + s_ * dy) / g0.resolution + half
    v = (-s_ * dx + c * dy) / g0.resolution + half
    inside = ((u >= margin) & (u < g0.n - margin) & (v >= margin) & (v < g0.n - margin)).all(axis=1)
    for i in np.flatnonzero(inside).tolist():
        if segment_check(grids[i].logodds, u[i, 0], v[i, 0], u[i, 1], v[i, 1], radius / g0.resolution,
                         p.occupied_threshold, p.free_threshold)[0]:
            return True
    return False


def satellites(poses: np.ndarray, grids: Sequence[LocalGrid], field_of: Callable[[int], np.ndarray],
               p, seen_of: Callable[[int], np.ndarray] | None = None) -> list[tuple[int, np.ndarray]]:
    """Vertices for free space far from every location: (owner, map-frame xy) each.

    Candidates lie on a lattice around each location, in free space its grid saw, reachable from
    it in a straight line over cells observed free for the robot's whole width (`seen_of`, see
    `observed_room`); taken in the locations' order, nearest first, each where no vertex is
    within `satellite_spacing` yet.
    """
    if p.satellite_spacing <= 0 or len(poses) == 0:
        return []
    seen_of = seen_of or (lambda i: observed_room(grids[i], p))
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
        ok = clear_from_centre(g.logodds, seen_of(i), g.to_cells(local), p.robot_radius, p.free_threshold)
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
                   field_of: Callable[[int], np.ndarray], p,
                   seen_of: Callable[[int], np.ndarray] | None = None) -> list[tuple[int, np.ndarray]]:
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
    fixes the most failing places net of those it would take from a vertex they see. Where no
    single vertex gains (a thin wall with a nearer vertex on its far side), a pair is tried: the
    vertex, and a second one for the places it would take, nearer to them than it. A vertex stands
    only where a location within `satellite_range` sees it in a straight line over cells observed
    free for the robot's whole width (`seen_of`, see `observed_room`; its owner). Two vertices
    must gain at least two places, as two single ones would. A cluster no vertex helps is left,
    so the loop ends. Open space, whose nearest vertex is in sight, gets none.
    """
    vxy = np.asarray(vertex_xy, np.float64).reshape(-1, 2)
    if len(poses) == 0 or len(vxy) == 0:
        return []
    seen_of = seen_of or (lambda i: observed_room(grids[i], p))
    places = _Places(poses, grids, field_of, seen_of, p)
    if len(places.pts) == 0:
        return []
    return _SightGreedy(places, vxy, np.asarray(vertex_owner, np.int64), poses, grids, p).run()


def observed_room(g: LocalGrid, p) -> np.ndarray:
    """(n, n) float32 metres: `robot_radius` at the cells of `g` whose disk of that radius the
    grid observed free throughout, 0 elsewhere (a field for `clear_from_centre`): where the robot
    fits over space the laser showed empty, unknown cells counting as not free."""
    ok = _disk_free(g.logodds, p.free_threshold, p.robot_radius / g.resolution)
    return np.where(ok, np.float32(p.robot_radius), np.float32(0.0))


@numba.njit(cache=True, nogil=True)
def _disk_free(logodds, free, radius):  # pragma: no cover - compiled
    """(n, n) whether every cell whose centre lies less than `radius` cells from a cell's centre
    (the cell included) is observed free (log-odds below `free`); cells beyond the grid do not count."""
    h, w = logodds.shape
    run = np.zeros((h, w + 1), np.int32)  # per row: how many cells left of each are not free
    for r in range(h):
        k = 0
        for q in range(w):
            if not logodds[r, q] < free:
                k += 1
            run[r, q + 1] = k
    reach = int(math.ceil(radius))
    out = np.zeros((h, w), np.bool_)
    for r in range(h):
        for q in range(w):
            if not logodds[r, q] < free:
                continue
            ok = True
            for dy in range(-reach, reach + 1):
                rr = r + dy
                span = radius * radius - dy * dy
                if rr < 0 or rr >= h or span <= 0:
                    continue
                dx = int(math.ceil(math.sqrt(span))) - 1  # the largest dx with dx^2 + dy^2 < radius^2
                if run[rr, min(q + dx, w - 1) + 1] - run[rr, max(q - dx, 0)] > 0:
                    ok = False
                    break
            out[r, q] = ok
    return out


class _Places:
    """The lattice of places the sight rule tests. Per place: `pts` (map-frame xy), `judge` (the
    nearest location that saw it free), `room` (its distance to an obstacle there, m), `host` (the
    nearest location within `satellite_range` that sees it over observed free cells with the
    robot's clearance: the owner a vertex there gets, -1 if none) and `depth` (its room in the host's grid)."""

    def __init__(self, poses: np.ndarray, grids: Sequence[LocalGrid], field_of: Callable[[int], np.ndarray],
                 seen_of: Callable[[int], np.ndarray], p) -> None:
        step = _TAKEN_CELL
        reach = min(p.grid_radius, p.max_range)
        self.lo = poses[:, :2].min(axis=0) - reach
        hi = poses[:, :2].max(axis=0) + reach
        self.shape = shape = tuple(np.ceil((hi - self.lo) / step).astype(int)[::-1] + 1)  # rows (y), cols (x)
        own_d, host_d = np.full(shape, np.inf), np.full(shape, np.inf)
        own, host = np.full(shape, -1, np.int64), np.full(shape, -1, np.int64)
        depth, room_of = np.zeros(shape), np.zeros(shape)
        k = int(reach / step)
        ox, oy = (a.ravel() for a in np.meshgrid(np.arange(-k, k + 1), np.arange(-k, k + 1)))
        for i in range(len(poses)):
            c0 = np.rint((poses[i, :2] - self.lo) / step).astype(int)
            cols, rows = c0[0] + ox, c0[1] + oy
            inb = (rows >= 0) & (rows < shape[0]) & (cols >= 0) & (cols < shape[1])
            rows, cols = rows[inb], cols[inb]
            world = self.lo + np.column_stack([cols, rows]) * step
            d = np.hypot(world[:, 0] - poses[i, 0], world[:, 1] - poses[i, 1])
            g = grids[i]
            cells = g.to_cells(transform(inverse(poses[i]), world))
            inside = (d <= reach) & (cells.min(axis=1) >= 1) & (cells.max(axis=1) < g.n - 1)
            rows, cols, d, cells = rows[inside], cols[inside], d[inside], cells[inside]
            ci = cells.astype(int)
            field = field_of(i)
            free = g.logodds[ci[:, 1], ci[:, 0]] < p.free_threshold
            rows, cols, d, cells = rows[free], cols[free], d[free], cells[free]
            depth_i = field[ci[free, 1], ci[free, 0]]
            better = d < own_d[rows, cols]
            own_d[rows[better], cols[better]] = d[better]
            own[rows[better], cols[better]] = i
            room_of[rows[better], cols[better]] = depth_i[better]
            near = (d <= p.satellite_range) & (d < host_d[rows, cols])
            if near.any():
                ok = clear_from_centre(g.logodds, seen_of(i), cells[near], p.robot_radius, p.free_threshold)
                r, c = rows[near][ok], cols[near][ok]
                host_d[r, c] = d[near][ok]
                host[r, c] = i
                depth[r, c] = depth_i[near][ok]
        self.rc = rc = np.argwhere(own >= 0)
        self.pts = self.lo + rc[:, ::-1] * step
        self.judge = own[rc[:, 0], rc[:, 1]]
        self.room = room_of[rc[:, 0], rc[:, 1]]
        self.host = host[rc[:, 0], rc[:, 1]]
        self.depth = depth[rc[:, 0], rc[:, 1]]


class _SightGreedy:
    """The greedy loop of `sight_vertices` over `places`, from the vertices `vxy` (owned by `vowner`)."""

    def __init__(self, places: _Places, vxy: np.ndarray, vowner: np.ndarray, poses: np.ndarray,
                 grids: Sequence[LocalGrid], p) -> None:
        from scipy.spatial import cKDTree

        self.pl, self.grids, self.p = places, grids, p
        self.n = len(poses)
        self.inv = np.array([inverse(q) for q in poses])
        self.res, self.half = grids[0].resolution, grids[0].n / 2.0
        pts = places.pts
        # a place keeps as much clearance on its way as it has, up to the robot's
        self.prad = np.clip(places.room - 0.5 * self.res, 0.5 * self.res, p.robot_radius) / self.res
        self.dnear, vnear = cKDTree(vxy).query(pts)
        self.failing = (self.dnear > 1e-6) & ~self.sees(np.arange(len(pts)), vxy[vnear], vowner[vnear])
        self.tree = cKDTree(pts)
        self.out: list[tuple[int, np.ndarray]] = []
        # blocks of places and the largest distance to a nearest vertex in each (it only shrinks), so
        # that the places a new vertex could be nearest to are looked for in the blocks it can reach
        keys = np.floor((pts - places.lo) / _BLOCK).astype(np.int64)
        rows = places.shape[0] + 1
        ids, block = np.unique(keys[:, 0] * rows + keys[:, 1], return_inverse=True)
        block = block.ravel()
        self.bmid = places.lo + (np.column_stack([ids // rows, ids % rows]) + 0.5) * _BLOCK
        self.bmax = np.zeros(len(ids))
        np.maximum.at(self.bmax, block, self.dnear)
        self.by_block = np.argsort(block, kind="stable")
        self.bstart = np.searchsorted(block[self.by_block], np.arange(len(ids)))
        self.bend = np.searchsorted(block[self.by_block], np.arange(len(ids)), side="right")

    def cells_in(self, xy: np.ndarray, who: np.ndarray) -> np.ndarray:
        """(K, 2) cell coordinates of map-frame points xy in the grids of locations `who`."""
        inv = self.inv
        c, s = np.cos(inv[who, 2]), np.sin(inv[who, 2])
        x = c * xy[:, 0] - s * xy[:, 1] + inv[who, 0]
        y = s * xy[:, 0] + c * xy[:, 1] + inv[who, 1]
        return np.column_stack([x, y]) / self.res + self.half

    def sees(self, idx: np.ndarray, target: np.ndarray, towner: np.ndarray) -> np.ndarray:
        """Whether each place idx sees the map-frame point target (owned by towner)."""
        out = np.zeros(len(idx), bool)
        if len(idx) == 0:
            return out
        pts, p = self.pl.pts, self.p
        a_of = self.pl.judge[idx]
        ends_a = np.hstack([self.cells_in(pts[idx], a_of), self.cells_in(target, a_of)])
        ends_b = np.hstack([self.cells_in(pts[idx], towner), self.cells_in(target, towner)])
        keys = a_of * (self.n + 1) + towner
        order = np.argsort(keys, kind="stable")
        for sel in np.split(order, np.flatnonzero(np.diff(keys[order])) + 1):
            a, b = int(a_of[sel[0]]), int(towner[sel[0]])
            out[sel] = _sight(self.grids[a].logodds, self.grids[b].logodds, ends_a[sel], ends_b[sel],
                              self.prad[idx[sel]], p.occupied_threshold, p.free_threshold)
        return out

    def taken_by(self, c: int) -> np.ndarray:
        """The places a vertex at place c would be nearer to than their nearest vertex."""
        pts = self.pl.pts
        gap = np.hypot(np.maximum(np.abs(pts[c, 0] - self.bmid[:, 0]) - _BLOCK / 2, 0.0),
                       np.maximum(np.abs(pts[c, 1] - self.bmid[:, 1]) - _BLOCK / 2, 0.0))
        reach = np.flatnonzero(gap < self.bmax)
        counts = self.bend[reach] - self.bstart[reach]
        starts = np.repeat(self.bstart[reach] - np.cumsum(counts) + counts, counts)
        sel = self.by_block[starts + np.arange(counts.sum())]
        return sel[np.hypot(pts[sel, 0] - pts[c, 0], pts[sel, 1] - pts[c, 1]) < self.dnear[sel]]

    def candidates(self, members: np.ndarray) -> list[tuple[int, int, np.ndarray, np.ndarray]]:
        """(gain, place, taken, sees) for the `_TRIES` best-voted hostable places nearer to many of
        `members` than their nearest vertex; taken: the places it would be nearest to, sees: whether
        they see it. gain: failing places it fixes net of those it takes from a vertex they see."""
        pl = self.pl
        near = self.tree.query_ball_point(pl.pts[members], self.dnear[members])
        votes = np.bincount(np.concatenate([np.asarray(q, np.int64) for q in near]), minlength=len(pl.pts))
        votes[pl.host < 0] = 0
        cands = np.flatnonzero(votes)
        cands = cands[np.lexsort((-pl.depth[cands], -votes[cands]))[:_TRIES]]
        sels = [self.taken_by(c) for c in cands.tolist()]
        lens = [len(q) for q in sels]
        every = np.concatenate(sels) if sels else np.zeros(0, np.int64)
        seen = self.sees(every, np.repeat(pl.pts[cands], lens, axis=0), np.repeat(pl.host[cands], lens))
        out = []
        for c, sel, ok in zip(cands.tolist(), sels, np.split(seen, np.cumsum(lens)[:-1])):
            ok = ok | (sel == c)
            gain = int(np.sum(self.failing[sel] & ok)) - int(np.sum(~self.failing[sel] & ~ok))
            out.append((gain, c, sel, ok))
        return out

    def add(self, c: int, sel: np.ndarray, ok: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Put a vertex at place c, nearest to `sel` (whether they see it: `ok`); returns what it changed."""
        undo = (self.dnear[sel].copy(), self.failing[sel].copy())
        self.out.append((int(self.pl.host[c]), self.pl.pts[c].copy()))
        self.dnear[sel] = np.hypot(self.pl.pts[sel, 0] - self.pl.pts[c, 0], self.pl.pts[sel, 1] - self.pl.pts[c, 1])
        self.failing[sel] = ~ok
        return undo

    def remove(self, sel: np.ndarray, undo: tuple[np.ndarray, np.ndarray]) -> None:
        """Take back the last `add`."""
        self.out.pop()
        self.dnear[sel], self.failing[sel] = undo

    def fix(self, members: np.ndarray) -> bool:
        """Add the vertex (or pair) that helps the failing `members` most; False when none helps."""
        cands = self.candidates(members)
        best = max(cands, key=lambda q: q[0], default=None)  # the first of equals, as the candidates are ranked
        if best is not None and best[0] > 0:
            self.add(*best[1:])
            return True
        if self.pair(cands):
            return True
        self.failing[members] = False  # nothing a vertex could do here helps
        return False

    def pair(self, cands: list) -> bool:
        """A vertex that fixes failing places but takes others it hides from (across a thin wall),
        with a second vertex nearer to those; added when the two together gain."""
        best, best_gain = None, 1  # two vertices must gain as much as two single ones at the least
        for gain, c, sel, ok in cands[:_PAIR_TRIES]:
            fixed = int(np.sum(self.failing[sel] & ok))
            broken = sel[~self.failing[sel] & ~ok]
            if fixed == 0 or len(broken) == 0:
                continue
            undo = self.add(c, sel, ok)
            second = max(self.candidates(broken), key=lambda q: q[0], default=None)
            if second is not None and gain + second[0] > best_gain:
                best, best_gain = ((c, sel, ok), second[1:]), gain + second[0]
            self.remove(sel, undo)
        if best is None:
            return False
        self.add(*best[0])
        self.add(*best[1])
        return True

    def run(self) -> list[tuple[int, np.ndarray]]:
        from scipy import ndimage

        pl = self.pl
        grid_fail = np.zeros(pl.shape, bool)
        while self.failing.any():
            # clusters of failing places, largest first; each is worked on until it is fixed or left
            grid_fail[:] = False
            grid_fail[pl.rc[self.failing, 0], pl.rc[self.failing, 1]] = True
            labels = ndimage.label(grid_fail, structure=np.ones((3, 3), bool))[0][pl.rc[:, 0], pl.rc[:, 1]]
            todo = np.flatnonzero(self.failing)
            todo = todo[np.argsort(labels[todo], kind="stable")]
            groups = np.split(todo, np.flatnonzero(np.diff(labels[todo])) + 1)
            for cluster in sorted(groups, key=len, reverse=True):
                while True:
                    members = cluster[self.failing[cluster]]
                    if len(members) == 0 or not self.fix(members):
                        break
        return self.out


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
    seen_of = functools.cache(lambda i: observed_room(grids[i], p))
    sats = [(i, transform(poses[i], np.asarray(xy)[None])[0]) for i, _, xy in bridges]
    sats += satellites(poses, grids, field_of, p, seen_of)
    if p.satellite_sight and p.satellite_spacing > 0:
        seen = np.vstack([poses[:, :2], np.array([s for _, s in sats]).reshape(-1, 2)])
        owner = np.r_[np.arange(n), np.array([i for i, _ in sats], np.int64)]
        sats += sight_vertices(seen, owner, poses, grids, field_of, p, seen_of)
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
            # a free-space vertex was seen from its owner alone: the way to another location keeps
            # the robot's whole width over cells one of the two grids observed free, and no grid
            # that holds it (another visit's) saw an obstacle on it
            if chain[i, j] <= p.edge_chain * dj[j] + 2.0 \
                    and segment_free(xy, poses[j, :2], (i, j), poses, grids, strict, p) \
                    and corridor_seen(xy, poses[j, :2], (i, j), poses, grids, strict, p) \
                    and not blocked_elsewhere(xy, poses[j, :2], poses, grids, strict, p):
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
