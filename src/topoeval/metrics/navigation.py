"""Navigation (docs/methodology.md, "Navigation"): Success and SPL of graph paths between random start-goal pairs."""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from scipy.spatial import cKDTree

from . import _kernels as k
from .connectivity import edge_components
from .world import GridWorld

REASONS = ("empty_graph", "no_path", "path_blocked", "unreachable_goal")


@dataclass(frozen=True)
class NavPairs:
    """Start and goal points (N, 2) in world metres, with their true shortest path lengths (N,)."""

    starts: np.ndarray
    goals: np.ndarray
    gt_lengths: np.ndarray
    region_cells: int


def draw_pairs(world: GridWorld, labels: np.ndarray, n: int, seed: int) -> NavPairs:
    """`n` start-goal pairs at the centres of two distinct random free cells of one free region
    (labels of `world.regions`, the map used for paths), with their exact shortest path lengths.

    With one label, both cells are drawn from that region. With several, the start is drawn from
    all their cells and the goal from the start's region (regions of one cell are left out).
    """
    grid = world.regions[0]
    labels = np.asarray(labels, np.int64)
    if len(labels) == 1:
        cells = np.argwhere(grid == labels[0]) if labels[0] > 0 else np.zeros((0, 2), np.int64)
        if n == 0 or len(cells) < 2:
            empty = np.zeros((0, 2))
            return NavPairs(empty, empty, np.zeros(0), len(cells))
        rng = np.random.default_rng(seed)
        a = rng.integers(0, len(cells), n)
        b = rng.integers(0, len(cells) - 1, n)
        b = np.where(b >= a, b + 1, b)  # a different cell than the start
        starts = world.map.cell_centers(cells[a, 0], cells[a, 1])
        goals = world.map.cell_centers(cells[b, 0], cells[b, 1])
        return NavPairs(starts, goals, world.shortest_path_lengths(starts, goals, int(labels[0])), len(cells))
    sizes = np.bincount(grid.ravel(), minlength=int(grid.max()) + 1)
    keep = labels[(labels > 0) & (sizes[np.clip(labels, 0, None)] >= 2)] if len(labels) else labels
    mask = np.isin(grid, keep)
    cells = np.argwhere(mask)
    if n == 0 or len(cells) < 2:
        empty = np.zeros((0, 2))
        return NavPairs(empty, empty, np.zeros(0), len(cells))
    lab = grid[cells[:, 0], cells[:, 1]]
    order = np.argsort(lab, kind="stable")  # the cells of each region, contiguous
    first = np.searchsorted(lab[order], lab)  # where each cell's region begins in `order`
    rank = np.empty(len(cells), np.int64)
    rank[order] = np.arange(len(cells)) - np.searchsorted(lab[order], lab[order])
    rng = np.random.default_rng(seed)
    a = rng.integers(0, len(cells), n)
    size = sizes[lab[a]]
    b = rng.integers(0, size - 1)
    b = np.where(b >= rank[a], b + 1, b)
    b = order[first[a] + b]
    starts = world.map.cell_centers(cells[a, 0], cells[a, 1])
    goals = world.map.cell_centers(cells[b, 0], cells[b, 1])
    return NavPairs(starts, goals, world.shortest_path_lengths(starts, goals), len(cells))


def sample_pairs(world: GridWorld, n: int, seed: int, gt_positions: np.ndarray | None) -> NavPairs:
    """`n` pairs in the region holding most ground-truth poses (the largest without them), as
    `evaluate` draws them with region=auto."""
    from .ground_truth import select_regions

    return draw_pairs(world, select_regions(world, "auto", gt_positions)[1], n, seed)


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
    # pairs in two components fail without a search (on a fragmented graph, a search of all of u's)
    component = edge_components(nv, edges.reshape(-1, 2))
    glen, bedge = k.graph_paths(indptr, cols[order], np.r_[lengths, lengths][order], ids[order],
                                np.ascontiguousarray(xy), np.ascontiguousarray(edge_blocked, dtype=np.bool_),
                                su.astype(np.int64), gv.astype(np.int64), component,
                                max(1, min(n, 4 * numba.get_num_threads())))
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
