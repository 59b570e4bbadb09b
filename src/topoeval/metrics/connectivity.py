"""Connectivity (docs/methodology.md, "Connectivity"): components without outliers, and coverage of the main component."""

from __future__ import annotations

import math

import numba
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
    labels = edge_components(n, graph.edges)
    sizes = np.bincount(labels)
    first = np.full(len(sizes), n)
    np.minimum.at(first, labels, np.arange(n))
    order = np.lexsort((first, -sizes))
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return rank[labels], sizes[order]


def edge_components(n: int, edges: np.ndarray) -> np.ndarray:
    """(n,) int64: a component label per vertex of the undirected graph with these (E, 2) edges."""
    adj = sparse.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    return csgraph.connected_components(adj, directed=False)[1].astype(np.int64)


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


#: viewpoints swept first to measure what a sweep costs here
SAMPLE = 32
#: a sweep is chosen while the cells all sweeps would look at are at most this many times the region's
#: cells times the distance to the nearest viewpoint (what the per-cell tests walk): about where the two
#: kernels took as long on real, SLAM-like, office and open maps (docs/metrics.md, "Connectivity")
SWEEP_FACTOR = 4.0


def coverage_mask(world: GridWorld, viewpoints: np.ndarray, region_mask: np.ndarray, radius_m: float) -> np.ndarray:
    """(H, W) bool: cells of `region_mask` whose centre is visible from a viewpoint within the radius.

    Two kernels give the same cells: a visibility sweep from each viewpoint (`_kernels.coverage_sweep`),
    whose cost grows with the cells each viewpoint sees, and per-cell tests of the nearest viewpoints
    (`_kernels.coverage_blocks`), whose cost grows with the segments walked. A sweep of a few
    viewpoints measures the first; the cheaper one runs.
    """
    if len(viewpoints) == 0 or not region_mask.any():
        return np.zeros(region_mask.shape, bool)
    pts = world.to_cells(viewpoints)
    h, w = region_mask.shape
    # no cell is farther than the grid's diagonal from a viewpoint that can see it
    radius = min(radius_m / world.map.resolution, math.hypot(h, w) + 2.0)
    region = np.ascontiguousarray(region_mask)
    order, chunks = sweep_chunks(pts, numba.get_num_threads(), h * w)
    if sweep_is_cheaper(world, region, pts, radius, order):
        return k.coverage_sweep(world.raw_blocked, world.raw_clear, region, pts, radius, order, chunks)[0]
    block = 16
    # every viewpoint within the radius of some cell of a tile, nearest to the tile's centre first
    ptr, idx = k.tile_candidates(pts, h, w, block, radius + block * 0.7072)
    return k.coverage_blocks(world.raw_blocked, world.raw_clear, region, pts, radius, block, ptr, idx)


def sweep_is_cheaper(world: GridWorld, region: np.ndarray, pts: np.ndarray, radius: float, order: np.ndarray) -> bool:
    """Would sweeping from every viewpoint cost less than testing cells? Open maps with many
    viewpoints favour the tests (each sweep sees a whole disc), cluttered ones the sweeps."""
    if len(pts) <= SAMPLE:
        return True
    pick = np.ascontiguousarray(order[np.linspace(0, len(pts) - 1, SAMPLE).round().astype(np.int64)])
    _, seen = k.coverage_sweep(world.raw_blocked, world.raw_clear, region, pts, radius, pick,
                               np.array([0, SAMPLE], np.int64))
    cells = float(region.sum())
    nearest = 0.5 * math.sqrt(cells / len(pts))
    return seen / SAMPLE * len(pts) <= SWEEP_FACTOR * cells * max(nearest, 1.0)


def sweep_chunks(pts: np.ndarray, threads: int, cells: int) -> tuple[np.ndarray, np.ndarray]:
    """The viewpoints in tile order (neighbours see the same cells), cut into chunks of about equal
    size: two per thread, fewer when their states (2 bytes a cell each) would take more than 256 MB."""
    tile = np.nan_to_num(np.floor(pts / 32.0), nan=0.0, posinf=1e6, neginf=-1e6).clip(-1e6, 1e6)
    order = np.lexsort((tile[:, 0], tile[:, 1])).astype(np.int64)
    n = max(1, min(2 * threads, len(pts), (128 << 20) // max(cells, 1)))
    return order, np.linspace(0, len(pts), n + 1).round().astype(np.int64)
