"""Simulation of one episode: a robot follows a trajectory through a scene mesh, senses it by ray
casting, and reports noisy odometry.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, TopoevalError
from ..maps import OccupancyMap
from ..trajectory import Trajectory
from .episode import EpisodeWriter
from .odometry import NOISE, NoiseModel, integrate_odometry
from .poses import planar_to_pose7, trajectory_to_pose7
from .raycast import RayCaster
from .seeds import STREAM_ODOMETRY, STREAM_SENSOR, rng_stream
from .sensors import SENSORS, Sensor, SensorRig

Progress = Callable[[int, int], None]


def truncate(traj: Trajectory, max_length_m: float) -> Trajectory:
    """The longest prefix of `traj` whose path length does not exceed `max_length_m`."""
    if not (max_length_m > 0):
        raise InputError(f"max length must be positive, got {max_length_m}")
    seg = np.linalg.norm(np.diff(traj.positions[:, :2], axis=0), axis=1)
    n = int(np.searchsorted(np.concatenate([[0.0], np.cumsum(seg)]), max_length_m, side="right"))
    n = max(n, 1)
    return Trajectory(traj.timestamps[:n], traj.positions[:n], traj.quaternions[:n], source=traj.source)


def resolve_scene(scene: Any):
    """A scene object: given, or a suite scene looked up by name."""
    if isinstance(scene, str):
        try:
            from ..scenes import get_scene
        except ImportError as err:
            raise TopoevalError(f"scene {scene!r}: the scenes package is not available ({err})") from err
        return get_scene(scene)
    return scene


def simulate(
    scene: Any,
    *,
    out: str | os.PathLike,
    sensor: str | Sensor = "panoramic",
    noise: str | NoiseModel = "paper",
    seed: int = 0,
    trajectory: Trajectory | None = None,
    max_length_m: float | None = None,
    sensor_options: dict[str, Any] | None = None,
    noise_options: dict[str, Any] | None = None,
    gt_map: OccupancyMap | None = None,
    map_resolution: float = 0.05,
    batch: int = 8,
    chunk_size: int = 64,
    point_precision: float | None = 0.001,
    progress: Progress | None = None,
) -> Path:
    """Simulate an episode and write it to `out`; returns the path.

    scene: a `topoeval.scenes.Scene` or a suite scene name (needs the mesh, its `floor_z`, `name`).
    sensor, noise: registry names (with `*_options` overrides) or ready instances.
    trajectory: the ground-truth poses to follow; by default the scene's planned trajectory for
    `seed`. max_length_m: cut the trajectory after this much path. gt_map: by default the scene's
    map sliced at `map_resolution`. progress: called as progress(done, total) after each batch.
    The odometry is the ground-truth motion with the noise model's errors, chained from the
    ground-truth start; `seed` drives the planned trajectory, the odometry noise and the range
    noise through independent streams.
    """
    scene = resolve_scene(scene)
    if isinstance(sensor, str):
        sensor_name = sensor
        sensor = SENSORS.create(sensor, **(sensor_options or {}))
    else:
        sensor_name = type(sensor).__name__
    if isinstance(noise, str):
        noise_name = noise
        noise = NOISE.create(noise, **(noise_options or {}))
    else:
        noise_name = type(noise).__name__
    if batch < 1:
        raise TopoevalError(f"batch must be at least 1, got {batch}")

    if trajectory is None:
        from ..scenes import scene_trajectory

        kw = {} if max_length_m is None else {"max_length_m": max_length_m}
        trajectory = scene_trajectory(scene, seed=seed, **kw)
        traj_source = "scene_trajectory"
    else:
        traj_source = trajectory.source or "given"
    if max_length_m is not None:
        trajectory = truncate(trajectory, max_length_m)
    if len(trajectory) == 0:
        raise InputError("the trajectory is empty")
    if gt_map is None:
        from ..scenes import scene_map

        gt_map = scene_map(scene, resolution=map_resolution)

    floor_z = float(scene.floor_z)
    caster = RayCaster(scene.mesh)
    rig = SensorRig(sensor, caster, floor_z=floor_z, rng=rng_stream(seed, STREAM_SENSOR))
    gt_planar = trajectory.planar()
    odom_planar = integrate_odometry(gt_planar, trajectory.timestamps, noise, rng_stream(seed, STREAM_ODOMETRY))
    gt7 = trajectory_to_pose7(trajectory)
    odom7 = planar_to_pose7(odom_planar, gt7[:, 2])

    desc = sensor.describe()
    meta = {
        "source": "simulated",
        "scene": {"name": scene.name, "floor_z": floor_z, "meta": scene.meta},
        "sensor": {"name": sensor_name, **desc},
        "noise": {"name": noise_name, **noise.describe()},
        "seed": int(seed),
        "trajectory": {"source": traj_source, "frames": len(trajectory), "length_m": trajectory.path_length(),
                       "duration_s": float(trajectory.timestamps[-1] - trajectory.timestamps[0])},
        "raycast_backend": caster.backend,
        "map": {"resolution": gt_map.resolution},
    }
    n = len(trajectory)
    with EpisodeWriter(out, meta=meta, gt_map=gt_map, scan_spec=desc.get("scan"), chunk_size=chunk_size,
                       point_precision=point_precision) as writer:
        for b0 in range(0, n, batch):
            b1 = min(b0 + batch, n)
            for i, reading in zip(range(b0, b1), rig.observe_many(gt_planar[b0:b1])):
                writer.add(trajectory.timestamps[i], gt7[i], odom7[i], reading.points, reading.scan)
            if progress is not None:
                progress(b1, n)
    return Path(out)
