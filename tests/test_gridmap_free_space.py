"""The free space of maps built from scans: free only where a robot-sized disk of free cells covers it."""

from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

from topoeval.errors import InputError
from topoeval.maps import FREE, OCCUPIED, UNKNOWN
from topoeval.recorded import GridAccumulator, carmen_episode, map_from_scans, read_carmen, write_carmen
from topoeval.recorded.gridmap import ROBOT_RADIUS, disk, open_free_space
from topoeval.sim import open_episode
from topoeval.sim.sensors import scan_angles

from _simworld import room_scans

RES = 0.05  # with the robot's 0.18 m: a disk of 3.6 cells, 7 cells across
CARMEN = Path(__file__).resolve().parents[2] / "shared" / "data" / "carmen"


def _room(grid, r0, c0, r1, c1):
    """Free cells r0..r1-1 x c0..c1-1 inside a one-cell occupied wall."""
    grid[r0 - 1:r1 + 1, c0 - 1:c1 + 1] = OCCUPIED
    grid[r0:r1, c0:c1] = FREE


def _corners(r0, c0, r1, c1):
    """The three cells at each corner of a rectangle of free cells that no 3.6-cell disk inside reaches."""
    out = set()
    for r, dr in ((r0, 1), (r1 - 1, -1)):
        for c, dc in ((c0, 1), (c1 - 1, -1)):
            out |= {(r, c), (r + dr, c), (r, c + dc)}
    return out


def _free_cells(grid):
    return {tuple(x) for x in np.argwhere(grid == FREE)}


def test_the_disk_of_the_robot():
    d = disk(ROBOT_RADIUS / RES)
    assert d.shape == (7, 7) and d.sum() == 37  # rows of 3, 5, 7, 7, 7, 5, 3 cells
    assert list(d.sum(axis=1)) == [3, 5, 7, 7, 7, 5, 3]


def test_a_ray_through_a_wall_vanishes_and_the_room_stays():
    g = np.full((40, 70), UNKNOWN, np.uint8)
    _room(g, 5, 5, 25, 25)  # 20 x 20 free cells
    g[15, 25:65] = FREE  # one beam through the east wall (glass) and on outside
    out = open_free_space(g, RES, ROBOT_RADIUS)
    assert np.all(out[15, 25:65] == UNKNOWN)
    room = {(r, c) for r in range(5, 25) for c in range(5, 25)}
    assert _free_cells(out) == room - _corners(5, 5, 25, 25)  # 400 - 12 cells
    assert out[15, 24] == FREE and out[5, 15] == FREE  # next to the walls, beside the beam's exit too
    np.testing.assert_array_equal(out == OCCUPIED, g == OCCUPIED)
    assert g[15, 40] == FREE  # the input is not changed


def test_a_corridor_three_robots_wide_keeps_every_cell_but_its_corners():
    g = np.full((26, 86), UNKNOWN, np.uint8)
    _room(g, 2, 3, 24, 83)  # 22 cells (1.10 m) by 80
    out = open_free_space(g, RES, ROBOT_RADIUS)
    assert _free_cells(out) == _free_cells(g) - _corners(2, 3, 24, 83)
    assert np.all(out[2:24, 10:76] == FREE)  # every cross-section away from the closed ends


def test_passages_narrower_than_the_robot_vanish():
    g = np.full((30, 60), UNKNOWN, np.uint8)
    g[2:10, 5:55] = FREE  # 8 cells: 0.40 m
    g[15:21, 5:55] = FREE  # 6 cells: 0.30 m, less than the robot's 0.36 m
    g[25, 5:55] = FREE  # one cell
    out = open_free_space(g, RES, ROBOT_RADIUS)
    assert np.all(out[2:10, 10:50] == FREE)
    assert not np.any(out[12:] == FREE)


def test_a_door_wider_than_the_robot_keeps_two_rooms_connected():
    g = np.full((30, 56), UNKNOWN, np.uint8)
    g[3:27, 3:53] = OCCUPIED
    g[5:25, 5:25] = FREE  # west room
    g[5:25, 29:49] = FREE  # east room, behind a wall 4 cells (0.20 m) thick
    g[10:20, 25:29] = FREE  # a doorway 10 cells (0.50 m) wide
    out = open_free_space(g, RES, ROBOT_RADIUS)
    assert np.all(out[10:20, 25:29] == FREE)
    labels, n = ndimage.label(out == FREE)
    assert n == 1
    assert _free_cells(g) - _free_cells(out) == _corners(5, 5, 25, 25) | _corners(5, 29, 25, 49)


