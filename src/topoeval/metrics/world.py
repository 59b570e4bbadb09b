"""The ground-truth map prepared for the metrics: blocked cells, free regions, exact shortest paths."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy import ndimage

from ..maps import OccupancyMap
from . import _kernels as k
from . import _pair_search as ps
from . import _visibility as v

#: landmarks for the path searches' lower bounds (`_visibility.landmarks`): none, since with the
#: searches reading only taut edges 16 tied or lost on every map measured (docs/metrics.md)
LANDMARKS = 0

# 4-connectivity: free regions never connect through a diagonal pinch
_FOUR = ndimage.generate_binary_structure(2, 1)


@dataclass(eq=False)
class GridWorld:
    """An occupancy map with the metric-specific view of it.

    blocked: (H, W) uint8, 1 where a path may not go (occupied, unknown unless `unknown_as="free"`,
    and, with inflation, cells whose centre lies within the robot radius of a blocked cell's centre).
    """

    map: OccupancyMap
    unknown_as: str = "occupied"
    inflate_radius: float = 0.0
    _cache: dict = field(default_factory=dict, repr=False)

    @cached_property
    def raw_blocked(self) -> np.ndarray:
        """Blocked cells before inflation (what edges are checked against)."""
        return np.ascontiguousarray(self.map.blocked_mask(self.unknown_as).astype(np.uint8))  # type: ignore[arg-type]

    @cached_property
    def blocked(self) -> np.ndarray:
        """Blocked cells for navigation paths (inflated when asked)."""
        b = self.raw_blocked
        if self.inflate_radius > 0 and b.any():
            dist = ndimage.distance_transform_edt(b == 0) * self.map.resolution
            b = (dist <= self.inflate_radius).astype(np.uint8)
        return np.ascontiguousarray(b)

    @cached_property
    def raw_clear(self) -> np.ndarray:
        return k.clearance(self.raw_blocked)

    @cached_property
    def clear(self) -> np.ndarray:
        return self.raw_clear if self.inflate_radius <= 0 else k.clearance(self.blocked)

    @cached_property
    def regions(self) -> tuple[np.ndarray, int]:
        """Labels (H, W) int32 of 4-connected free regions of `blocked` (0 = blocked), and their count."""
        if self.inflate_radius <= 0:
            return self.raw_regions
        labels, n = ndimage.label(self.blocked == 0, structure=_FOUR)
        return labels.astype(np.int32), int(n)

    @cached_property
    def raw_regions(self) -> tuple[np.ndarray, int]:
        labels, n = ndimage.label(self.raw_blocked == 0, structure=_FOUR)
        return labels.astype(np.int32), int(n)

    def to_cells(self, xy: np.ndarray) -> np.ndarray:
        """(N, 2+) world metres -> (N, 2) float cell coordinates (u = col, v = row)."""
        return np.ascontiguousarray(self.map.world_to_cell_continuous(np.asarray(xy, float)[:, :2]))

    def region_at(self, xy: np.ndarray, raw: bool = False) -> np.ndarray:
        """Region label of the cell under each world point (0 when blocked or outside)."""
        labels = (self.raw_regions if raw else self.regions)[0]
        rc = self.map.world_to_cell(np.asarray(xy, float)[:, :2])
        inside = (rc[:, 0] >= 0) & (rc[:, 0] < labels.shape[0]) & (rc[:, 1] >= 0) & (rc[:, 1] < labels.shape[1])
        out = np.zeros(len(rc), np.int32)
        out[inside] = labels[rc[inside, 0], rc[inside, 1]]
        return out

    def segments_blocked(self, a: np.ndarray, b: np.ndarray, *, inflated: bool = False) -> np.ndarray:
        """(M,) bool: does the world segment a[i]-b[i] leave free space?"""
        if len(a) == 0:
            return np.zeros(0, bool)
        if inflated:
            return k.segments_blocked(self.blocked, self.clear, self.to_cells(a), self.to_cells(b))
        return k.segments_blocked(self.raw_blocked, self.raw_clear, self.to_cells(a), self.to_cells(b))

    # --- exact shortest paths ---------------------------------------------------------------
    def visibility_graph(self, region: int | None = None) -> v.VisibilityGraph:
        """The convex corners touching `region` (all with None) and the visibility graph among them."""
        key = ("vis", region)
        if key not in self._cache:
            mask = None if region is None else self.regions[0] == region
            self._cache[key] = v.VisibilityGraph(self.blocked, self.clear, mask)
        return self._cache[key]

    def shortest_path_lengths(self, starts: np.ndarray, goals: np.ndarray, region: int | None = None) -> np.ndarray:
        """Exact any-angle shortest obstacle-free path lengths (metres; inf when none) between world points."""
        if len(starts) == 0:
            return np.zeros(0)
        vg = self.visibility_graph(region)
        key = ("landmarks", region)
        if key not in self._cache:
            self._cache[key] = ps.landmarks(*vg.csr, LANDMARKS)
        return vg.shortest_paths(self._cache[key], self.to_cells(starts), self.to_cells(goals)) * self.map.resolution
