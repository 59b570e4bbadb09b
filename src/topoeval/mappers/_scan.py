"""A virtual 2D range scan from a robot-frame point cloud (as a 2D mapper's input).

For each of `bins` horizontal directions, the nearest point in the robot's height band is the
obstacle in that direction; without one, the farthest floor point tells how far the way is seen
to be clear. A ray through a direction thus stops at the first thing the robot would hit, even
when the sensor also sees floor under a bed or a table beyond it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class VirtualScan:
    """Per direction (bins,): `angle` (rad, robot frame, bin centre), `obstacle` range to the nearest
    band point (inf for none), `floor` farthest floor range (0 for none), and the robot-frame xy of
    the ray ends (`end_xy` (bins, 2), NaN where the direction saw nothing) with `hit` (bins,)."""

    angle: np.ndarray
    obstacle: np.ndarray
    floor: np.ndarray
    end_xy: np.ndarray
    hit: np.ndarray

    @property
    def free_range(self) -> np.ndarray:
        """(bins,) how far each direction is seen to be clear: up to the obstacle, else the floor seen."""
        return np.where(np.isfinite(self.obstacle), self.obstacle, self.floor)


def _nearest_per_bin(b: np.ndarray, r: np.ndarray, bins: int, farthest: bool = False) -> np.ndarray:
    """Index into b/r of the nearest (or farthest) point of each bin; -1 for empty bins."""
    out = np.full(bins, -1, np.int64)
    if len(b) == 0:
        return out
    order = np.lexsort((-r if farthest else r, b))
    bs = b[order]
    lead = np.ones(len(bs), bool)
    lead[1:] = bs[1:] != bs[:-1]
    out[bs[lead]] = order[lead]
    return out


def virtual_scan(points: np.ndarray, *, floor_clearance: float, robot_height: float, max_range: float,
                 bins: int) -> VirtualScan:
    """The scan of (K, 3) robot-frame points (z above the floor) over `bins` directions."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    r = np.hypot(p[:, 0], p[:, 1])
    ang = np.arctan2(p[:, 1], p[:, 0])
    b = np.floor((ang + np.pi) * (bins / (2 * np.pi))).astype(np.int64) % bins
    z = p[:, 2]
    near = (r <= max_range) & (r > 1e-6)
    obs = near & (z >= floor_clearance) & (z <= robot_height)
    flo = near & (z < floor_clearance)
    io, iflo = np.flatnonzero(obs), np.flatnonzero(flo)
    jo = _nearest_per_bin(b[io], r[io], bins)
    jf = _nearest_per_bin(b[iflo], r[iflo], bins, farthest=True)
    angle = -np.pi + (np.arange(bins) + 0.5) * (2 * np.pi / bins)
    obstacle = np.full(bins, np.inf)
    floor = np.zeros(bins)
    end = np.full((bins, 2), np.nan)
    has_o = jo >= 0
    obstacle[has_o] = r[io[jo[has_o]]]
    end[has_o] = p[io[jo[has_o]], :2]
    has_f = jf >= 0
    floor[has_f] = r[iflo[jf[has_f]]]
    only_f = has_f & ~has_o
    end[only_f] = p[iflo[jf[only_f]], :2]
    # an obstacle beyond max_range: the direction is clear up to max_range
    far = np.zeros(bins, bool)
    far[b[(r > max_range) & (z >= floor_clearance) & (z <= robot_height)]] = True
    far &= ~has_o
    if far.any():
        floor[far] = max_range
        end[far] = max_range * np.column_stack([np.cos(angle[far]), np.sin(angle[far])])
    return VirtualScan(angle, obstacle, floor, end, has_o)
