"""Exploration routes: several passes through every room, like an exploration run that comes back.

The route of a suite-v2 scene. Pass 1 is a closed tour as in `planner` (a goal per room, ordered
by nearest neighbour and 2-opt). Every further pass visits all goals again, from where the last
one ended, in a new order: a tour in which goals that were neighbours in an earlier pass are kept
apart, run backwards on every other pass; so a room is seen again only after a long detour, and
often from the other direction. Paths of a later pass pay four times the cost on cells within
0.6 m of the earlier passes, so where the layout has loops they go through other doors and
hallways. Passes are added until the route is at least `min_length_m` long (two at least, six at
most); planning stops once it is `max_length_m` (600 m) long.

Distances for ordering come from a 0.2 m grid (fast and close enough to order goals); the paths
themselves are exact shortest paths on the 0.05 m grid (A*).

Revisits (`route_statistics`): sample the route every 0.5 m of travel; a sample revisits when it
lies within 1 m of a sample at least 20 m of travel earlier (`revisit_m`: the travel spent on such
samples). In a scene with rooms, a revisit is an entry into a room (or hallway piece) that the
route left at least 20 m of travel earlier; without rooms, a maximal run of revisiting samples
(runs less than 2 m of travel apart count as one).
"""

from __future__ import annotations

import heapq
import math

import numba
import numpy as np
from scipy import ndimage, sparse
from scipy.sparse import csgraph

from ..errors import InputError
from ..maps import OccupancyMap
from ..trajectory import Trajectory
from .planner import (_goals, _grid_graph, _shortcut, _tour, clearance_map, drive,
                      footprint_free, truncate)

MIN_LENGTH_M = 100.0
MAX_LENGTH_M = 600.0
MAX_PASSES = 6
_REUSE_COST = 4.0  # a later pass pays this factor near earlier passes
_REUSE_RADIUS = 0.6  # m
_COARSE = 4  # cells of the ordering grid per side
REVISIT_RADIUS_M = 1.0
REVISIT_AFTER_M = 20.0
_SAMPLE_M = 0.5
_MERGE_M = 2.0


