"""Ground-truth trajectories: a closed tour through every room, driven like the paper's agent.

The planner works on the scene's ground-truth map with obstacles inflated by the robot's radius plus
a margin. Each room gets a goal (the point of its floor farthest from obstacles; large rooms get a
few), the goals are ordered into a closed tour (seeded nearest-neighbour start, then 2-opt on path
lengths), and consecutive goals are joined by shortest grid paths that prefer the middle of
corridors, then straightened where the inflated map allows. The tour returns to its start, so the
trajectory revisits places and closes a loop.

Motion follows the agent of Muravyev et al. (IEEE Access, 2023): at each step it either moves forward
at most 0.1 m or turns at most 5°, at 15 Hz. Steps along a segment are equal (a 0.93 m segment takes
ten 0.093 m steps), so the path goes exactly through the planned vertices and never cuts a corner.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from scipy import ndimage, sparse
from scipy.sparse import csgraph

from ..errors import InputError
from ..maps import FREE, OccupancyMap
from ..trajectory import Trajectory

_PREFERRED_CLEARANCE = 0.6  # m: paths pay extra for running closer than this to obstacles
_CLEARANCE_WEIGHT = 3.0
_GOAL_SPACING = 4.0  # m between goals in a large room or a scene without rooms


def clearance_map(m: OccupancyMap) -> np.ndarray:
    """(H, W) metres from each cell centre to the nearest non-free cell (to its square, a lower bound)."""
    d = ndimage.distance_transform_edt(m.grid == FREE) * m.resolution
    return np.maximum(d - m.resolution * math.sqrt(0.5), 0.0)


def footprint_free(m: OccupancyMap, xy: np.ndarray, radius: float) -> np.ndarray:
    """Boolean (N,): whether a disc of `radius` (m) at each world point touches only free cells."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    uv = m.world_to_cell_continuous(xy)  # (col, row) continuous
    k = int(math.ceil(radius / m.resolution)) + 1
    off = np.arange(-k, k + 1)
    base = np.floor(uv).astype(np.int64)
    ok = np.ones(len(xy), dtype=bool)
    for dr in off:  # loop over the few window offsets, vectorised over the points
        for dc in off:
            c = base[:, 0] + dc
            r = base[:, 1] + dr
            # distance from the point to the cell's square, in cells
            gx = np.maximum(np.maximum(c - uv[:, 0], uv[:, 0] - (c + 1)), 0.0)
            gy = np.maximum(np.maximum(r - uv[:, 1], uv[:, 1] - (r + 1)), 0.0)
            near = np.hypot(gx, gy) * m.resolution < radius
            inside = (r >= 0) & (r < m.height) & (c >= 0) & (c < m.width)
            free = np.zeros(len(xy), dtype=bool)
            free[inside] = m.grid[r[inside], c[inside]] == FREE
            ok &= ~near | free
    return ok


@numba.njit(cache=True)
def _walk_back(pred, src, dst):
    """Node sequence src -> dst from a Dijkstra predecessor row."""
    n = 0
    v = dst
    while v != src and v >= 0:
        n += 1
        v = pred[v]
    out = np.empty(n + 1, dtype=np.int64)
    v = dst
    for i in range(n, -1, -1):
        out[i] = v
        v = pred[v] if v != src else v
    return out


@numba.njit(cache=True)
def _visible(ok, r0, c0, r1, c1):
    """True when the segment between two cell centres crosses only `ok` cells (sampled at 1/4 cell)."""
    n = int(max(abs(r1 - r0), abs(c1 - c0)) * 4) + 1
    for i in range(n + 1):
        t = i / n
        r = r0 + 0.5 + t * (r1 - r0)
        c = c0 + 0.5 + t * (c1 - c0)
        # a sample on a cell boundary must be clear on both sides
        ra, rb = int(np.floor(r - 1e-9)), int(np.floor(r + 1e-9))
        ca, cb = int(np.floor(c - 1e-9)), int(np.floor(c + 1e-9))
        if not (ok[ra, ca] and ok[ra, cb] and ok[rb, ca] and ok[rb, cb]):
            return False
    return True


@numba.njit(cache=True)
def _shortcut(ok, rows, cols):
    """Indices of a straightened path: from each kept vertex, jump to the farthest visible one."""
    n = len(rows)
    keep = np.empty(n, dtype=np.int64)
    m = 0
    i = 0
    keep[m] = 0
    m += 1
    while i < n - 1:
        j = i + 1
        k = j
        while k < n and _visible(ok, rows[i], cols[i], rows[k], cols[k]):
            j = k
            k += 1
        keep[m] = j
        m += 1
        i = j
    return keep[:m]


