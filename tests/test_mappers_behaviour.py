"""Each mapper family's character, pinned on purpose-built scenes and measured with the metrics.

- skeleton, ground-truth poses, two rooms and a door: one component, no edge through the wall;
- gvd3d, a room with a table: places float above the table and edges cross its footprint, until
  a 1 m height threshold (SPEC §4.5) removes them;
- on a loop (a corridor around a block, driven 1.75 times): under the `paper` odometry noise
  skeleton breaks into more components than with ground truth, and waypoint's revisit no longer
  meets its old nodes (more vertices, lower consistency); appearance stays connected.
"""

from __future__ import annotations

import numpy as np
import pytest

trimesh = pytest.importorskip("trimesh")

from topoeval.config import EvalConfig  # noqa: E402
from topoeval.maps import FREE, OCCUPIED, OccupancyMap  # noqa: E402
from topoeval.mappers import run_mapper  # noqa: E402
from topoeval.metrics import GridWorld, edges_blocked, evaluate, height_mask  # noqa: E402
from topoeval.scenes import Scene, map_to_scene, scene_map  # noqa: E402
from topoeval.scenes.planner import drive  # noqa: E402
from topoeval.sim import open_episode, simulate  # noqa: E402
from topoeval.trajectory import Trajectory  # noqa: E402

RES = 0.05


def grid_map(w: float, h: float, boxes: list[tuple[float, float, float, float]]) -> OccupancyMap:
    g = np.full((int(round(h / RES)), int(round(w / RES))), FREE, np.uint8)
    for x0, y0, x1, y1 in boxes:
        g[int(round(y0 / RES)):int(round(y1 / RES)), int(round(x0 / RES)):int(round(x1 / RES))] = OCCUPIED
    return OccupancyMap(g, RES, (0.0, 0.0, 0.0))


def outer_walls(w: float, h: float, t: float = 0.2) -> list[tuple[float, float, float, float]]:
    return [(0, 0, w, t), (0, h - t, w, h), (0, 0, t, h), (w - t, 0, w, h)]


def tour(points: list[tuple[float, float]]) -> Trajectory:
    poses = drive(np.array(points, float))
    return Trajectory.from_planar(np.arange(len(poses)) / 15.0, poses)


def metrics(ep, graph, poses: str, **cfg):
    est = ep.gt_trajectory() if poses == "gt" else ep.odom_trajectory()
    return evaluate(graph, ep.gt_map, ep.gt_trajectory(), est, EvalConfig(nav_pairs=50, outside_vertices="allow", **cfg))


# --- two rooms and a door ---------------------------------------------------------------------
WALL = (4.2, 0.0, 4.3, 1.6), (4.2, 2.6, 4.3, 4.4)  # the dividing wall, a 1 m door between its halves
FURNITURE = [(0.2, 0.2, 1.0, 0.8), (2.8, 3.4, 3.6, 4.2), (6.0, 2.0, 6.8, 2.4), (7.6, 3.4, 8.3, 4.2)]


@pytest.fixture(scope="module")
def two_rooms(tmp_path_factory):
    m = grid_map(8.5, 4.4, outer_walls(8.5, 4.4) + list(WALL) + FURNITURE)
    traj = tour([(1.5, 3.0), (2.5, 1.2), (4.25, 2.1), (6.3, 3.2), (7.3, 1.2), (5.6, 1.0), (4.25, 2.1), (1.2, 2.0)])
    path = simulate(map_to_scene(m, name="two-rooms"), out=tmp_path_factory.mktemp("two") / "two.episode",
                    trajectory=traj, gt_map=m, noise="paper", seed=0)
    return open_episode(path)


def test_skeleton_two_rooms_one_component_no_edge_through_the_wall(two_rooms):
    ep = two_rooms
    g = run_mapper(ep, "skeleton", poses="gt")
    r = metrics(ep, g, "gt")
    assert g.num_vertices >= 6
    assert r.values["components"] == 1 and r.diagnostics["components"]["sizes"][0] == g.num_vertices
    assert r.values["coverage"] > 0.9
    wall_only = grid_map(8.5, 4.4, list(WALL))
    assert not edges_blocked(GridWorld(wall_only, "occupied", 0.0), g.positions, g.edges).any()
    # the graph passes through the door: some edge has one end in each room
    x = g.positions[:, 0]
    assert np.any((x[g.edges[:, 0]] < 4.2) != (x[g.edges[:, 1]] < 4.2))


# --- a room with a table ------------------------------------------------------------------------
TABLE = (-0.7, -0.45, 0.7, 0.45)  # footprint, metres; the top is at 0.75 m


