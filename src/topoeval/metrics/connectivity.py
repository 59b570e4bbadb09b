"""Connectivity (docs/methodology.md, "Connectivity"): components without outliers, and coverage of the main component."""

from __future__ import annotations

import math

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

from ..graph import TopoGraph
from . import _kernels as k
from .world import GridWorld


def component_labels(graph: TopoGraph) -> tuple[np.ndarray, np.ndarray]:
    """Component label (N,) of each vertex and the size of each component, largest first.

    Labels are renumbered so that 0 is the largest component (ties: the one holding the lowest
    vertex index), 1 the next, and so on.
    """
    n = graph.num_vertices
    if n == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    e = graph.edges
    adj = sparse.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
    _, labels = csgraph.connected_components(adj, directed=False)
    sizes = np.bincount(labels)
    first = np.full(len(sizes), n)
    np.minimum.at(first, labels, np.arange(n))
    order = np.lexsort((first, -sizes))
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return rank[labels], sizes[order]


def count_components(sizes: np.ndarray, min_size: int) -> int:
    """Components with at least `min_size` vertices (the paper drops those of 3 or fewer)."""
    return int(np.sum(sizes >= min_size))


def trajectory_regions(world: GridWorld, gt_positions: np.ndarray | None) -> np.ndarray:
    """Labels of the free regions the ground-truth trajectory passes through (raw, uninflated map).

    Without a trajectory: the largest free region.
    """
    labels, n = world.raw_regions
    if n == 0:
        return np.zeros(0, np.int32)
    if gt_positions is not None and len(gt_positions):
        ids = np.unique(world.region_at(gt_positions, raw=True))
        ids = ids[ids > 0]
        if len(ids):
            return ids
    sizes = np.bincount(labels.ravel())[1:]
    return np.array([int(np.argmax(sizes)) + 1], np.int32)


def coverage_mask(world: GridWorld, viewpoints: np.ndarray, region_mask: np.ndarray, radius_m: float) -> np.ndarray:
    """(H, W) bool: cells of `region_mask` whose centre is visible from a viewpoint within the radius."""
    if len(viewpoints) == 0 or not region_mask.any():
        return np.zeros(region_mask.shape, bool)
    pts = world.to_cells(viewpoints)
    block = 16
    h, w = region_mask.shape
    # no cell is farther than the grid's diagonal from a viewpoint that can see it
    radius = min(radius_m / world.map.resolution, math.hypot(h, w) + 2.0)
    # every viewpoint within the radius of some cell of a tile, nearest to the tile's centre first
    ptr, idx = k.tile_candidates(pts, h, w, block, radius + block * 0.7072)
    return k.coverage_blocks(world.raw_blocked, world.raw_clear, np.ascontiguousarray(region_mask), pts, radius,
                             block, ptr, idx)