def _coarse_distances(comp: np.ndarray, clearance: np.ndarray, res: float, goal_rc: np.ndarray) -> np.ndarray:
    """(K, K) approximate path costs between goals on a grid `_COARSE` times coarser."""
    k = _COARSE
    h, w = (comp.shape[0] + k - 1) // k, (comp.shape[1] + k - 1) // k
    pad_ok = np.zeros((h * k, w * k), dtype=bool)
    pad_ok[: comp.shape[0], : comp.shape[1]] = comp
    pad_cl = np.zeros(pad_ok.shape)
    pad_cl[: comp.shape[0], : comp.shape[1]] = np.where(comp, clearance, 0.0)
    ok = pad_ok.reshape(h, k, w, k).any(axis=(1, 3))
    cl = pad_cl.reshape(h, k, w, k).max(axis=(1, 3))
    graph, _, idx = _grid_graph(ok, cl, res * k)
    node = idx[goal_rc[:, 0] // k, goal_rc[:, 1] // k]
    return csgraph.dijkstra(graph, indices=node)[:, node]


def _reweighted(graph: sparse.csr_matrix, near_used: np.ndarray) -> sparse.csr_matrix:
    """The graph with edges touching `near_used` nodes costing `_REUSE_COST` times more."""
    g = graph.copy()
    row = np.repeat(np.arange(g.shape[0]), np.diff(g.indptr))
    hit = near_used[row] | near_used[g.indices]
    g.data = np.where(hit, g.data * _REUSE_COST, g.data)
    return g


@numba.njit(cache=True)
def _astar(indptr, indices, data, rows, cols, src, dst, res):
    """Node sequence of a shortest path src -> dst (A*; edge costs are at least their length, so the
    straight-line distance is an admissible heuristic); empty when there is none."""
    n = len(indptr) - 1
    g = np.full(n, np.inf)
    pred = np.full(n, -1, dtype=np.int64)
    done = np.zeros(n, dtype=np.bool_)
    g[src] = 0.0
    heap = [(0.0, src)]
    while heap:
        _, u = heapq.heappop(heap)
        if done[u]:
            continue
        done[u] = True
        if u == dst:
            break
        for k in range(indptr[u], indptr[u + 1]):
            v = np.int64(indices[k])
            cost = g[u] + data[k]
            if cost < g[v]:
                g[v] = cost
                pred[v] = u
                h = res * math.hypot(rows[v] - rows[dst], cols[v] - cols[dst])
                heapq.heappush(heap, (cost + h, v))
    if not done[dst]:
        return np.empty(0, dtype=np.int64)
    m = 1
    v = dst
    while v != src:
        v = pred[v]
        m += 1
    out = np.empty(m, dtype=np.int64)
    v = dst
    for i in range(m - 1, -1, -1):
        out[i] = v
        v = pred[v]
    return out


def _path(graph, rc: tuple[np.ndarray, np.ndarray], a: int, b: int, res: float) -> np.ndarray:
    """Node sequence of a shortest path a -> b on `graph` (nodes at cells `rc`)."""
    seq = _astar(graph.indptr, graph.indices, graph.data, rc[0], rc[1], a, b, res)
    if len(seq) == 0:  # pragma: no cover - the goals lie in one component
        raise InputError("the room goals are not connected in free space")
    return seq


def _pass_order(approx: np.ndarray, previous: list[list[int]], start: int, p: int) -> list[int]:
    """Goal order of pass `p` >= 1, from goal `start`: a tour in which goals next to each other in an
    earlier pass are far apart (so the order and the transits change), run backwards on odd passes."""
    cost = approx.copy()
    far = 2.0 * float(np.max(approx[np.isfinite(approx)]))
    for order in previous:
        for a, b in zip(order, order[1:]):
            cost[a, b] = cost[b, a] = approx[a, b] + far
    tour = _tour(cost, start)[:-1]
    return [tour[0]] + tour[1:][::-1] if p % 2 else tour


def exploration_path(m: OccupancyMap, rooms=(), *, seed: int = 0, robot_radius: float = 0.18, margin: float = 0.1,
                     min_length_m: float = MIN_LENGTH_M, max_length_m: float = MAX_LENGTH_M,
                     max_passes: int = MAX_PASSES) -> tuple[np.ndarray, list[int]]:
    """(K, 2) world vertices of the route (planned until it is `max_length_m` long) and the vertex
    index where each pass starts."""
    clearance = clearance_map(m)
    rng = np.random.default_rng(seed)
    ok = clearance >= robot_radius + margin
    labels, n = ndimage.label(ok)
    if n == 0:
        raise InputError(f"no free space wide enough for a robot of radius {robot_radius} m")
    comp = labels == (1 + int(np.argmax(np.bincount(labels.ravel())[1:])))
    goals = np.asarray(_goals(m, comp, clearance, rooms, rng)[0])
    _, first = np.unique(goals, return_index=True)
    goals = goals[np.sort(first)]
    graph, cells, idx = _grid_graph(comp, clearance, m.resolution)
    node = idx.flat[goals]
    node_rc = tuple(np.asarray(v, dtype=np.int64) for v in np.unravel_index(cells, m.shape))
    if len(node) == 1:
        r, c = np.unravel_index(cells[node[0]], m.shape)
        return m.cell_centers(np.array([r]), np.array([c])), [0]
    goal_rc = np.column_stack(np.unravel_index(goals, m.shape))
    approx = _coarse_distances(comp, clearance, m.resolution, goal_rc)
    tour0 = _tour(approx, int(rng.integers(len(node))))
    used = np.zeros(m.shape, dtype=bool)
    rows_all, cols_all, starts, orders, length, current = [], [], [], [], 0.0, tour0[0]
    g = graph
    for p in range(max_passes):
        order = tour0 if p == 0 else _pass_order(approx, orders, current, p)
        orders.append(order)
        stops = order[1:]
        starts.append(sum(len(r) for r in rows_all))
        pass_rc = []
        for b in stops:
            seq = _path(g, node_rc, node[current], node[b], m.resolution)
            r, c = node_rc[0][seq], node_rc[1][seq]
            pass_rc.append((r, c))
            keep = _shortcut(comp, r.astype(np.int64), c.astype(np.int64))
            rr, cc = r[keep], c[keep]
            length += float(np.hypot(np.diff(rr), np.diff(cc)).sum()) * m.resolution
            if rows_all:
                rr, cc = rr[1:], cc[1:]
            rows_all.append(rr)
            cols_all.append(cc)
            current = b
            if length >= max_length_m:
                break
        for r, c in pass_rc:
            used[r, c] = True
        if length >= max_length_m or (p >= 1 and length >= min_length_m):
            break
        near = ndimage.distance_transform_edt(~used) * m.resolution <= _REUSE_RADIUS
        g = _reweighted(graph, near.ravel()[cells])
    return m.cell_centers(np.concatenate(rows_all), np.concatenate(cols_all)), starts


def plan_route(m: OccupancyMap, rooms=(), *, seed: int = 0, rate_hz: float = 15.0, robot_radius: float = 0.18,
               max_length_m: float | None = None, margin: float = 0.1, z: float = 0.0, source: str = "") -> Trajectory:
    """An exploration Trajectory on map `m`, driven like `planner.plan_trajectory` (0.1 m or 5° per step)."""
    if not rate_hz > 0:
        raise InputError(f"rate_hz must be positive, got {rate_hz}")
    if margin < m.resolution * math.sqrt(0.5):
        raise InputError(f"margin must be at least {m.resolution * math.sqrt(0.5):.3f} m at this map resolution")
    limit = MAX_LENGTH_M if max_length_m is None else min(max_length_m, MAX_LENGTH_M)
    path, _ = exploration_path(m, rooms, seed=seed, robot_radius=robot_radius, margin=margin, max_length_m=limit)
    poses = truncate(drive(path), limit)
    bad = ~footprint_free(m, poses[:, :2], robot_radius)
    if np.any(bad):  # pragma: no cover - the margin rules this out
        raise InputError(f"planned route leaves free space at {int(bad.sum())} poses")
    t = np.arange(len(poses)) / rate_hz
    return Trajectory.from_planar(t, poses, z=z, source=source)


def revisit_mask(xy: np.ndarray, *, radius_m: float = REVISIT_RADIUS_M, after_m: float = REVISIT_AFTER_M,
                 sample_m: float = _SAMPLE_M, samples: bool = False):
    """Travel at samples of the polyline `xy` (N, 2) every `sample_m`, and whether each revisits (see
    the module doc); with `samples`, also the (M, 2) sample points."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
    at = np.arange(0.0, s[-1] + 1e-9, sample_m)
    pts = np.column_stack([np.interp(at, s, xy[:, 0]), np.interp(at, s, xy[:, 1])])
    hit = np.zeros(len(at), dtype=bool)
    lag = int(math.ceil(after_m / sample_m - 1e-9))
    for i in range(lag, len(at)):  # one vectorised distance check per sample
        earlier = pts[: i - lag + 1]
        hit[i] = bool(np.any(np.sum((earlier - pts[i]) ** 2, axis=1) <= radius_m**2))
    return (at, hit, pts) if samples else (at, hit)


def count_revisits(at: np.ndarray, hit: np.ndarray, *, merge_m: float = _MERGE_M) -> int:
    """Maximal runs of revisiting samples, runs less than `merge_m` of travel apart counted once."""
    idx = np.flatnonzero(hit)
    if len(idx) == 0:
        return 0
    gaps = np.diff(at[idx])
    step = at[1] - at[0] if len(at) > 1 else 0.0
    return 1 + int(np.sum(gaps > max(merge_m, step + 1e-9)))


def room_returns(at: np.ndarray, pts: np.ndarray, rooms, *, after_m: float = REVISIT_AFTER_M) -> int:
    """Entries into a room the route left at least `after_m` of travel earlier (samples `pts` at travel `at`)."""
    where = np.full(len(pts), -1)
    for k, room in enumerate(rooms):
        where[room.contains(pts)] = k
    last_in: dict[int, float] = {}  # room -> travel at the route's latest sample in it
    current, count = -1, 0
    for s_i, k in zip(at, where):
        if k < 0:  # in a doorway: still in the room it came from
            continue
        if k != current and k in last_in and s_i - last_in[k] >= after_m:
            count += 1
        last_in[k], current = float(s_i), int(k)
    return count


def route_statistics(traj: Trajectory, rooms=()) -> dict:
    """route_m (path length), revisits and revisit_m (see the module doc)."""
    xy = traj.positions[:, :2]
    at, hit, pts = revisit_mask(xy, samples=True)
    step = at[1] - at[0] if len(at) > 1 else 0.0
    revisits = room_returns(at, pts, rooms) if rooms else count_revisits(at, hit)
    return {"route_m": round(traj.path_length(), 1), "revisits": revisits,
            "revisit_m": round(float(hit.sum() * step), 1)}
