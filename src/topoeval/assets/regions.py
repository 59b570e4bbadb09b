"""Connected free regions of a map, and which of them a graph's vertices lie in."""

from __future__ import annotations

import warnings

import numpy as np

from ..maps import FREE, OccupancyMap

MIN_REGION_AREA = 0.25  # m^2: smaller free regions are slivers, not counted


class RegionWarning(UserWarning):
    """A map whose free space is split, where one connected floor was expected."""


def free_regions(occ: OccupancyMap, *, min_area: float = MIN_REGION_AREA) -> tuple[np.ndarray, list[float]]:
    """Connected free regions of a map (4-connected cells): an (H, W) int32 label grid (0: not in a
    region of at least `min_area` m^2; 1..K the regions, largest first) and their areas in m^2."""
    from scipy import ndimage

    labels, n = ndimage.label(occ.grid == FREE)
    areas = np.bincount(labels.ravel(), minlength=n + 1)[1:] * occ.resolution**2
    order = [k + 1 for k in np.argsort(-areas, kind="stable") if areas[k] >= min_area]
    relabel = np.zeros(n + 1, np.int32)
    relabel[order] = np.arange(1, len(order) + 1)
    return relabel[labels], [float(areas[k - 1]) for k in order]


def vertex_regions(occ: OccupancyMap, positions: np.ndarray, *, min_area: float = MIN_REGION_AREA) -> np.ndarray:
    """(N,) free region (as numbered by `free_regions`) of each (x, y) position; 0 when it is on no
    free region (a wall, unknown space, outside the map)."""
    labels, _ = free_regions(occ, min_area=min_area)
    xy = np.atleast_2d(np.asarray(positions, float))[:, :2]
    rc = occ.world_to_cell(xy)
    h, w = labels.shape
    inside = (rc[:, 0] >= 0) & (rc[:, 0] < h) & (rc[:, 1] >= 0) & (rc[:, 1] < w)
    out = np.zeros(len(xy), np.int32)
    out[inside] = labels[rc[inside, 0], rc[inside, 1]]
    return out


def warn_if_split(occ: OccupancyMap, positions: np.ndarray, source: str = "") -> int:
    """Warn (`RegionWarning`) when the vertices at `positions` lie in several free regions of the map:
    a navigable graph on a split map, e.g. rooms whose doorways stayed walls. Returns the count."""
    regions = vertex_regions(occ, positions)
    used, counts = np.unique(regions[regions > 0], return_counts=True)
    if len(used) > 1:
        parts = ", ".join(f"{c} in region {r}" for r, c in zip(used, counts))
        warnings.warn(f"{source or occ.source}: the graph's vertices lie in {len(used)} separate free regions of "
                      f"the map ({parts}); paths between them count as impossible", RegionWarning, stacklevel=2)
    return int(len(used))
