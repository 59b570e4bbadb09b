"""Ground-truth trajectories: stay in free space with the robot's radius, visit every room, agent-like steps."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from topoeval.errors import TopoevalError
from topoeval.maps import FREE, OccupancyMap
from topoeval.scenes import get_scene, list_scenes, map_to_scene, scene_map, scene_trajectory
from topoeval.trajectory import Trajectory

RADIUS = 0.18


def _min_clearance(m: OccupancyMap, xy: np.ndarray) -> np.ndarray:
    """Exact distance from each point to the nearest non-free cell's square (brute force over nearby cells)."""
    rows, cols = np.nonzero(m.grid != FREE)
    centers = m.cell_centers(rows, cols)
    tree = cKDTree(centers)
    h = m.resolution / 2
    out = np.full(len(xy), np.inf)
    for i, nbrs in enumerate(tree.query_ball_point(xy, RADIUS + m.resolution)):
        if nbrs:
            d = np.abs(centers[nbrs] - xy[i]) - h
            out[i] = np.hypot(*np.maximum(d, 0).T).min()
    return out


@pytest.mark.parametrize("name", list_scenes())
def test_trajectory_stays_free_and_visits_every_room(name):
    s = get_scene(name)
    m = scene_map(s)
    t = scene_trajectory(s)
    assert isinstance(t, Trajectory) and len(t) > 100
    xy = t.positions[:, :2]
    assert _min_clearance(m, xy).min() >= RADIUS
    for r in s.rooms:
        assert r.contains(xy).any(), f"room {r.name} not visited"
    # a closed tour: back at the start, so the trajectory ends with a loop closure
    assert np.allclose(xy[0], xy[-1])
    assert np.all(t.positions[:, 2] == s.floor_z)


def test_moves_like_the_agent():
    t = scene_trajectory(get_scene("house-1"))
    np.testing.assert_allclose(np.diff(t.timestamps), 1 / 15.0)
    step = np.linalg.norm(np.diff(t.positions[:, :2], axis=0), axis=1)
    turn = np.abs((np.diff(t.yaw) + np.pi) % (2 * np.pi) - np.pi)
    assert step.max() <= 0.1 + 1e-9 and turn.max() <= np.radians(5) + 1e-9
    assert not np.any((step > 1e-9) & (turn > 1e-9))  # each step moves or turns, not both
    assert np.all((step > 1e-9) | (turn > 1e-9))
    # moving steps go where the robot faces
    moving = step > 1e-9
    d = np.diff(t.positions[:, :2], axis=0)[moving]
    heading = np.arctan2(d[:, 1], d[:, 0])
    err = (heading - t.yaw[1:][moving] + np.pi) % (2 * np.pi) - np.pi
    assert np.abs(err).max() < 1e-6
    assert t.is_planar()


def test_deterministic_for_a_seed():
    s = get_scene("apartment-2")
    scene_trajectory.cache_clear()
    a = scene_trajectory(s, seed=3)
    scene_trajectory.cache_clear()
    b = scene_trajectory(s, seed=3)
    c = scene_trajectory(s, seed=4)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.quaternions, b.quaternions)
    assert len(a) != len(c) or not np.array_equal(a.positions, c.positions)


def test_max_length_and_rate():
    s = get_scene("apartment-1")
    t = scene_trajectory(s, max_length_m=5.0, rate_hz=30.0)
    assert 5.0 <= t.path_length() <= 5.1
    np.testing.assert_allclose(np.diff(t.timestamps), 1 / 30.0)
    with pytest.raises(TopoevalError, match=r"max_length_m must be positive, got -1\.0"):
        scene_trajectory(s, max_length_m=-1.0)


def test_larger_robot_keeps_its_radius():
    s = get_scene("office-1")
    t = scene_trajectory(s, robot_radius=0.3)
    m = scene_map(s)
    d = _min_clearance(m, t.positions[:, :2])
    assert d.min() >= 0.3


def test_trajectory_in_a_map_without_rooms():
    grid = np.ones((60, 100), np.uint8)
    grid[5:55, 5:45] = 0
    grid[5:55, 55:95] = 0
    grid[25:35, 45:55] = 0  # a doorway joins two rooms
    m = OccupancyMap(grid, 0.1, (2.0, -1.0, 0.0))
    s = map_to_scene(m)
    t = scene_trajectory(s)
    x = t.positions[:, 0]
    assert x.min() < 2.0 + 4.5 and x.max() > 2.0 + 5.5  # both rooms
    assert _min_clearance(scene_map(s, resolution=0.1), t.positions[:, :2]).min() >= RADIUS
