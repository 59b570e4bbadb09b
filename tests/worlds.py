"""Tiny hand-made worlds whose metric values are worked out by hand in the tests."""

import numpy as np

from topoeval.maps import OccupancyMap


def corridor() -> OccupancyMap:
    """3 x 10 cells of 1 m: a free corridor (row 1) between two walls (rows 0 and 2)."""
    g = np.ones((3, 10), np.uint8)
    g[1] = 0
    return OccupancyMap(g, 1.0)


def two_rooms() -> OccupancyMap:
    """5 x 11 cells of 1 m: rooms x in [0, 5] and [6, 11], a wall at x in [5, 6], door cell (2, 5).
    The grid's outside counts as wall."""
    g = np.zeros((5, 11), np.uint8)
    g[:, 5] = 1
    g[2, 5] = 0
    return OccupancyMap(g, 1.0)


def l_hall() -> OccupancyMap:
    """6 x 6 cells of 1 m: free where x < 2 or y < 2 (an L), the block x, y in [2, 6] occupied."""
    g = np.zeros((6, 6), np.uint8)
    g[2:, 2:] = 1
    return OccupancyMap(g, 1.0)


def jagged_walls(rng: np.random.Generator, h: int, w: int) -> np.ndarray:
    """(h, w) uint8: an empty room whose wall cells are each pushed in by 0-2 cells, as in a SLAM map."""
    g = np.zeros((h, w), np.uint8)
    for c in range(w):
        g[: 1 + rng.integers(0, 3), c] = 1
        g[h - 1 - rng.integers(0, 3):, c] = 1
    for r in range(h):
        g[r, : 1 + rng.integers(0, 3)] = 1
        g[r, w - 1 - rng.integers(0, 3):] = 1
    return g
