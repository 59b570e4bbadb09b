"""Matterport3D-style .house levels: per-room polygons with gaps at doors become one floor."""

import warnings

import numpy as np
import pytest

from topoeval.assets.house import HouseWarning, join_rooms, load_house_map
from topoeval.assets.regions import RegionWarning, free_regions, vertex_regions, warn_if_split
from topoeval.maps import FREE, OCCUPIED, OccupancyMap
from topoeval.metrics.safety import edges_blocked
from topoeval.metrics.world import GridWorld
from test_assets_house import house_text as room_records

# level 0: a hallway (y 0..1.5) under rooms A and B (y 1.65..5) behind a 0.15 m wall; A's and B's
# doors (x 1.0..1.9 and 5.5..6.4) are where the polygons reach into the wall's opening and leave
# gaps of 0.07 m and 0.09 m; A and B share a 0.15 m wall without a door; room C continues the hallway
# past a 0.2 m gap as long as the hallway is wide (an opening, no wall).
HALL = [(0, 0), (8, 0), (8, 1.5), (6.4, 1.5), (6.4, 1.53), (5.5, 1.53), (5.5, 1.5), (0, 1.5)]
ROOM_A = [(0, 1.65), (1.0, 1.65), (1.0, 1.57), (1.9, 1.57), (1.9, 1.65), (3.9, 1.65), (3.9, 5), (0, 5)]
ROOM_B = [(4.05, 1.65), (5.5, 1.65), (5.5, 1.62), (6.4, 1.62), (6.4, 1.65), (8, 1.65), (8, 5), (4.05, 5)]
ROOM_C = [(8.2, 0), (10, 0), (10, 1.5), (8.2, 1.5)]
# level 1 (z = 3): rooms D and E behind a 0.1 m wall; D's polygon reaches 0.04 m short of E at the door
ROOM_D = [(0, 0), (4, 0), (4, 1), (4.06, 1), (4.06, 2), (4, 2), (4, 3), (0, 3)]
ROOM_E = [(4.1, 0), (7, 0), (7, 3), (4.1, 3)]
REGIONS = [(0, 0.0, HALL), (0, 0.0, ROOM_A), (0, 0.0, ROOM_B), (0, 0.0, ROOM_C), (1, 3.0, ROOM_D), (1, 3.0, ROOM_E)]


def house_text(regions=REGIONS):
    """The records of a real .house file for these rooms (see test_assets_house.house_text)."""
    header = (f"H scan x 0 0 0 0 0 0 0 {len(regions)} 0 2  0 0 0 0 0  0 0 0 10 5 6  0 0 0 0 0",
              "L 0 4 l  5 2.5 1  0 0 0 10 5 2.9  0 0 0 0 0",
              "L 1 2 l  3.5 1.5 4  0 0 3 7 3 5.9  0 0 0 0 0")
    return room_records(regions, header)


@pytest.fixture
def house(tmp_path):
    path = tmp_path / "scan.house"
    path.write_text(house_text())
    return path


def cells(m, points):
    rc = m.world_to_cell(np.array(points, float))
    return [int(m.grid[r, c]) for r, c in rc]


