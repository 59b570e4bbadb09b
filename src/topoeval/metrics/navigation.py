"""Navigation (SPEC §4.4): Success and SPL of graph paths between random start-goal pairs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from . import _kernels as k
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
    reason = np.full(n, None, object)
    if n == 0 or nv == 0:
        reason[:] = "empty_graph"
        none, zero, fail = np.full(n, -1, np.int64), np.zeros(n), np.zeros(n, bool)
        return NavOutcome(fail, zero, fail, zero, reason, reason.copy(), none, none, np.full(n, np.inf), none)
    xy = positions[:, :2]
    tree = cKDTree(xy)
    d_s, su = tree.query(pairs.starts)
    d_g, gv = tree.query(pairs.goals)
    lengths = np.linalg.norm(xy[edges[:, 0]] - xy[edges[:, 1]], axis=1) if len(edges) else np.zeros(0)
    rows = np.r_[edges[:, 0], edges[:, 1]].astype(np.int64)
    cols = np.r_[edges[:, 1], edges[:, 0]].astype(np.int64)
    ids = np.r_[np.arange(len(edges)), np.arange(len(edges))].astype(np.int64)
    order = np.argsort(rows, kind="stable")
    indptr = np.searchsorted(rows[order], np.arange(nv + 1)).astype(np.int64)
    glen, bedge = k.graph_paths(indptr, cols[order], np.r_[lengths, lengths][order], ids[order],
                                np.ascontiguousarray(xy), np.ascontiguousarray(edge_blocked, dtype=np.bool_),
                                su.astype(np.int64), gv.astype(np.int64))
    gt = pairs.gt_lengths
    reason[~np.isfinite(glen)] = "no_path"
    reason[bedge >= 0] = "path_blocked"
    reason[~np.isfinite(gt)] = "unreachable_goal"
    success = np.array([r is None for r in reason], dtype=bool)
    spl = np.zeros(n)
    total = d_s[success] + glen[success] + d_g[success]
    spl[success] = gt[success] / np.maximum(gt[success], total)
    # strict: the legs start -> u and v -> goal must be straight and free too
    legs_free = ~world.segments_blocked(pairs.starts, xy[su], inflated=True) & \
        ~world.segments_blocked(xy[gv], pairs.goals, inflated=True)
    success_strict = success & legs_free
    spl_strict = np.where(legs_free, spl, 0.0)
    strict_reason = reason.copy()
    strict_reason[success & ~legs_free] = "leg_blocked"
    return NavOutcome(success, spl, success_strict, spl_strict, reason, strict_reason, su, gv, glen, bedge)
