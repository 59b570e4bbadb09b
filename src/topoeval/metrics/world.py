"""The ground-truth map prepared for the metrics: blocked cells, free regions, exact shortest paths."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy import ndimage, sparse

from ..maps import OccupancyMap
from . import _kernels as k
from . import _visibility as v

# 4-connectivity: free regions never connect through a diagonal pinch
#: landmarks for the path searches' lower bounds (`_visibility.landmarks`)
LANDMARKS = 16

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
    def visibility_graph(self, region: int | None = None):
        """Convex corners (C, 2) in cells, their quadrants, what their scans read, and the
        visibility graph among them (CSR), for the corners touching `region` (all with None)."""
        key = ("vis", region)
        if key not in self._cache:
            mask = None if region is None else self.regions[0] == region
            corners, quad = v.convex_corners(self.blocked, mask)
            live = v.live_sides(self.blocked, corners, quad)
            idx = v.scan_index(self.blocked, corners)
            n = len(corners)
            if n:
                cap = 32
                nb, count = v.corner_neighbours(self.blocked, self.clear, idx, corners, live, cap)
                keep = np.arange(cap)[None, :] < np.minimum(count, cap)[:, None]
                a = np.repeat(np.arange(n), np.minimum(count, cap))
                b = nb[keep].astype(np.int64)
                over = np.flatnonzero(count > cap)
                if len(over):
                    extra = [v.corner_neighbours_of(self.blocked, self.clear, idx, corners, live, int(i),
                                                 int(count[i]))
                             for i in over]
                    a = np.r_[a[~np.isin(a, over)], np.repeat(over, count[over])]
                    b = np.r_[b[~np.isin(np.repeat(np.arange(n), np.minimum(count, cap)), over)],
                              np.concatenate(extra).astype(np.int64)]
                w = np.hypot(*(corners[a] - corners[b]).T)
                m = sparse.coo_matrix((np.r_[w, w], (np.r_[a, b], np.r_[b, a])), shape=(n, n)).tocsr()
                m.sort_indices()
                csr = (m.indptr.astype(np.int64), m.indices.astype(np.int64), m.data.astype(np.float64))
            else:
                csr = (np.zeros(1, np.int64), np.zeros(0, np.int64), np.zeros(0))
            self._cache[key] = (corners, quad, idx, csr)
        return self._cache[key]

    def shortest_path_lengths(self, starts: np.ndarray, goals: np.ndarray, region: int | None = None) -> np.ndarray:
        """Exact any-angle shortest obstacle-free path lengths (metres; inf when none) between world points."""
        if len(starts) == 0:
            return np.zeros(0)
        corners, quad, idx, (indptr, indices, weights) = self.visibility_graph(region)
        key = ("landmarks", region)
        if key not in self._cache:
            self._cache[key] = v.landmarks(indptr, indices, weights, LANDMARKS)
        d = v.pair_shortest_paths(self.blocked, self.clear, idx, corners, quad, indptr, indices, weights,
                                  self._cache[key], self.to_cells(starts), self.to_cells(goals))
        return d * self.map.resolution