def _grid_graph(ok: np.ndarray, clearance: np.ndarray, res: float):
    """8-connected graph over `ok` cells (no corner cutting); edge cost = length x clearance penalty."""
    h, w = ok.shape
    idx = np.full(ok.shape, -1, dtype=np.int64)
    cells = np.flatnonzero(ok)
    idx.flat[cells] = np.arange(len(cells))
    penalty = 1.0 + _CLEARANCE_WEIGHT * np.clip((_PREFERRED_CLEARANCE - clearance) / _PREFERRED_CLEARANCE, 0, 1)
    src, dst, cost = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        c0, c1 = max(0, -dc), w - max(0, dc)
        pair = ok[: h - dr, c0:c1] & ok[dr:, c0 + dc: c1 + dc]
        if dr and dc:  # a diagonal step needs both side cells clear
            pair &= ok[dr:, c0:c1] & ok[: h - dr, c0 + dc: c1 + dc]
        rs, cs = np.nonzero(pair)
        cs = cs + c0
        length = res * math.hypot(dr, dc)
        src.append(idx[rs, cs])
        dst.append(idx[rs + dr, cs + dc])
        cost.append(length * 0.5 * (penalty[rs, cs] + penalty[rs + dr, cs + dc]))
    src, dst, cost = np.concatenate(src), np.concatenate(dst), np.concatenate(cost)
    g = sparse.coo_matrix((np.r_[cost, cost], (np.r_[src, dst], np.r_[dst, src])), shape=(len(cells), len(cells)))
    return g.tocsr(), cells, idx


def _farthest_points(xy: np.ndarray, start: int, spacing: float, limit: int) -> list[int]:
    chosen = [start]
    d = np.linalg.norm(xy - xy[start], axis=1)
    while len(chosen) < limit and d.max() > spacing:
        k = int(np.argmax(d))
        chosen.append(k)
        d = np.minimum(d, np.linalg.norm(xy - xy[k], axis=1))
    return chosen


