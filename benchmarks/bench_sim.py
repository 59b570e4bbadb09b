"""Throughput of the simulated sensors and of whole episodes, on one core.

Scene: the largest scene of the suite (by floor area) when `topoeval.scenes` is available, else a
generated 60 x 40 m grid of box rooms with doors and furniture. For each sensor it reports the
ray casting alone (steps/s) and a whole `simulate()` run writing the episode (steps/s, bytes per
step: the frames and poses alone, and the whole file with its map, divided by the steps),
against the 15 Hz of the paper's simulator.

    python benchmarks/bench_sim.py              # 1500 steps per sensor
    python benchmarks/bench_sim.py --steps 300  # quicker
    python benchmarks/bench_sim.py --generated  # the generated grid of rooms
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

# one core: pin the process before NumPy starts its thread pools
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
if hasattr(os, "sched_setaffinity"):
    os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})

import numpy as np  # noqa: E402

from topoeval.maps import FREE, OccupancyMap  # noqa: E402
from topoeval.sim import SensorRig, get_sensor, open_episode, simulate  # noqa: E402
from topoeval.sim.raycast import RayCaster  # noqa: E402
from topoeval.trajectory import Trajectory  # noqa: E402

RATE_HZ = 15.0


@dataclass(frozen=True, eq=False)
class GridScene:
    name: str
    mesh: object
    floor_z: float = 0.0
    rooms: tuple = ()
    meta: dict = field(default_factory=dict)

    @property
    def area_m2(self) -> float:
        return float(self.meta["area_m2"])


def box_rooms(nx: int = 12, ny: int = 8, room: float = 5.0, height: float = 2.8, seed: int = 0) -> GridScene:
    """nx x ny rooms of `room` metres, 0.1 m walls with 1 m doors, a few furniture boxes each."""
    import trimesh

    rng = np.random.default_rng(seed)
    parts = []

    def box(x0, y0, x1, y1, z0, z1):
        b = trimesh.creation.box(extents=(x1 - x0, y1 - y0, z1 - z0))
        b.apply_translation(((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2))
        parts.append(b)

    w, d = nx * room, ny * room
    box(0, 0, w, d, -0.1, 0.0)
    box(0, 0, w, d, height, height + 0.1)
    for i in range(nx + 1):  # walls along y, each room side with a door in its middle
        for j in range(ny):
            x, y0, y1 = i * room, j * room, (j + 1) * room
            if 0 < i < nx:
                box(x - 0.05, y0, x + 0.05, (y0 + y1) / 2 - 0.5, 0, height)
                box(x - 0.05, (y0 + y1) / 2 + 0.5, x + 0.05, y1, 0, height)
            else:
                box(x - 0.05, y0, x + 0.05, y1, 0, height)
    for j in range(ny + 1):
        for i in range(nx):
            y, x0, x1 = j * room, i * room, (i + 1) * room
            if 0 < j < ny:
                box(x0, y - 0.05, (x0 + x1) / 2 - 0.5, y + 0.05, 0, height)
                box((x0 + x1) / 2 + 0.5, y - 0.05, x1, y + 0.05, 0, height)
            else:
                box(x0, y - 0.05, x1, y + 0.05, 0, height)
    for i in range(nx):
        for j in range(ny):
            for _ in range(3):
                cx, cy = (i + rng.uniform(0.25, 0.75)) * room, (j + rng.uniform(0.25, 0.75)) * room
                sx, sy = rng.uniform(0.4, 1.2, 2)
                box(cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2, 0, rng.uniform(0.4, 1.8))
    mesh = trimesh.util.concatenate(parts)
    return GridScene(f"box-rooms-{nx}x{ny}", mesh, meta={"area_m2": w * d})


def largest_scene():
    try:
        from topoeval import scenes
    except ImportError:
        return None
    return max((scenes.get_scene(n) for n in scenes.list_scenes()), key=lambda s: s.area_m2)


def scene_and_run(steps: int, generated: bool):
    scene = None if generated else largest_scene()
    if scene is not None:
        from topoeval.scenes import scene_map, scene_trajectory

        traj = scene_trajectory(scene, seed=0)
        gt_map = scene_map(scene)
        if len(traj) >= steps:
            traj = Trajectory(traj.timestamps[:steps], traj.positions[:steps], traj.quaternions[:steps])
        return scene, traj, gt_map
    scene = box_rooms()
    # a lawnmower run through the door row at mid-height of each room row, 0.1 m per step
    lo, hi = scene.mesh.bounds[0], scene.mesh.bounds[1]
    s = np.arange(steps) * 0.1
    span = hi[0] - lo[0] - 2.0
    lap = np.floor(s / span).astype(int)
    u = s - lap * span
    x = np.where(lap % 2 == 0, lo[0] + 1.0 + u, hi[0] - 1.0 - u)
    y = lo[1] + 2.5 + 5.0 * (lap % 8)
    yaw = np.where(lap % 2 == 0, 0.0, np.pi)
    traj = Trajectory.from_planar(np.arange(steps) / RATE_HZ, np.column_stack([x, y, yaw]))
    res = 0.05
    grid = np.zeros((int((hi[1] - lo[1]) / res) + 1, int((hi[0] - lo[0]) / res) + 1), np.uint8) + FREE
    return scene, traj, OccupancyMap(grid, res, (lo[0], lo[1], 0.0))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--generated", action="store_true", help="use the generated box-room grid even if the suite exists")
    args = ap.parse_args()
    t0 = time.perf_counter()
    scene, traj, gt_map = scene_and_run(args.steps, args.generated)
    caster = RayCaster(scene.mesh)
    print(f"scene {scene.name}: {len(scene.mesh.faces)} triangles, {scene.area_m2:.0f} m2, "
          f"ray casting backend {caster.backend}; run of {len(traj)} steps, {traj.path_length():.0f} m "
          f"(setup {time.perf_counter() - t0:.1f} s)")
    print(f"{'sensor':<10} {'rays':>6} {'cast steps/s':>13} {'episode steps/s':>16} {'x 15 Hz':>8} "
          f"{'bytes/step':>11} {'with map':>11} {'points':>8}")
    poses = traj.planar()
    for name in ("panoramic", "lidar"):
        sensor = get_sensor(name)
        rig = SensorRig(sensor, caster, floor_z=scene.floor_z)
        rig.observe_many(poses[:8])  # warm up
        t = time.perf_counter()
        for b in range(0, len(poses), 8):
            rig.observe_many(poses[b:b + 8])
        cast_rate = len(poses) / (time.perf_counter() - t)
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "bench.episode"
            t = time.perf_counter()
            simulate(scene, out=out, sensor=name, trajectory=traj, gt_map=gt_map)
            sim_rate = len(traj) / (time.perf_counter() - t)
            with zipfile.ZipFile(out) as zf:
                frame_bytes = sum(i.compress_size for i in zf.infolist() if i.filename.startswith(("chunks/", "trajectory/")))
            per_step, whole = frame_bytes / len(traj), out.stat().st_size / len(traj)
            points = open_episode(out).header["points"] / len(traj)
        print(f"{name:<10} {rig.rays_per_step:>6} {cast_rate:>13.0f} {sim_rate:>16.0f} {sim_rate / RATE_HZ:>8.1f} "
              f"{per_step:>11.0f} {whole:>11.0f} {points:>8.0f}")


if __name__ == "__main__":
    main()
