"""Occupancy grids from range measurements at known poses.

Each ray is traced through the grid cell by cell (Amanatides-Woo): the cells it crosses count one
pass, the cell of a return counts one hit. A cell is occupied when hits make at least
`occupied_ratio` of its observations, free when it was only or mostly passed through, and
unknown when no ray reached it.

A single ray marks a line of free cells one cell wide: through a window, glass or an open door it
reaches far outside the space the robot could enter. With `min_free_radius` (the robot's radius)
a free cell stays free only where a disk of that radius made of free cells covers it (a
morphological opening of the free cells); the others become unknown, occupied cells are kept.
Rooms, corridors and doors wide enough for the robot keep every cell, thin fans of rays vanish.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from scipy import ndimage

from .._raster import walk, walk_length

from ..config import EvalConfig
from ..errors import InputError
from ..maps import FREE, OCCUPIED, UNKNOWN, OccupancyMap

#: the radius of the robot of docs/methodology.md (metres), the evaluation's: the free space of a
#: recorded log's ground-truth map is what disks of this radius cover
ROBOT_RADIUS = EvalConfig.robot_radius


@numba.njit(cache=True, nogil=True)
def _trace(starts, ends, hit, hits, passes):  # pragma: no cover - compiled
    h, w = hits.shape
    longest = 1
    for r in range(starts.shape[0]):
        longest = max(longest, walk_length(starts[r, 0], starts[r, 1], ends[r, 0], ends[r, 1]))
    cols, rows = np.empty(longest, dtype=np.int64), np.empty(longest, dtype=np.int64)
    for r in range(starts.shape[0]):
        x0, y0 = starts[r, 0], starts[r, 1]
        x1, y1 = ends[r, 0], ends[r, 1]
        ex, ey = int(math.floor(x1)), int(math.floor(y1))
        n = walk(x0, y0, x1, y1, cols, rows)
        for i in range(n - 1):  # every cell before the end
            if 0 <= cols[i] < w and 0 <= rows[i] < h:
                passes[rows[i], cols[i]] += 1
        if 0 <= ex < w and 0 <= ey < h:
            if hit[r]:
                hits[ey, ex] += 1
            else:
                passes[ey, ex] += 1


class GridAccumulator:
    """Counts hits and passes of rays on a grid covering [xmin, xmax] x [ymin, ymax] (metres).

    Rays are clipped to the grid. `to_map()` classifies the counts into an `OccupancyMap`.
    """

    def __init__(self, xmin: float, ymin: float, xmax: float, ymax: float, resolution: float, *, padding: int = 2) -> None:
        if not (math.isfinite(resolution) and resolution > 0):
            raise InputError(f"map resolution must be positive, got {resolution}")
        if not all(math.isfinite(v) for v in (xmin, ymin, xmax, ymax)) or xmax < xmin or ymax < ymin:
            raise InputError(f"bad map extent ({xmin}, {ymin}) .. ({xmax}, {ymax})")
        self.resolution = float(resolution)
        x0 = (math.floor(xmin / resolution) - padding) * resolution
        y0 = (math.floor(ymin / resolution) - padding) * resolution
        w = int(math.ceil((xmax - x0) / resolution)) + padding + 1
        h = int(math.ceil((ymax - y0) / resolution)) + padding + 1
        if w * h > 400_000_000:
            raise InputError(f"map of {w} x {h} cells at {resolution} m is too large; use a coarser resolution")
        self.origin = (x0, y0)
        self.hits = np.zeros((h, w), dtype=np.int32)
        self.passes = np.zeros((h, w), dtype=np.int32)

    def add_rays(self, starts: np.ndarray, ends: np.ndarray, hit: np.ndarray | bool = True) -> None:
        """Trace rays from (R, 2) `starts` to (R, 2) `ends` (world metres); `hit` (R,) marks returns."""
        starts = np.asarray(starts, dtype=np.float64).reshape(-1, 2)
        ends = np.asarray(ends, dtype=np.float64).reshape(-1, 2)
        if len(starts) != len(ends):
            raise InputError(f"{len(starts)} ray starts but {len(ends)} ends")
        hit_arr = np.broadcast_to(np.asarray(hit, dtype=np.bool_), (len(starts),))
        keep = np.all(np.isfinite(starts), axis=1) & np.all(np.isfinite(ends), axis=1)
        o = np.array(self.origin)
        _trace(np.ascontiguousarray((starts[keep] - o) / self.resolution),
               np.ascontiguousarray((ends[keep] - o) / self.resolution),
               np.ascontiguousarray(hit_arr[keep]), self.hits, self.passes)

    def to_map(self, *, occupied_ratio: float = 0.25, min_free_radius: float = 0.0, crop: bool = True,
               padding: int = 2, source: str = "") -> OccupancyMap:
        """The classified grid; `crop` trims it to the observed cells plus `padding` cells.

        min_free_radius: metres; free cells that no disk of free cells of this radius covers become
        unknown (`open_free_space`); 0 keeps every free cell.
        """
        hits, passes = self.hits, self.passes
        seen = (hits + passes) > 0
        occupied = (hits > 0) & (hits >= occupied_ratio * (hits + passes))
        grid = np.full(hits.shape, UNKNOWN, dtype=np.uint8)
        grid[seen] = FREE
        grid[occupied] = OCCUPIED
        grid = open_free_space(grid, self.resolution, min_free_radius)
        x0, y0 = self.origin
        if crop and seen.any():
            rows, cols = np.nonzero(seen)
            r0, r1 = max(rows.min() - padding, 0), min(rows.max() + padding + 1, grid.shape[0])
            c0, c1 = max(cols.min() - padding, 0), min(cols.max() + padding + 1, grid.shape[1])
            grid = grid[r0:r1, c0:c1]
            x0, y0 = x0 + c0 * self.resolution, y0 + r0 * self.resolution
        return OccupancyMap(grid, self.resolution, (x0, y0, 0.0), source=source)


def disk(radius_cells: float) -> np.ndarray:
    """Boolean footprint of the cells whose centres lie within `radius_cells` of the centre cell's."""
    r = int(math.floor(radius_cells))
    y, x = np.mgrid[-r:r + 1, -r:r + 1]
    return x * x + y * y <= radius_cells * radius_cells