def quiet_load(path, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("error", HouseWarning)
        return load_house_map(path, **kw)


def test_each_level_is_one_floor(house):
    for level in (0, 1):
        m = quiet_load(house, level=level, resolution=0.05)
        _, areas = free_regions(m)
        assert len(areas) == 1, (level, areas)


def test_doorways_open_walls_kept(house):
    m = quiet_load(house, level=0, resolution=0.05)
    doors = [(1.45, 1.53), (1.45, 1.6), (5.95, 1.58), (8.1, 0.75)]  # A's door, B's door, the hallway's end
    assert cells(m, doors) == [FREE] * 4
    walls = [(3.97, 3.0), (3.97, 1.9), (3.0, 1.57), (7.0, 1.57), (0.3, 1.57), (9.0, 2.0), (-0.2, 1.0)]
    assert cells(m, walls) == [OCCUPIED] * 7
    upper = quiet_load(house, level=1, resolution=0.05)
    assert cells(upper, [(4.07, 1.5), (4.07, 0.5), (4.07, 2.5)]) == [FREE, OCCUPIED, OCCUPIED]
    # the rooms' own cells are free as before: joining only adds cells between rooms
    assert int(m.free_mask().sum()) > 0 and cells(m, [(2, 3), (6, 3), (4, 0.75), (9, 0.75)]) == [FREE] * 4


def test_r2r_style_graph_through_the_doors_is_safe(house):
    m = quiet_load(house, level=0, resolution=0.05)
    pos = np.array([[1.45, 0.75, 0], [5.95, 0.75, 0], [9.0, 0.75, 0], [1.45, 3.0, 0], [5.95, 3.0, 0]], float)
    edges = np.array([[0, 1], [1, 2], [0, 3], [1, 4]])
    world = GridWorld(m, "occupied", 0.0)
    assert not edges_blocked(world, pos, edges).any()  # P_obstacle 0
    assert edges_blocked(world, pos, np.array([[3, 4]])).all()  # A to B through their wall
    assert set(vertex_regions(m, pos)) == {1}
    # read room by room (no joining) every edge through a door would cross a wall
    with pytest.warns(HouseWarning, match="level 0 has 4 separate free regions"):
        split = load_house_map(house, level=0, resolution=0.05, join_width=0.0)
    assert edges_blocked(GridWorld(split, "occupied", 0.0), pos, edges).tolist() == [False, True, True, True]
    with pytest.warns(RegionWarning, match="vertices lie in 4 separate free regions"):
        assert warn_if_split(split, pos) == 4


def test_wider_gaps_and_longer_ones_stay_walls(tmp_path):
    # a 0.3 m gap is a wall at the default join width, a doorway at 0.35 m
    a = [(0, 0), (3, 0), (3, 3), (0, 3)]
    b = [(3.3, 0), (6, 0), (6, 1.5), (3.3, 1.5)]
    path = tmp_path / "wide.house"
    path.write_text(house_text([(0, 0.0, a), (0, 0.0, b), (1, 3.0, ROOM_D)]))
    with pytest.warns(HouseWarning, match="2 separate free regions"):
        m = load_house_map(path, level=0, resolution=0.05)
    assert cells(m, [(3.15, 0.75)]) == [OCCUPIED]
    assert cells(quiet_load(path, level=0, resolution=0.05, join_width=0.35), [(3.15, 0.75)]) == [FREE]
    # the same 0.3 m gap along 3 m stays a wall even at 0.35 m: too long for an opening
    c = [(3.3, 0), (6, 0), (6, 3), (3.3, 3)]
    path.write_text(house_text([(0, 0.0, a), (0, 0.0, c), (1, 3.0, ROOM_D)]))
    with pytest.warns(HouseWarning):
        assert cells(load_house_map(path, level=0, resolution=0.05, join_width=0.35), [(3.15, 1.5)]) == [OCCUPIED]
    assert cells(quiet_load(path, level=0, resolution=0.05, join_width=0.35, max_opening=3.5), [(3.15, 1.5)]) == [FREE]


def test_join_rooms_on_a_grid():
    # rooms 1 and 2 two cells apart along 5 rows, but only one cell apart on row 3 (a doorway)
    labels = np.zeros((7, 10), np.int32)
    labels[1:6, 1:4] = 1
    labels[1:6, 6:9] = 2
    labels[3, 4] = 1
    joined = join_rooms(labels, 0.1, join_width=0.25, max_opening=0.2)
    assert joined[3, 5] and not joined[1:3, 4:6].any() and not joined[4:6, 4:6].any()
    # a 0.5 m opening is allowed: the whole two-cell gap opens
    assert join_rooms(labels, 0.1, join_width=0.25, max_opening=0.5)[1:6, 4:6].all()
    # gaps wider than join_width stay
    assert not join_rooms(labels, 0.1, join_width=0.05, max_opening=1.0)[3, 5]
    assert join_rooms(labels, 0.1, join_width=0.1, max_opening=1.0)[3, 5]
    assert not join_rooms(labels, 0.1, join_width=0.0)[3, 5]


def test_free_regions_are_numbered_largest_first():
    g = np.full((5, 10), OCCUPIED, np.uint8)
    g[1:4, 1:3] = FREE  # 6 cells
    g[1:4, 5:9] = FREE  # 12 cells
    g[0, 9] = FREE  # 1 cell: a sliver below min_area (0.25 m^2 is the default; make it smaller)
    m = OccupancyMap(g, 0.5)
    labels, areas = free_regions(m, min_area=0.5)
    assert areas == [3.0, 1.5] and labels[2, 6] == 1 and labels[2, 1] == 2 and labels[0, 9] == 0
    assert vertex_regions(m, [[3.0, 1.0], [0.75, 1.0], [4.9, 0.1], [-5.0, 0.0]], min_area=0.5).tolist() == [1, 2, 0, 0]
