"""A small self-contained example world: a two-room floor, a loop trajectory with odometry drift,
and the graph a naive mapper would build from it. Used by `topoeval example` and the docs."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .graph import TopoGraph
from .graphio import save_graph
from .maps import FREE, OCCUPIED, OccupancyMap, save_map
from .trajectory import Trajectory, write_tum


def example_map(resolution: float = 0.05) -> OccupancyMap:
    """A 16 m x 10 m floor: two rooms joined by two doors (so the trajectory can loop), a table."""
    w, h = int(round(16 / resolution)), int(round(10 / resolution))
    g = np.full((h, w), FREE, np.uint8)

    def box(x0, y0, x1, y1, v=OCCUPIED):
        g[int(round(y0 / resolution)):int(round(y1 / resolution)), int(round(x0 / resolution)):int(round(x1 / resolution))] = v

    box(0, 0, 16, 0.2)
    box(0, 9.8, 16, 10)
    box(0, 0, 0.2, 10)
    box(15.8, 0, 16, 10)
    box(8, 0, 8.2, 10)  # the dividing wall ...
    box(8, 2, 8.2, 3, FREE)  # ... with two doors
    box(8, 7, 8.2, 8, FREE)
    box(3, 4, 5, 6)  # a table in the left room
    box(11, 4.5, 13, 5.5)  # a counter in the right room
    return OccupancyMap(g, resolution, (0.0, 0.0, 0.0))


# off the cell grid on purpose, so no vertex or edge sits exactly on a cell boundary
_WAYPOINTS = np.array([[1.53, 2.47], [7.01, 2.52], [9.23, 2.49], [14.48, 2.51], [14.52, 7.47], [9.21, 7.52],
                       [6.98, 7.49], [1.51, 7.53], [1.49, 2.44], [7.03, 2.51], [9.22, 2.48], [10.03, 3.49]])


def example_trajectories(seed: int = 0, rate_hz: float = 15.0, step_m: float = 0.1,
                         yaw_bias: float = 0.03, speed_bias: float = 0.01) -> tuple[Trajectory, Trajectory]:
    """Ground truth along the waypoints (0.1 m per step at 15 Hz) and odometry integrated with a
    constant heading bias (rad/s) and speed bias (fraction), plus seeded white noise."""
    pts = [_WAYPOINTS[0]]
    for a, b in zip(_WAYPOINTS[:-1], _WAYPOINTS[1:]):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / step_m)))
        pts.extend(a + (b - a) * (np.arange(1, n + 1)[:, None] / n))
    xy = np.array(pts)
    d = np.diff(xy, axis=0)
    yaw = np.r_[np.arctan2(d[:, 1], d[:, 0]), np.arctan2(d[-1, 1], d[-1, 0])]
    t = np.arange(len(xy)) / rate_hz
    gt = Trajectory.from_planar(t, np.column_stack([xy, yaw]))
    rng = np.random.default_rng(seed)
    dist = np.linalg.norm(d, axis=1)
    dyaw = np.angle(np.exp(1j * np.diff(yaw)))
    dt = 1.0 / rate_hz
    est = np.zeros((len(xy), 3))
    est[0] = [xy[0, 0], xy[0, 1], yaw[0]]
    for i in range(len(d)):
        th = est[i, 2]
        step = dist[i] * (1 + speed_bias) + rng.normal(0, 0.002)
        rel = np.arctan2(d[i, 1], d[i, 0]) - yaw[i]  # heading of the motion in the body frame
        est[i + 1, 0] = est[i, 0] + step * np.cos(th + rel)
        est[i + 1, 1] = est[i, 1] + step * np.sin(th + rel)
        est[i + 1, 2] = th + dyaw[i] + (yaw_bias + rng.normal(0, 0.002)) * dt
    return gt, Trajectory.from_planar(t, est)


def example_graph(est: Trajectory, spacing_m: float = 1.05, link_radius_m: float = 1.6) -> TopoGraph:
    """Vertices every `spacing_m` of travel at the odometry pose, linked to the previous vertex and
    to every earlier vertex within `link_radius_m` in the odometry frame (a naive loop closure that
    drift turns into edges through walls)."""
    p = est.positions
    travelled = np.r_[0, np.cumsum(np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1))]
    idx = np.searchsorted(travelled, np.arange(0, travelled[-1], spacing_m))
    pos = p[idx]
    edges = [(i, i + 1) for i in range(len(idx) - 1)]
    for i in range(len(idx)):
        for j in range(i - 2):
            if np.linalg.norm(pos[i, :2] - pos[j, :2]) < link_radius_m:
                edges.append((j, i))
    verts = [{"id": i, "position": pos[i].tolist(), "t": float(est.timestamps[k])} for i, k in enumerate(idx)]
    return TopoGraph.from_lists(verts, edges, meta={"method": "example", "spacing_m": spacing_m})


def write_example(folder: str | os.PathLike, seed: int = 0) -> dict[str, Path]:
    """Write map.yaml/.pgm, gt.tum, est.tum and graph.json into `folder`; return their paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    gt, est = example_trajectories(seed)
    paths = {
        "map": save_map(example_map(), folder / "map.yaml"),
        "gt": folder / "gt.tum",
        "est": folder / "est.tum",
        "graph": folder / "graph.json",
    }
    write_tum(gt, paths["gt"])
    write_tum(est, paths["est"])
    save_graph(example_graph(est), paths["graph"])
    return paths