def check_free_radius(radius: float, where: str = "") -> float:
    """`radius` as a float; InputError unless it is a finite number of metres >= 0."""
    try:
        value = float(radius)
    except (TypeError, ValueError):
        value = math.nan
    if not (math.isfinite(value) and value >= 0):
        raise InputError(f"{where + ': ' if where else ''}min_free_radius must be a number of metres >= 0, got {radius!r}")
    return value


def open_free_space(grid: np.ndarray, resolution: float, radius: float) -> np.ndarray:
    """`grid` (FREE / OCCUPIED / UNKNOWN cells) with FREE kept only where a disk of `radius` metres
    whose cells are all FREE covers it (the opening of the free cells by that disk); the other
    FREE cells become UNKNOWN. Cells beyond the grid count as not free. 0 returns `grid` as is."""
    radius = check_free_radius(radius)
    if radius == 0:
        return grid
    free = grid == FREE
    if not free.any():
        return grid
    # the disk: offsets up to the radius, with a margin so that 0.15 m at 0.05 m holds 3 cells
    cells = radius / resolution * (1 + 1e-9)
    rows, cols = np.nonzero(free)
    r0, r1, c0, c1 = rows.min(), rows.max() + 1, cols.min(), cols.max() + 1
    if 2 * math.floor(cells) + 1 > min(r1 - r0, c1 - c0):  # no disk fits in the free cells' extent
        kept = np.zeros((r1 - r0, c1 - c0), dtype=bool)
    else:
        kept = ndimage.binary_opening(free[r0:r1, c0:c1], structure=disk(cells), border_value=0)
    out = grid.copy()
    window = out[r0:r1, c0:c1]
    window[free[r0:r1, c0:c1] & ~kept] = UNKNOWN
    return out


def scan_endpoints(poses: np.ndarray, ranges: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """World endpoints (N, B, 2) of scans with (B,) beam angles taken at (N, 3) planar sensor poses."""
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
    a = poses[:, 2:3] + np.asarray(angles, dtype=np.float64)[None, :]
    r = np.asarray(ranges, dtype=np.float64)
    return np.stack([poses[:, 0:1] + r * np.cos(a), poses[:, 1:2] + r * np.sin(a)], axis=-1)


def map_from_scans(
    poses: np.ndarray,
    ranges: np.ndarray,
    angles: np.ndarray,
    *,
    resolution: float = 0.05,
    no_return_free: float = 0.0,
    occupied_ratio: float = 0.25,
    min_free_radius: float = 0.0,
    source: str = "",
) -> OccupancyMap:
    """Occupancy grid of 2D scans at known poses.

    poses: (N, 3) planar sensor poses (x, y, yaw); ranges: (N, B) metres, inf or NaN where a beam
    returned nothing; angles: (B,) beam angles in radians. Beams without a return mark free space
    up to `no_return_free` metres (0: not at all). min_free_radius: free cells that no disk of
    free cells of this radius (metres) covers become unknown (0: none; see `open_free_space`).
    """
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
    r = np.asarray(ranges, dtype=np.float64).reshape(len(poses), -1)
    valid = np.isfinite(r) & (r > 0)
    if not valid.any() and no_return_free <= 0:
        raise InputError("no range returns to build a map from")
    rr = np.where(valid, r, no_return_free)
    ends = scan_endpoints(poses, rr, angles)
    use = valid | (no_return_free > 0)
    starts = np.broadcast_to(poses[:, None, :2], ends.shape)[use]
    ends, hit = ends[use], valid[use]
    pts = np.concatenate([ends, poses[:, :2]])
    acc = GridAccumulator(*pts.min(axis=0), *pts.max(axis=0), resolution)
    acc.add_rays(starts, ends, hit)
    return acc.to_map(occupied_ratio=occupied_ratio, min_free_radius=min_free_radius, source=source)