@pytest.fixture(scope="module")
def table_room(tmp_path_factory):
    room = trimesh.creation.box(extents=(6.0, 5.0, 2.5))
    room.apply_translation((0.0, 0.0, 1.25))
    room.invert()
    table = trimesh.creation.box(extents=(1.4, 0.9, 0.75))
    table.apply_translation((0.0, 0.0, 0.375))
    scene = Scene("table-room", trimesh.util.concatenate([room, table]), 0.0)
    traj = tour([(-2.0, -1.6), (2.0, -1.6), (2.0, 1.6), (-2.0, 1.6), (-2.0, -1.6)])
    path = simulate(scene, out=tmp_path_factory.mktemp("table") / "table.episode", trajectory=traj,
                    gt_map=scene_map(scene), noise="none", seed=0)
    return open_episode(path)


def test_gvd3d_floats_over_the_table_until_a_height_threshold(table_room):
    ep = table_room
    g = run_mapper(ep, "gvd3d", poses="gt")
    p = g.positions
    x0, y0, x1, y1 = TABLE
    over = (p[:, 0] > x0) & (p[:, 0] < x1) & (p[:, 1] > y0) & (p[:, 1] < y1)
    assert np.sum(over & (p[:, 2] > 0.75)) >= 2, "places above the table"
    m = ep.gt_map
    # a map of the table alone: which edges cross its footprint
    g_only = np.full(m.shape, FREE, np.uint8)
    rows, cols = np.indices(m.shape)
    cx = m.origin[0] + (cols + 0.5) * m.resolution
    cy = m.origin[1] + (rows + 0.5) * m.resolution
    g_only[(cx > x0) & (cx < x1) & (cy > y0) & (cy < y1)] = OCCUPIED
    world = GridWorld(OccupancyMap(g_only, m.resolution, m.origin), "occupied", 0.0)
    crossing = edges_blocked(world, p, g.edges)
    assert crossing.sum() >= 3
    full = metrics(ep, g, "gt")
    assert full.values["p_obstacle"] > 0.02
    keep = height_mask(p, 1.0)
    sub = g.subgraph(keep)
    assert sub.num_vertices >= 10, "places below 1 m remain"
    assert not edges_blocked(world, sub.positions, sub.edges).any()
    low = metrics(ep, g, "gt", height_threshold=1.0)
    assert low.values["p_obstacle"] < full.values["p_obstacle"]


# --- a loop ------------------------------------------------------------------------------------
SEEDS = (0, 1)


@pytest.fixture(scope="module")
def loops(tmp_path_factory):
    m = grid_map(12.0, 9.0, outer_walls(12.0, 9.0) + [(2.2, 2.2, 9.8, 6.8)])
    corners = [(1.2, 1.2), (10.8, 1.2), (10.8, 7.8), (1.2, 7.8)]
    traj = tour([corners[i % 4] for i in range(8)])  # 1.75 times around
    scene = map_to_scene(m, name="loop")
    folder = tmp_path_factory.mktemp("loop")
    return [open_episode(simulate(scene, out=folder / f"loop-{s}.episode", trajectory=traj, gt_map=m,
                                  noise="paper", seed=s)) for s in SEEDS]


def test_skeleton_breaks_apart_under_drift(loops):
    gt, noisy = [], []
    for ep in loops:
        drift = np.linalg.norm(ep.odom_poses[:, :2] - ep.gt_poses[:, :2], axis=1).max()
        assert drift > 1.0  # the paper's noise: metres of drift around the loop
        gt.append(metrics(ep, run_mapper(ep, "skeleton", poses="gt"), "gt").values["components"])
        r = metrics(ep, run_mapper(ep, "skeleton"), "odom")
        noisy.append(r.values["components"])
        assert r.values["consistency"] < 0.9
    assert gt == [1] * len(loops)
    assert all(n >= 2 for n in noisy)


def test_waypoint_misses_the_loop_closure_under_drift(loops):
    for ep in loops:
        g_gt = run_mapper(ep, "waypoint", poses="gt")
        g_od = run_mapper(ep, "waypoint")
        r_gt, r_od = metrics(ep, g_gt, "gt"), metrics(ep, g_od, "odom")
        # with ground truth the second lap meets the first lap's nodes; with drift it makes new ones
        assert g_od.num_vertices > 1.15 * g_gt.num_vertices
        assert r_gt.values["consistency"] == pytest.approx(1.0) and r_od.values["consistency"] < 0.85
        assert r_gt.values["components"] == 1


def test_appearance_stays_connected(loops, two_rooms):
    # (the bare loop corridor looks alike all round: a handful of places, linked in a chain of revisits)
    for ep, least in [(loops[0], 2), (two_rooms, 4)]:
        g = run_mapper(ep, "appearance")
        r = metrics(ep, g, "odom")
        assert g.frame == "ground_truth" and g.num_vertices >= least
        assert r.diagnostics["components"]["sizes"] == [g.num_vertices]