def test_radius_zero_changes_nothing():
    g = np.full((10, 10), UNKNOWN, np.uint8)
    g[5, :] = FREE
    assert open_free_space(g, RES, 0.0) is g
    acc = GridAccumulator(0.0, 0.0, 2.0, 2.0, 0.1, padding=0)
    acc.add_rays([[0.05, 0.05]], [[1.55, 0.05]], True)
    plain = acc.to_map(crop=False)
    np.testing.assert_array_equal(acc.to_map(crop=False, min_free_radius=0.0).grid, plain.grid)
    opened = acc.to_map(crop=False, min_free_radius=0.1)
    assert plain.free_mask().sum() == 15 and opened.free_mask().sum() == 0 and opened.occupied_mask().sum() == 1


def test_a_disk_wider_than_the_free_space_leaves_no_free_cell():
    g = np.full((10, 10), FREE, np.uint8)
    assert not np.any(open_free_space(g, RES, 0.3) == FREE)  # 13 cells across
    fits = open_free_space(g, RES, 0.2)  # 9 cells across: fits in 10, centred on rows and columns 4 and 5
    assert np.all(fits[4:6] == FREE) and np.all(fits[:, 4:6] == FREE) and fits[0, 0] == UNKNOWN


@pytest.mark.parametrize("bad", [-0.1, float("nan"), float("inf"), "wide"])
def test_bad_radius_is_refused(bad):
    with pytest.raises(InputError, match="min_free_radius must be a number of metres >= 0"):
        open_free_space(np.zeros((3, 3), np.uint8), RES, bad)


def _slow_opening(grid, radius_cells):
    """Reference: a cell stays free when some disk centre within reach has only free cells in its
    disk (cells off the grid are not free); shifts of plain arrays, no morphology library."""
    free = grid == FREE
    h, w = free.shape
    r = int(np.floor(radius_cells))
    offsets = [(dy, dx) for dy in range(-r, r + 1) for dx in range(-r, r + 1) if dy * dy + dx * dx <= radius_cells ** 2]
    padded = np.zeros((h + 2 * r, w + 2 * r), bool)
    padded[r:r + h, r:r + w] = free
    centre = np.ones((h, w), bool)
    for dy, dx in offsets:
        centre &= padded[r + dy:r + dy + h, r + dx:r + dx + w]
    pc = np.zeros_like(padded)
    pc[r:r + h, r:r + w] = centre
    covered = np.zeros((h, w), bool)
    for dy, dx in offsets:
        covered |= pc[r + dy:r + dy + h, r + dx:r + dx + w]
    out = grid.copy()
    out[free & ~covered] = UNKNOWN
    return out


def test_matches_a_slow_reference_on_random_grids():
    rng = np.random.default_rng(7)
    for case in range(40):
        h, w = rng.integers(8, 40, 2)
        blobs = ndimage.binary_dilation(rng.random((h, w)) < 0.05, iterations=int(rng.integers(1, 5)))
        g = np.where(blobs | (rng.random((h, w)) < 0.2), FREE, np.where(rng.random((h, w)) < 0.5, OCCUPIED, UNKNOWN))
        g = g.astype(np.uint8)
        radius = float(rng.choice([0.05, 0.1, 0.15, 0.18, 0.25, 0.4]))
        np.testing.assert_array_equal(open_free_space(g, RES, radius), _slow_opening(g, radius / RES * (1 + 1e-9)),
                                      err_msg=f"case {case}, radius {radius}")


