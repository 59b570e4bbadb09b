"""Ground truth of a scene: its 2D map and a trajectory through it, with per-process caches."""

from __future__ import annotations

import functools
import math

import numpy as np

from ..errors import InputError
from ..maps import FREE, OccupancyMap
from ..trajectory import Trajectory
from .planner import plan_trajectory
from .routes import plan_route, route_statistics
from .scene import Scene
from .slicing import DEFAULT_FLOOR_CLEARANCE, DEFAULT_ROBOT_HEIGHT, slice_mesh


@functools.lru_cache(maxsize=64)
def scene_map(scene: Scene, *, resolution: float = 0.05, robot_height: float = DEFAULT_ROBOT_HEIGHT,
              floor_clearance: float = DEFAULT_FLOOR_CLEARANCE) -> OccupancyMap:
    """The scene's ground-truth occupancy map (see `slicing.slice_mesh`), in the mesh's world frame.

    A scene made from a map (`map_to_scene`) keeps that map's grid at its own resolution.
    """
    extent = None
    if "extent" in scene.meta and math.isclose(resolution, scene.meta.get("map_resolution", -1.0)):
        extent = scene.meta["extent"]
    return slice_mesh(scene.mesh, resolution=resolution, floor_z=scene.floor_z, robot_height=robot_height,
                      floor_clearance=floor_clearance, extent=extent, source=f"{scene.name} (sliced)")


ROUTE_KINDS = ("tour", "exploration")


@functools.lru_cache(maxsize=64)
def scene_trajectory(scene: Scene, *, seed: int = 0, rate_hz: float = 15.0, robot_radius: float = 0.18,
                     max_length_m: float | None = None, resolution: float = 0.05, route: str | None = None) -> Trajectory:
    """The ground-truth trajectory, seeded: a closed tour through every room (see `planner`), or for
    `route="exploration"` several passes through every room (see `routes`; at most 600 m).

    route: None takes the scene's own (`scene.meta["route"]`: suite-v2 scenes explore, all others tour).

    Timestamps start at 0 s, one pose per step at `rate_hz`; positions are in the mesh's world frame
    with z = scene.floor_z (the floor under the robot; a sensor's height is added by whoever mounts
    it); orientation is yaw about +z. `max_length_m` cuts the tour after that distance travelled.
    """
    m = scene_map(scene, resolution=resolution)
    route = scene.meta.get("route", "tour") if route is None else route
    if route not in ROUTE_KINDS:
        raise InputError(f"unknown route {route!r} ({' or '.join(ROUTE_KINDS)})")
    if route == "exploration":
        if max_length_m is not None:  # a cut of the full route: plan it once
            full = scene_trajectory(scene, seed=seed, rate_hz=rate_hz, robot_radius=robot_radius, resolution=resolution,
                                    route=route)
            return _cut(full, max_length_m)
        return plan_route(m, scene.rooms, seed=seed, rate_hz=rate_hz, robot_radius=robot_radius,
                          z=scene.floor_z, source=f"{scene.name} ground truth")
    return plan_trajectory(m, scene.rooms, seed=seed, rate_hz=rate_hz, robot_radius=robot_radius,
                           max_length_m=max_length_m, z=scene.floor_z, source=f"{scene.name} ground truth")


def _cut(t: Trajectory, max_length_m: float) -> Trajectory:
    """The poses up to the one where the travelled distance first reaches `max_length_m` (as `planner.truncate`)."""
    if not max_length_m > 0:
        raise InputError(f"max_length_m must be positive, got {max_length_m}")
    step = np.linalg.norm(np.diff(t.positions[:, :2], axis=0), axis=1)
    travelled = np.concatenate([[0.0], np.cumsum(step)])
    end = int(np.searchsorted(travelled, max_length_m - 1e-9)) + 1
    return Trajectory(t.timestamps[:end], t.positions[:end], t.quaternions[:end], source=t.source)


def characteristics(scene: Scene, *, trajectory: bool = True, seed: int = 0) -> dict:
    """Name, kind, area (m²), rooms, free area (m²) and, with `trajectory`, trajectory length (m), poses and
    duration (s); for a scene with an exploration route also its revisits and revisit_m (see `routes`)."""
    m = scene_map(scene)
    out = {
        "name": scene.name,
        "kind": scene.kind,
        "area_m2": scene.area_m2,
        "rooms": int(scene.meta.get("n_rooms", len(scene.rooms))),
        "loops": scene.meta.get("n_loops"),
        "free_m2": round(float((m.grid == FREE).sum()) * m.cell_area, 1),
    }
    if trajectory:
        t = scene_trajectory(scene, seed=seed)
        out.update(trajectory_m=round(t.path_length(), 1), poses=len(t), duration_s=round(float(t.timestamps[-1]), 1))
        if scene.meta.get("route") == "exploration":
            stats = route_statistics(t, scene.rooms)
            out.update(revisits=stats["revisits"], revisit_m=stats["revisit_m"])
    return out
