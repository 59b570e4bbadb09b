"""Tiny worlds for the simulation and recorded-data tests: box rooms, straight runs, exact distances."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import trimesh
from trimesh.triangles import closest_point

from topoeval.maps import FREE, OCCUPIED, OccupancyMap
from topoeval.trajectory import Trajectory


@dataclass(frozen=True, eq=False)
class BoxScene:
    """Stands in for `topoeval.scenes.Scene` (same fields the simulator reads)."""

    name: str
    mesh: Any
    floor_z: float = 0.0
    rooms: tuple = ()
    meta: dict = field(default_factory=dict)


def box_room(sx: float = 10.0, sy: float = 6.0, height: float = 3.0, floor_z: float = 0.0) -> trimesh.Trimesh:
    """The inside of a closed box [-sx/2, sx/2] x [-sy/2, sy/2] x [floor_z, floor_z + height]."""
    m = trimesh.creation.box(extents=(sx, sy, height))
    m.apply_translation((0.0, 0.0, floor_z + height / 2))
    m.invert()
    return m


def room_with_pillar(floor_z: float = 0.0) -> trimesh.Trimesh:
    """A 10 x 6 m room with a 1 m pillar box at (2, 1) and a low table at (-2, -1)."""
    pillar = trimesh.creation.box(extents=(1.0, 1.0, 3.0))
    pillar.apply_translation((2.0, 1.0, floor_z + 1.5))
    table = trimesh.creation.box(extents=(1.2, 0.8, 0.05))
    table.apply_translation((-2.0, -1.0, floor_z + 0.72))
    return trimesh.util.concatenate([box_room(floor_z=floor_z), pillar, table])


def box_map(sx: float = 10.0, sy: float = 6.0, resolution: float = 0.1) -> OccupancyMap:
    """The box room's map: free inside, a one-cell wall ring around it."""
    w, h = int(round(sx / resolution)) + 2, int(round(sy / resolution)) + 2
    grid = np.full((h, w), OCCUPIED, dtype=np.uint8)
    grid[1:-1, 1:-1] = FREE
    return OccupancyMap(grid, resolution, (-sx / 2 - resolution, -sy / 2 - resolution, 0.0))


def wavy_run(n: int = 90, rate_hz: float = 15.0, t0: float = 0.0) -> Trajectory:
    """A run along the room's x axis with a gentle weave and turning heading."""
    t = t0 + np.arange(n) / rate_hz
    s = np.linspace(0.0, 1.0, n)
    xy_yaw = np.column_stack([-3.5 + 7.0 * s, 0.8 * np.sin(2 * np.pi * s), 0.6 * np.sin(2 * np.pi * s)])
    return Trajectory.from_planar(t, xy_yaw)


def mesh_distance(mesh: trimesh.Trimesh, points: np.ndarray) -> np.ndarray:
    """(K,) exact distance of each point to the nearest triangle (brute force, small meshes)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    tri = mesh.triangles
    out = np.empty(len(pts))
    step = max(1, 200_000 // len(tri))
    for i in range(0, len(pts), step):
        p = pts[i:i + step]
        cp = closest_point(np.tile(tri, (len(p), 1, 1)), np.repeat(p, len(tri), axis=0))
        d = np.linalg.norm(cp - np.repeat(p, len(tri), axis=0), axis=1).reshape(len(p), len(tri))
        out[i:i + step] = d.min(axis=1)
    return out


def to_world(points: np.ndarray, x: float, y: float, yaw: float, floor_z: float = 0.0) -> np.ndarray:
    """Robot-frame points (z above the floor) -> world points."""
    c, s = np.cos(yaw), np.sin(yaw)
    p = np.asarray(points, dtype=np.float64)
    return np.column_stack([x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1], p[:, 2] + floor_z])


def room_scans(n: int = 20, times=None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(timestamps, ranges (n, 180), laser poses (n, 3), beam angles) of a robot crossing a 6 x 4 m
    room (walls at x = +-3, y = +-2) with a 180-beam, 180-degree laser: exact ranges, 0.2 s apart."""
    a = np.linspace(-np.pi / 2, np.pi / 2, 180)
    t = 100.0 + np.arange(n) * 0.2 if times is None else np.asarray(times, dtype=float)
    poses = np.column_stack([np.linspace(-1.5, 1.5, n), np.linspace(-0.5, 0.5, n), np.linspace(0.0, 0.4, n)])
    ranges = np.empty((n, 180))
    for i, (x, y, th) in enumerate(poses):
        d = np.column_stack([np.cos(th + a), np.sin(th + a)])
        with np.errstate(divide="ignore"):
            tx = np.where(d[:, 0] > 0, (3 - x) / d[:, 0], (-3 - x) / d[:, 0])
            ty = np.where(d[:, 1] > 0, (2 - y) / d[:, 1], (-2 - y) / d[:, 1])
        ranges[i] = np.minimum(np.abs(tx), np.abs(ty))
    return t, ranges, poses, a
