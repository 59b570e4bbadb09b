"""Navigation (SPEC §4.4): Success and SPL of graph paths between random start-goal pairs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph
from scipy.spatial import cKDTree

from .world import GridWorld

REASONS = ("empty_graph", "no_path", "path_blocked", "unreachable_goal")


@dataclass(frozen=True)
class NavPairs:
    """Start and goal points (N, 2) in world metres, with their true shortest path lengths (N,)."""

    starts: np.ndarray
    goals: np.ndarray
    gt_lengths: np.ndarray
    region_cells: int


def sample_pairs(world: GridWorld, n: int, seed: int, gt_positions: np.ndarray | None) -> NavPairs:
    """`n` start-goal pairs at the centres of distinct random free cells of one free region.

    The region is the one (of the map used for paths, inflated or not) holding most ground-truth
    poses, or the largest one without a trajectory. Cached on the world per (n, seed).
    """
    key = ("pairs", n, seed, None if gt_positions is None else gt_positions.tobytes())
    if key in world._cache:
        return world._cache[key]
    labels, count = world.regions
    region = 0
    if count:
        if gt_positions is not None and len(gt_positions):
            ids = world.region_at(gt_positions)
            ids = ids[ids > 0]
            if len(ids):
                region = int(np.bincount(ids).argmax())
        if region == 0:
            region = int(np.bincount(labels.ravel())[1:].argmax()) + 1
    cells = np.argwhere(labels == region) if region else np.zeros((0, 2), np.int64)
    if n == 0 or len(cells) < 2:
        empty = np.zeros((0, 2))
        pairs = NavPairs(empty, empty, np.zeros(0), len(cells))
    else:
        rng = np.random.default_rng(seed)
        a = rng.integers(0, len(cells), n)
        b = rng.integers(0, len(cells) - 1, n)
        b = np.where(b >= a, b + 1, b)  # a different cell than the start
        starts = world.map.cell_centers(cells[a, 0], cells[a, 1])
        goals = world.map.cell_centers(cells[b, 0], cells[b, 1])
        lengths = world.shortest_path_lengths(starts, goals, region)
        pairs = NavPairs(starts, goals, lengths, len(cells))
    world._cache[key] = pairs
    return pairs


@dataclass(frozen=True)
class NavOutcome:
    success: np.ndarray  # (N,) bool
    spl: np.ndarray  # (N,) float
    success_strict: np.ndarray
    spl_strict: np.ndarray
    reason: np.ndarray  # (N,) object: None or one of REASONS
    strict_reason: np.ndarray  # (N,) object: None, a REASON, or "leg_blocked"
    start_vertex: np.ndarray  # (N,) int, -1 when none
    goal_vertex: np.ndarray
    graph_lengths: np.ndarray  # (N,) metres along the graph path, inf when none
    blocked_edge: np.ndarray  # (N,) int edge index of the first blocked path edge, -1 when none


def navigate(
    world: GridWorld, positions: np.ndarray, edges: np.ndarray, edge_blocked: np.ndarray, pairs: NavPairs
) -> NavOutcome:
    """Score each pair: nearest vertices u, v; shortest graph path u-v; is every path edge free?

    `edge_blocked` is the per-edge result on the map used for paths (inflated when asked).
    """
    n = len(pairs.starts)
    nv = len(positions)
    success = np.zeros(n, bool)
    spl = np.zeros(n)
    reason = np.full(n, None, object)
    su = np.full(n, -1, np.int64)
    gv = np.full(n, -1, np.int64)
    glen = np.full(n, np.inf)
    bedge = np.full(n, -1, np.int64)
    if n == 0:
        return NavOutcome(success, spl, success.copy(), spl.copy(), reason, reason.copy(), su, gv, glen, bedge)
    if nv == 0:
        reason[:] = "empty_graph"
        return NavOutcome(success, spl, success.copy(), spl.copy(), reason, reason.copy(), su, gv, glen, bedge)
    xy = positions[:, :2]
    tree = cKDTree(xy)
    d_s, su = tree.query(pairs.starts)
    d_g, gv = tree.query(pairs.goals)
    lengths = np.linalg.norm(xy[edges[:, 0]] - xy[edges[:, 1]], axis=1) if len(edges) else np.zeros(0)
    # +1 keeps zero-length edges as edges; the index is recovered from the data
    eid = sparse.coo_matrix((np.r_[np.arange(len(edges)), np.arange(len(edges))] + 1,
                             (np.r_[edges[:, 0], edges[:, 1]], np.r_[edges[:, 1], edges[:, 0]])),
                            shape=(nv, nv)).tocsr()
    adj = sparse.coo_matrix((np.r_[lengths, lengths] + 1e-12,
                             (np.r_[edges[:, 0], edges[:, 1]], np.r_[edges[:, 1], edges[:, 0]])),
                            shape=(nv, nv)).tocsr()
    sources = np.unique(su)
    row_of = {int(s): i for i, s in enumerate(sources)}
    chunk = max(1, int(2e7 // max(nv, 1)))  # bound the (sources x vertices) matrices to ~160 MB
    for c0 in range(0, len(sources), chunk):
        src = sources[c0:c0 + chunk]
        dist, pred = csgraph.dijkstra(adj, directed=False, indices=src, return_predecessors=True)
        for i in np.flatnonzero(np.isin(su, src)):
            row = row_of[int(su[i])] - c0
            u, v = int(su[i]), int(gv[i])
            if not np.isfinite(pairs.gt_lengths[i]):
                reason[i] = "unreachable_goal"
                continue
            if not np.isfinite(dist[row, v]):
                reason[i] = "no_path"
                continue
            glen[i] = dist[row, v]  # each hop carries +1e-12: negligible
            node = v
            while node != u:
                prev = int(pred[row, node])
                e = int(eid[prev, node]) - 1
                if edge_blocked[e]:
                    bedge[i] = e
                    break
                node = prev
            if bedge[i] >= 0:
                reason[i] = "path_blocked"
                continue
            success[i] = True
            total = d_s[i] + glen[i] + d_g[i]
            gt = pairs.gt_lengths[i]
            spl[i] = gt / max(gt, total)
    # strict: the legs start -> u and v -> goal must be straight and free too
    legs_free = ~world.segments_blocked(pairs.starts, xy[su], inflated=True) & \
        ~world.segments_blocked(xy[gv], pairs.goals, inflated=True)
    success_strict = success & legs_free
    spl_strict = np.where(legs_free, spl, 0.0)
    strict_reason = reason.copy()
    strict_reason[success & ~legs_free] = "leg_blocked"
    return NavOutcome(success, spl, success_strict, spl_strict, reason, strict_reason, su, gv, glen, bedge)
