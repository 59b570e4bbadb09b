"""The visibility graph's edges as index pairs, from the scans and from the all-pairs construction."""

import numpy as np

from topoeval.metrics import _visibility as v


def scan_edges(world):
    """The edges a < b of `world.visibility_graph()` (built by the corners' scans)."""
    vg = world.visibility_graph()
    rows = np.repeat(np.arange(len(vg.corners)), np.diff(vg.indptr))
    return {(int(a), int(b)) for a, b in zip(rows, vg.indices) if a < b}


def all_pair_edges(world):
    """The same edges by testing every pair of corners (`corner_visibility_all_pairs`)."""
    corners, quad = v.convex_corners(world.blocked)
    bits = v.corner_visibility_all_pairs(world.blocked, world.clear, corners, v.bend_octants(world.blocked, corners, quad)[0])
    vis = np.unpackbits(bits, axis=1, count=len(corners), bitorder="little").astype(bool)
    return {(int(a), int(b)) for a, b in zip(*np.nonzero(vis))}