def _goals(m: OccupancyMap, comp: np.ndarray, clearance: np.ndarray, rooms, rng) -> tuple[list[int], list[str]]:
    """Flat cell indices of the goals (in `comp`) and the room each serves; raises when a room has none."""
    rows, cols = np.nonzero(comp)
    xy = m.cell_centers(rows, cols)
    flat = rows * m.width + cols
    cl = clearance[rows, cols]
    goals, owners, missing = [], [], []
    if not rooms:
        start = int(np.argmax(cl))
        for k in _farthest_points(xy, start, _GOAL_SPACING, 200):
            goals.append(int(flat[k]))
            owners.append("")
        return goals, owners
    for room in rooms:
        x0, y0, x1, y1 = room.bounds  # test only the cells in the room's bounding box
        near = np.flatnonzero((xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1))
        inside = near[room.contains(xy[near])]
        if len(inside) == 0:
            missing.append(room.name)
            continue
        best = cl[inside].max()
        top = inside[cl[inside] >= 0.9 * best]
        first = int(top[rng.integers(len(top))])
        n_extra = int(room.area // (_GOAL_SPACING**2 * 2))
        local = _farthest_points(xy[inside], int(np.flatnonzero(inside == first)[0]), _GOAL_SPACING, 1 + n_extra)
        for k in local:
            goals.append(int(flat[inside[k]]))
            owners.append(room.name)
    if missing:
        raise InputError(f"no room for the robot to reach in: {', '.join(missing)}")
    return goals, owners


def _tour(dist: np.ndarray, start: int) -> list[int]:
    """A closed tour over all goals: nearest neighbour from `start`, then 2-opt."""
    k = len(dist)
    order, left = [start], set(range(k)) - {start}
    while left:
        last = order[-1]
        nxt = min(left, key=lambda j: (dist[last, j], j))
        order.append(nxt)
        left.remove(nxt)
    improved = True
    while improved and k > 3:
        improved = False
        for i in range(1, k - 1):
            for j in range(i + 1, k):
                a, b, c, d = order[i - 1], order[i], order[j], order[(j + 1) % k]
                if dist[a, c] + dist[b, d] < dist[a, b] + dist[c, d] - 1e-9:
                    order[i:j + 1] = order[i:j + 1][::-1]
                    improved = True
    return order + [start]


def plan_path(
    m: OccupancyMap, rooms=(), *, seed: int = 0, robot_radius: float = 0.18, margin: float = 0.1
) -> np.ndarray:
    """(K, 2) world vertices of a closed tour through every room (or over the whole free space when no rooms)."""
    clearance = clearance_map(m)
    rng = np.random.default_rng(seed)
    need = robot_radius + margin
    ok = clearance >= need
    labels, n = ndimage.label(ok)  # 4-connected, as the graph joins diagonal cells only when a side cell is clear
    if n == 0:
        raise InputError(f"no free space wide enough for a robot of radius {robot_radius} m")
    sizes = np.bincount(labels.ravel())[1:]
    comp = labels == (1 + int(np.argmax(sizes)))
    goals, _ = _goals(m, comp, clearance, rooms, rng)
    graph, cells, idx = _grid_graph(comp, clearance, m.resolution)
    node = idx.flat[np.asarray(goals)]
    _, first = np.unique(node, return_index=True)  # two rooms may share a goal cell
    node = node[np.sort(first)]
    if len(node) == 1:
        r, c = np.unravel_index(cells[node[0]], m.shape)
        return m.cell_centers(np.array([r]), np.array([c]))
    dist, pred = csgraph.dijkstra(graph, indices=node, return_predecessors=True)
    sub = dist[:, node]
    if not np.all(np.isfinite(sub)):
        raise InputError("the room goals are not connected in free space")
    order = _tour(sub, int(rng.integers(len(node))))
    rows_all, cols_all = [], []
    for a, b in zip(order, order[1:]):
        seq = _walk_back(pred[a], node[a], node[b])
        r, c = np.unravel_index(cells[seq], m.shape)
        keep = _shortcut(comp, r.astype(np.int64), c.astype(np.int64))
        rows_all.append(r[keep] if not rows_all else r[keep][1:])
        cols_all.append(c[keep] if not cols_all else c[keep][1:])
    return m.cell_centers(np.concatenate(rows_all), np.concatenate(cols_all))


def drive(path: np.ndarray, *, step_m: float = 0.1, turn_deg: float = 5.0) -> np.ndarray:
    """(N, 3) poses (x, y, yaw) of the agent following the polyline `path` (K, 2): each step turns at
    most `turn_deg` or moves at most `step_m`, in equal steps per turn and per segment."""
    p = np.asarray(path, dtype=float).reshape(-1, 2)
    seg = np.diff(p, axis=0)
    length = np.linalg.norm(seg, axis=1)
    p = np.vstack([p[:1], p[1:][length > 1e-9]])
    seg = np.diff(p, axis=0)
    length = np.linalg.norm(seg, axis=1)
    if len(seg) == 0:
        return np.array([[p[0, 0], p[0, 1], 0.0]])
    heading = np.arctan2(seg[:, 1], seg[:, 0])
    turn = np.radians(turn_deg)
    out = [np.array([[p[0, 0], p[0, 1], heading[0]]])]
    yaw = heading[0]
    for i in range(len(seg)):  # a loop over the path's segments, each expanded in NumPy
        delta = (heading[i] - yaw + np.pi) % (2 * np.pi) - np.pi
        nt = int(math.ceil(abs(delta) / turn - 1e-9))
        if nt:
            k = np.arange(1, nt + 1)
            out.append(np.column_stack([np.full(nt, p[i, 0]), np.full(nt, p[i, 1]), yaw + delta * k / nt]))
        yaw = yaw + delta
        nf = int(math.ceil(length[i] / step_m - 1e-9))
        k = np.arange(1, nf + 1)[:, None] / nf
        xy = p[i] + k * seg[i]
        out.append(np.column_stack([xy, np.full(nf, yaw)]))
    poses = np.vstack(out)
    poses[:, 2] = (poses[:, 2] + np.pi) % (2 * np.pi) - np.pi
    return poses


def truncate(poses: np.ndarray, max_length_m: float | None) -> np.ndarray:
    """The poses up to the one where the travelled distance first reaches `max_length_m`."""
    if max_length_m is None:
        return poses
    if not max_length_m > 0:
        raise InputError(f"max_length_m must be positive, got {max_length_m}")
    travelled = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(poses[:, :2], axis=0), axis=1))])
    end = int(np.searchsorted(travelled, max_length_m - 1e-9)) + 1
    return poses[:end]


def plan_trajectory(
    m: OccupancyMap, rooms=(), *, seed: int = 0, rate_hz: float = 15.0, robot_radius: float = 0.18,
    max_length_m: float | None = None, margin: float = 0.1, step_m: float = 0.1, turn_deg: float = 5.0,
    z: float = 0.0, source: str = "",
) -> Trajectory:
    """A ground-truth Trajectory on map `m` (timestamps from 0 at `rate_hz`; positions z = `z`)."""
    if not rate_hz > 0:
        raise InputError(f"rate_hz must be positive, got {rate_hz}")
    if margin < m.resolution * math.sqrt(0.5):
        raise InputError(f"margin must be at least {m.resolution * math.sqrt(0.5):.3f} m at this map resolution")
    path = plan_path(m, rooms, seed=seed, robot_radius=robot_radius, margin=margin)
    poses = truncate(drive(path, step_m=step_m, turn_deg=turn_deg), max_length_m)
    bad = ~footprint_free(m, poses[:, :2], robot_radius)
    if np.any(bad):  # pragma: no cover - the margin rules this out
        raise InputError(f"planned trajectory leaves free space at {int(bad.sum())} poses")
    t = np.arange(len(poses)) / rate_hz
    return Trajectory.from_planar(t, poses, z=z, source=source)