def test_scans_with_a_beam_through_a_window():
    # a 4 x 4 m room scanned from its centre; one beam leaves through the east wall to 9 m
    a = np.linspace(-np.pi, np.pi, 720, endpoint=False)
    r = 2.0 / np.maximum(np.abs(np.cos(a)), np.abs(np.sin(a))) - 1e-6
    r[360] = 9.0  # angle 0
    pose = np.array([[0.02, 0.02, 0.0]])
    plain = map_from_scans(pose, r[None, :], a, resolution=RES)
    opened = map_from_scans(pose, r[None, :], a, resolution=RES, min_free_radius=ROBOT_RADIUS)
    outside = plain.world_to_cell(np.column_stack([np.linspace(2.5, 8.5, 50), np.full(50, 0.02)]))
    assert np.all(plain.grid[outside[:, 0], outside[:, 1]] == FREE)
    assert np.all(opened.grid[outside[:, 0], outside[:, 1]] == UNKNOWN)
    inside = plain.world_to_cell(np.array([[0.0, 0.0], [1.9, 1.0], [-1.0, -1.9], [1.97, 0.02]]))
    assert np.all(opened.grid[inside[:, 0], inside[:, 1]] == FREE)
    rows, cols = np.nonzero(plain.free_mask())
    xy = plain.cell_centers(rows, cols)
    room = int(np.sum(np.all(np.abs(xy) < 2.0, axis=1)))  # the free cells of the room: all but its corners stay
    assert room - 12 <= opened.free_mask().sum() <= room and opened.shape == plain.shape
    np.testing.assert_array_equal(opened.occupied_mask(), plain.occupied_mask())


def test_carmen_episode_opens_its_map_by_default_and_records_it(tmp_path):
    t, ranges, poses, _ = room_scans(20)
    log = write_carmen(tmp_path / "room.log", timestamps=t, ranges=ranges, laser_poses=poses)
    ep = open_episode(carmen_episode(log, tmp_path / "a.episode", noise="none"))
    assert ep.meta["map"]["min_free_radius"] == ROBOT_RADIUS
    plain = open_episode(carmen_episode(log, tmp_path / "b.episode", noise="none", min_free_radius=0))
    assert plain.meta["map"]["min_free_radius"] == 0
    np.testing.assert_array_equal(ep.gt_map.grid, open_free_space(plain.gt_map.grid, RES, ROBOT_RADIUS))
    with pytest.raises(InputError, match="room.log: min_free_radius"):
        carmen_episode(log, tmp_path / "c.episode", min_free_radius=-1)
    assert not (tmp_path / "c.episode").exists()


def test_cli_from_carmen_takes_the_radius(tmp_path, capsys):
    from topoeval.cli import main

    t, ranges, poses, _ = room_scans(10)
    log = write_carmen(tmp_path / "room.log", timestamps=t, ranges=ranges, laser_poses=poses)
    out = tmp_path / "room.episode"
    assert main(["episode", "from-carmen", str(log), "-o", str(out), "--min-free-radius", "0", "-q"]) == 0
    assert open_episode(out).meta["map"]["min_free_radius"] == 0.0
    assert main(["episode", "from-carmen", str(log), "-o", str(out), "--min-free-radius", "-1", "-q"]) == 1
    assert "room.log: min_free_radius must be a number of metres >= 0, got -1.0" in capsys.readouterr().err


@pytest.mark.skipif(not (CARMEN / "orebro-corrected.log.gz").exists(), reason="../shared/data is not available")
@pytest.mark.filterwarnings("ignore::topoeval.recorded.carmen_clock.ClockWarning")
def test_a_real_log_loses_its_ray_fans_and_keeps_its_trajectory():
    log = read_carmen(CARMEN / "orebro-corrected.log.gz")
    rmax = log.max_range()
    scans = np.where((log.ranges > 0) & (log.ranges < rmax), log.ranges, np.inf)
    a = scan_angles(log.beams, log.fov())
    plain = map_from_scans(log.laser_poses, scans, a)
    opened = plain.with_grid(open_free_space(plain.grid, plain.resolution, ROBOT_RADIUS))
    n0, n1 = int(plain.free_mask().sum()), int(opened.free_mask().sum())
    assert n1 < 0.7 * n0  # measured: 568023 -> 322194
    rc = plain.world_to_cell(log.laser_poses[:, :2])
    assert np.all(plain.grid[rc[:, 0], rc[:, 1]] == FREE) and np.all(opened.grid[rc[:, 0], rc[:, 1]] == FREE)
