"""Safety (docs/methodology.md, "Safety"): the share of edges whose segment crosses an obstacle cell."""

from __future__ import annotations

import numpy as np

from .world import GridWorld


def edges_blocked(world: GridWorld, positions: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """(M,) bool: does edge (u, v) cross a blocked cell of the (uninflated) map?

    Exact supercover semantics: any cell the segment passes through counts, not a Bresenham line;
    touching an obstacle's side or a single corner does not (see `_kernels`).
    """
    if len(edges) == 0:
        return np.zeros(0, bool)
    return world.segments_blocked(positions[edges[:, 0], :2], positions[edges[:, 1], :2])
