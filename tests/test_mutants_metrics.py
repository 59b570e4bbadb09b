"""Metric cases whose expected values are worked out by hand (or by tests/reference.py), chosen so
that each catches a mutation of the metric code that the broader suites let through."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from topoeval.graph import TopoGraph
from topoeval.metrics.reconstruct import reconstruct_positions
from topoeval.trajectory import Trajectory

H = math.sqrt(0.5)


def test_se3_reconstruction_with_seven_number_anchor_poses():
    # ground truth: at t=1 the robot is at (1, 2, 3) turned 90 degrees about x; at t=2 at (5, 0, 0), unrotated
    gt = Trajectory(np.array([1.0, 2.0]), np.array([[1.0, 2.0, 3.0], [5.0, 0.0, 0.0]]),
                    np.array([[H, 0, 0, H], [0, 0, 0, 1.0]]))
    verts = [
        # the method believed it stood at (0, 0, 1), unrotated: the vertex is 1 m to its left (robot y)
        {"id": "a", "position": [0.0, 1.0, 1.0], "t": 1.0, "attributes": {"anchor_pose": [0, 0, 1, 0, 0, 0, 1]}},
        # the method believed it was turned 90 degrees about x: world z above it is its robot y
        {"id": "b", "position": [0.0, 0.0, 1.0], "t": 2.0, "attributes": {"anchor_pose": [0, 0, 0, H, 0, 0, H]}},
    ]
    g = TopoGraph.from_lists(verts, [("a", "b")])
    pos, mode = reconstruct_positions(g, gt, None)
    assert mode == "se3+anchor_poses"
    # a: robot y (0, 1, 0) turned about x is world z: (1, 2, 3) + (0, 0, 1); b: robot y at (5, 0, 0)
    np.testing.assert_allclose(pos, [[1.0, 2.0, 4.0], [5.0, 1.0, 0.0]], atol=1e-12)


# --- SPL's cap: a leg sum shorter than the true path ---------------------------------------------
def test_spl_is_capped_when_the_legs_cut_through_a_wall():
    from topoeval.metrics.navigation import NavPairs, navigate
    from topoeval.metrics.world import GridWorld
    from worlds import two_rooms

    # two vertices beside the wall x in [5, 6] of the left room; the start below them, the goal
    # beyond the wall: start -> u 0.4, u -> v 1, v -> goal 1.6 straight through the wall
    w = GridWorld(two_rooms())
    start, goal = np.array([[4.5, 0.5]]), np.array([[6.5, 1.5]])
    # the true path goes round the door jambs (5, 2) and (6, 2)
    gt = math.hypot(0.5, 1.5) + 1.0 + math.hypot(0.5, 0.5)
    assert w.shortest_path_lengths(start, goal)[0] == pytest.approx(gt, abs=1e-9)
    g = TopoGraph.from_lists([("u", (4.9, 0.5)), ("v", (4.9, 1.5))], [("u", "v")], frame="ground_truth")
    out = navigate(w, g.positions, g.edges, np.zeros(1, bool), NavPairs(start, goal, np.array([gt]), 25))
    assert out.success[0] and out.start_vertex[0] == 0 and out.goal_vertex[0] == 1
    assert out.graph_lengths[0] == pytest.approx(1.0)
    assert 0.4 + 1.0 + 1.6 < gt  # the leg sum is shorter than the true path, so only the cap keeps SPL at 1
    assert out.spl[0] == 1.0
    # the strict variant refuses the leg through the wall
    assert not out.success_strict[0] and out.spl_strict[0] == 0.0 and out.strict_reason[0] == "leg_blocked"


# --- unknown cells ---------------------------------------------------------------------------------
def corridor_with_unknown_cell():
    from topoeval.maps import UNKNOWN, OccupancyMap
    from worlds import corridor

    g = corridor().grid.copy()
    g[1, 5] = UNKNOWN  # the corridor cell x in [5, 6]
    return OccupancyMap(g, 1.0)


@pytest.mark.filterwarnings("ignore:.*regions")  # the unknown cell splits the corridor in two
@pytest.mark.parametrize("unknown_as, crossing, regions, length", [("occupied", 1, 2, math.inf), ("free", 0, 1, 9.0)])
def test_unknown_cells_count_as_asked(unknown_as, crossing, regions, length):
    from topoeval.config import EvalConfig
    from topoeval.metrics import evaluate
    from topoeval.metrics.world import GridWorld

    m = corridor_with_unknown_cell()
    w = GridWorld(m, unknown_as)
    assert w.raw_regions[1] == regions
    assert w.shortest_path_lengths(np.array([[0.5, 1.5]]), np.array([[9.5, 1.5]]))[0] == length
    g = TopoGraph.from_lists([(i, (x, 1.5)) for i, x in enumerate((0.5, 2.5, 4.5, 6.5, 8.5))],
                             [(i, i + 1) for i in range(4)], frame="ground_truth")
    r = evaluate(g, m, config=EvalConfig(nav_pairs=0, run_height_sweep="never", unknown_as=unknown_as))
    # one of the four edges, 4.5 -> 6.5, crosses the unknown cell
    assert r["p_obstacle"] == crossing / 4


def test_unknown_cells_are_occupied_by_default():
    from topoeval.config import EvalConfig
    from topoeval.metrics.world import GridWorld

    assert EvalConfig().unknown_as == "occupied"
    assert GridWorld(corridor_with_unknown_cell()).raw_blocked[1].tolist() == [0] * 5 + [1] + [0] * 4


# --- coverage radius: the boundary is inclusive -----------------------------------------------------
try:
    from hypothesis import given, settings
    from hypothesis import strategies as st
except ImportError:  # pragma: no cover
    given = None


if given is not None:
    @settings(max_examples=40, deadline=None)
    @given(st.integers(0, 7), st.integers(0, 7), st.sampled_from([(1, 0), (2, 0), (3, 0), (3, 4), (0, 5)]))
    def test_coverage_radius_boundary_cells_are_covered(i, j, offset):
        """On an open 8 x 8 map of 1 m cells a viewpoint at a cell centre covers exactly the cells whose
        centres are at most the radius away; radii equal to a centre distance (3-4-5) test the edge."""
        from topoeval.maps import OccupancyMap
        from topoeval.metrics.connectivity import coverage_mask
        from topoeval.metrics.world import GridWorld

        radius = float(math.hypot(*offset))  # exact: 1, 2, 3, 5, 5
        w = GridWorld(OccupancyMap(np.zeros((8, 8), np.uint8), 1.0))
        got = coverage_mask(w, np.array([[j + 0.5, i + 0.5]]), np.ones((8, 8), bool), radius)
        rows, cols = np.mgrid[0:8, 0:8]
        expected = (rows - i) ** 2 + (cols - j) ** 2 <= int(radius) ** 2  # integer arithmetic: no rounding
        assert np.array_equal(got, expected)


# --- SE(2) reconstruction with turned poses ----------------------------------------------------------
S60, C60 = math.sin(math.pi / 3), math.cos(math.pi / 3)
# yaw 60 degrees after a roll of 60 degrees about x: (qx, qy, qz, qw) = (c30 s30, s30 s30, s30 c30, c30 c30);
# every term of the yaw formula differs from the others, and the yaw read from it is 60 degrees
C30, S30 = math.cos(math.pi / 6), math.sin(math.pi / 6)
TILTED_YAW60 = [C30 * S30, S30 * S30, S30 * C30, C30 * C30]
# the robot at (2, 1), turned 60 degrees; (2 + sin 60, 1 - cos 60) is 1 m to its right (robot -y)
SE2_EXPECTED = [2 + S60, 1 - C60, 0.7]


def _gt(quat, t=(0.0, 1.0)):
    return Trajectory(np.array(t), np.array([[0.0, 0.0, 0.0], [2.0, 1.0, 0.0]]), np.array([[0, 0, 0, 1.0], quat]))


def test_se2_reconstruction_turns_by_both_yaws():
    # the method believed it stood at (1, 0) turned 90 degrees: the vertex (2, 0) is 1 m to its right
    est = Trajectory(np.array([0.0, 1.0]), np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]),
                     np.array([[0, 0, 0, 1.0], [0, 0, H, H]]))
    g = TopoGraph.from_lists([{"id": "a", "position": [2.0, 0.0, 0.7], "t": 1.0}])
    pos, mode = reconstruct_positions(g, _gt([0, 0, 0.5, C30]), est)
    assert mode == "se2"
    np.testing.assert_allclose(pos, [SE2_EXPECTED], atol=1e-12)
    # SE(2) asked for on a tilted trajectory: only the yaw of the tilted pose is used
    pos, mode = reconstruct_positions(g, _gt(TILTED_YAW60), est, mode="se2")
    assert mode == "se2"
    np.testing.assert_allclose(pos, [SE2_EXPECTED], atol=1e-12)
    # an anchor time 0.3 s after the trajectory ends takes its last pose when the tolerance allows it
    late = TopoGraph.from_lists([{"id": "a", "position": [2.0, 0.0, 0.7], "t": 1.3}])
    pos, _ = reconstruct_positions(late, _gt([0, 0, 0.5, C30]), est, time_tolerance=0.5)
    np.testing.assert_allclose(pos, [SE2_EXPECTED], atol=1e-12)
    # and in SE(3), where both trajectories are looked up with that tolerance (yaw-only turns: the same place)
    pos, mode = reconstruct_positions(late, _gt([0, 0, 0.5, C30]), est, mode="se3", time_tolerance=0.5)
    assert mode == "se3"
    np.testing.assert_allclose(pos, [SE2_EXPECTED], atol=1e-12)


def test_se2_reconstruction_with_three_number_anchor_poses():
    # [x, y, yaw] = (1, 0, 90 degrees): the same belief as the estimated trajectory above
    g = TopoGraph.from_lists([{"id": "a", "position": [2.0, 0.0, 0.7], "t": 1.0,
                               "attributes": {"anchor_pose": [1.0, 0.0, math.pi / 2]}}])
    pos, mode = reconstruct_positions(g, _gt([0, 0, 0.5, C30]), None)
    assert mode == "se2+anchor_poses"
    np.testing.assert_allclose(pos, [SE2_EXPECTED], atol=1e-12)


@pytest.mark.parametrize("meta, name", [({"source": "g.json"}, "g.json"), (None, "graph")])
def test_a_malformed_anchor_pose_names_the_graph(meta, name):
    from topoeval.errors import InputError
    from topoeval.metrics.reconstruct import anchor_poses

    g = TopoGraph.from_lists([{"id": "a", "position": [0.0, 0.0], "t": 1.0, "attributes": {"anchor_pose": [1, 2]}}],
                             meta=meta)
    with pytest.raises(InputError, match="^" + re.escape(f"{name}: vertex 'a': anchor_pose must be [x, y, yaw] or "
                                                         "[x, y, z, qx, qy, qz, qw]") + "$"):
        anchor_poses(g)


def test_se3_reconstruction_with_three_number_anchor_poses_on_a_tilted_trajectory():
    # the belief [x, y, yaw] = (1, 0, 90 degrees) sits at z = 0; the true pose is tilted, so SE(3) is used
    g = TopoGraph.from_lists([{"id": "a", "position": [2.0, 0.0, 0.7], "t": 1.0,
                               "attributes": {"anchor_pose": [1.0, 0.0, math.pi / 2]}}])
    pos, mode = reconstruct_positions(g, _gt(TILTED_YAW60), None)
    assert mode == "se3+anchor_poses"
    # in the believed robot frame the vertex is (0, -1, 0.7); then roll 60 degrees about x, yaw 60 about z
    rx = np.array([[1, 0, 0], [0, C60, -S60], [0, S60, C60]])
    rz = np.array([[C60, -S60, 0], [S60, C60, 0], [0, 0, 1]])
    np.testing.assert_allclose(pos, [rz @ rx @ [0.0, -1.0, 0.7] + [2.0, 1.0, 0.0]], atol=1e-12)


@pytest.mark.parametrize("meta, name", [({"source": "g.json"}, "g.json"), (None, "graph")])
def test_a_non_finite_anchor_pose_names_the_graph(meta, name):
    from topoeval.errors import InputError
    from topoeval.metrics.reconstruct import anchor_poses

    g = TopoGraph.from_lists([{"id": "a", "position": [0.0, 0.0], "t": 1.0,
                               "attributes": {"anchor_pose": [1.0, math.nan, 0.0]}}], meta=meta)
    with pytest.raises(InputError, match="^" + re.escape(f"{name}: an anchor_pose has NaN or infinite values") + "$"):
        anchor_poses(g)


# --- the region pairs are drawn from, and the trajectory's regions ------------------------------------
def split_rooms():
    from topoeval.maps import OccupancyMap

    g = np.zeros((4, 9), np.uint8)
    g[:, 5] = 1  # region 1: x in [0, 5], 20 cells; region 2: x in [6, 9], 12 cells
    return OccupancyMap(g, 1.0)


@pytest.mark.parametrize("gt, region_cells, x_range", [
    (None, 20, (0, 5)), (np.array([[7.5, 1.5], [8.5, 0.5]]), 12, (6, 9)),
    # poses only on the wall: the largest region
    (np.array([[5.5, 1.5]]), 20, (0, 5)),
])
def test_sample_pairs_draws_from_the_trajectory_region(gt, region_cells, x_range):
    from topoeval.metrics.navigation import sample_pairs
    from topoeval.metrics.world import GridWorld

    w = GridWorld(split_rooms())
    p = sample_pairs(w, 30, 4, gt)
    assert p.region_cells == region_cells and p.starts.shape == p.goals.shape == (30, 2)
    for pts in (p.starts, p.goals):
        assert np.all((pts[:, 0] > x_range[0]) & (pts[:, 0] < x_range[1])) and np.all(pts % 1 == 0.5)
    assert not np.any(np.all(p.starts == p.goals, axis=1))
    # each room is convex: the true lengths are the straight ones
    np.testing.assert_allclose(p.gt_lengths, np.linalg.norm(p.starts - p.goals, axis=1), rtol=1e-12)
    again, other = sample_pairs(w, 30, 4, gt), sample_pairs(w, 30, 5, gt)
    assert np.array_equal(again.starts, p.starts) and np.array_equal(again.goals, p.goals)
    assert not np.array_equal(other.starts, p.starts)
    assert len(sample_pairs(w, 0, 4, gt).starts) == 0


def test_trajectory_regions():
    from topoeval.maps import OccupancyMap
    from topoeval.metrics.connectivity import trajectory_regions
    from topoeval.metrics.world import GridWorld

    w = GridWorld(split_rooms())
    assert trajectory_regions(w, None).tolist() == [1]  # the largest
    assert trajectory_regions(w, np.zeros((0, 2))).tolist() == [1]
    assert trajectory_regions(w, np.array([[7.5, 1.5]])).tolist() == [2]
    assert trajectory_regions(w, np.array([[7.5, 1.5], [0.5, 0.5], [5.5, 0.5], [7.5, 2.5]])).tolist() == [1, 2]
    assert trajectory_regions(w, np.array([[5.5, 0.5], [-3.0, 0.0]])).tolist() == [1]  # wall and outside only
    g = np.zeros((4, 9), np.uint8)
    g[:, 2] = 1  # now the right region is the larger
    assert trajectory_regions(GridWorld(OccupancyMap(g, 1.0)), None).tolist() == [2]
    out = trajectory_regions(GridWorld(OccupancyMap(np.ones((3, 3), np.uint8), 1.0)), np.array([[1.5, 1.5]]))
    assert out.dtype == np.int32 and out.shape == (0,)


def small_regions():
    from topoeval.maps import OccupancyMap

    g = np.ones((3, 7), np.uint8)
    g[1, 1:3] = 0  # region 1: two cells side by side, centres x = 1.5 and 2.5
    g[1, 4] = 0  # region 2: one cell, centre x = 4.5
    return OccupancyMap(g, 1.0)


def test_draw_pairs_in_one_region():
    from topoeval.metrics.navigation import draw_pairs
    from topoeval.metrics.world import GridWorld

    w = GridWorld(small_regions())
    p = draw_pairs(w, [1], 40, 0)
    # the only pairs of two different cells: 1.5 -> 2.5 and back, 1 m apart
    assert p.region_cells == 2 and p.starts.shape == (40, 2)
    assert set(p.starts[:, 0].tolist()) == {1.5, 2.5} and np.all(p.starts[:, 0] + p.goals[:, 0] == 4.0)
    assert p.gt_lengths.tolist() == [1.0] * 40
    assert len(draw_pairs(w, [1], 1, 0).starts) == 1
    # one cell, no region (0: the walls) or no pairs asked: nothing to draw
    for labels, n, cells in (([2], 5, 1), ([0], 5, 0), ([1], 0, 2)):
        e = draw_pairs(w, labels, n, 0)
        assert e.region_cells == cells and e.starts.shape == e.goals.shape == (0, 2) and e.gt_lengths.shape == (0,)
    # the goals of a larger region spread over it
    big = draw_pairs(GridWorld(split_rooms()), [2], 30, 0)
    assert big.region_cells == 12 and len(np.unique(big.goals, axis=0)) > 2


def test_draw_pairs_over_several_regions():
    from topoeval.metrics.navigation import draw_pairs
    from topoeval.metrics.world import GridWorld

    w = GridWorld(split_rooms())
    p = draw_pairs(w, [1, 2], 60, 0)
    assert p.region_cells == 32
    left = p.starts[:, 0] < 5
    assert 0 < left.sum() < 60  # starts in both regions, each goal in its start's region
    assert np.array_equal(p.goals[:, 0] < 5, left) and not np.any(np.all(p.starts == p.goals, axis=1))
    np.testing.assert_allclose(p.gt_lengths, np.linalg.norm(p.starts - p.goals, axis=1), rtol=1e-12)
    # a region of one cell is left out: every pair is in the two-cell region
    q = draw_pairs(GridWorld(small_regions()), [1, 2], 20, 0)
    assert q.region_cells == 2 and set(q.starts[:, 0].tolist()) <= {1.5, 2.5}
    assert draw_pairs(GridWorld(small_regions()), [2], 20, 0).region_cells == 1


def test_se2_anchor_pose_turned_by_sixty_degrees():
    # belief (1, 0), yaw 60 degrees; the vertex at (2, -1) in that robot frame (both parts non-zero, so
    # every entry of the rotation matters); the true pose (2, 1), yaw 60, puts it at (2, 1) + R60 (2, -1)
    rel = [2 * C60 + S60, 2 * S60 - C60]
    g = TopoGraph.from_lists([{"id": "a", "position": [1 + rel[0], rel[1], 0.7], "t": 1.0,
                               "attributes": {"anchor_pose": [1.0, 0.0, math.pi / 3]}}])
    pos, mode = reconstruct_positions(g, _gt([0, 0, 0.5, C30]), None)
    assert mode == "se2+anchor_poses"
    np.testing.assert_allclose(pos, [[2 + rel[0], 1 + rel[1], 0.7]], atol=1e-12)


def test_draw_pairs_leaves_out_the_walls_label():
    from topoeval.metrics.navigation import draw_pairs
    from topoeval.metrics.world import GridWorld

    p = draw_pairs(GridWorld(split_rooms()), [0, 2], 20, 0)
    assert p.region_cells == 12 and np.all(p.starts[:, 0] > 6) and np.all(p.goals[:, 0] > 6)


def test_trajectory_regions_are_those_of_the_raw_map():
    from topoeval.maps import OccupancyMap
    from topoeval.metrics.connectivity import trajectory_regions
    from topoeval.metrics.world import GridWorld

    g = np.zeros((10, 21), np.uint8)
    g[:, 10] = 1
    g[4:6, 10] = 0  # a door 0.2 m wide: one region raw, two once inflated by 0.18 m
    w = GridWorld(OccupancyMap(g, 0.1), inflate_radius=0.18)
    assert w.raw_regions[1] == 1 and w.regions[1] == 2
    out = trajectory_regions(w, np.array([[1.55, 0.55]]))
    assert out.tolist() == [1]
    assert trajectory_regions(w, None).dtype == np.int32


# --- paths over several edges, inflation, timings and messages ------------------------------------
def corridor_chain():
    # three vertices along the corridor's centre line y = 1.5, 4 m apart
    return TopoGraph.from_lists([("u", (0.5, 1.5)), ("v", (4.5, 1.5)), ("w", (8.5, 1.5))],
                                [("u", "v"), ("v", "w")], frame="ground_truth")


def test_navigation_over_a_path_of_two_edges():
    from topoeval.metrics.navigation import NavPairs, navigate
    from topoeval.metrics.world import GridWorld
    from worlds import corridor

    g = corridor_chain()
    pairs = NavPairs(np.array([[0.5, 1.5]]), np.array([[8.5, 1.5]]), np.array([8.0]), 10)
    out = navigate(GridWorld(corridor()), g.positions, g.edges, np.zeros(2, bool), pairs)
    assert out.success[0] and out.start_vertex[0] == 0 and out.goal_vertex[0] == 2
    assert out.graph_lengths[0] == 8.0 and out.spl[0] == 1.0
    # the first edge met walking back from the goal that is blocked: v-w (edge 1)
    out = navigate(GridWorld(corridor()), g.positions, g.edges, np.array([False, True]), pairs)
    assert not out.success[0] and out.spl[0] == 0.0


def test_navigation_family_with_inflated_obstacles():
    from topoeval.config import EvalConfig
    from topoeval.metrics import navigation_family
    from topoeval.metrics.navigation import NavPairs
    from topoeval.metrics.world import GridWorld
    from worlds import corridor

    g = corridor_chain()
    world = GridWorld(corridor(), inflate_radius=0.18)
    pairs = NavPairs(np.array([[0.5, 1.5]]), np.array([[8.5, 1.5]]), np.array([8.0]), 10)
    values = navigation_family(g, world, g.positions, np.zeros(2, bool), pairs,
                               EvalConfig(inflate=True, robot_radius=0.18))[0]
    # the centre line stays 0.5 m from both walls, clear of the 0.18 m inflation
    assert values == {"success": 1.0, "spl": 1.0, "success_strict": 1.0, "spl_strict": 1.0}


def test_ground_truth_messages_and_navigation_cells():
    from topoeval.config import EvalConfig
    from topoeval.errors import InputError
    from topoeval.maps import OccupancyMap
    from topoeval.metrics.ground_truth import build_ground_truth
    from worlds import corridor

    one_cell = OccupancyMap(np.array([[1, 0, 1]], np.uint8), 1.0)  # no source: named "map"
    with pytest.raises(InputError, match="^" + re.escape(
            "map: there are fewer than 2 free cells in the scored region to draw navigation pairs from; "
            "set nav_pairs=0 to score without navigation") + "$"):
        build_ground_truth(one_cell, EvalConfig(nav_pairs=3))
    assert build_ground_truth(corridor(), EvalConfig(nav_pairs=3)).summary["navigation_cells"] == 10


def test_evaluate_timings_and_the_graph_named_in_messages():
    import time

    from topoeval.config import EvalConfig
    from topoeval.errors import InputError
    from topoeval.metrics import evaluate
    from worlds import corridor

    g = corridor_chain()
    t0 = time.perf_counter()
    r = evaluate(g, corridor(), config=EvalConfig(nav_pairs=3))
    elapsed = time.perf_counter() - t0
    assert set(r.timings) == {"reconstruction", "nav_ground_truth_paths", "components", "coverage", "consistency",
                              "p_obstacle", "navigation", "total"}
    assert all(isinstance(v, float) and 0.0 <= v <= r.timings["total"] <= elapsed + 1e-6 for v in r.timings.values())
    outside = TopoGraph.from_lists([("a", (0.5, 1.5)), ("b", (20.0, 1.5))], frame="ground_truth",
                                   meta={"source": "g.json"})
    with pytest.raises(InputError, match=r"^g\.json: 1 vertices lie outside the map"):
        evaluate(outside, corridor(), config=EvalConfig(nav_pairs=3))


def test_region_significance_counts_square_metres_not_cells():
    from topoeval.maps import OccupancyMap
    from topoeval.metrics.ground_truth import select_regions
    from topoeval.metrics.world import GridWorld

    # 10 cm cells: a 5 x 5 block (0.25 m^2, just significant) and a 2 x 2 one (0.04 m^2, a sliver)
    g = np.ones((7, 12), np.uint8)
    g[1:6, 1:6] = 0
    g[1:3, 8:10] = 0
    summary = select_regions(GridWorld(OccupancyMap(g, 0.1)), "auto", None)[2]
    assert summary["regions"] == 1 and summary["all_regions"] == 2 and summary["chosen"] == "largest"


def test_region_number_may_be_a_numpy_integer_and_other_settings_are_refused():
    from topoeval.maps import OccupancyMap
    from topoeval.metrics.ground_truth import select_regions
    from topoeval.metrics.world import GridWorld

    # 10 cm cells: a 5 x 5 block (25 cells, region 1) and a 3 x 3 one (9 cells, region 2)
    g = np.ones((7, 12), np.uint8)
    g[1:6, 1:6] = 0
    g[1:4, 8:11] = 0
    world = GridWorld(OccupancyMap(g, 0.1))
    scored, _, summary = select_regions(world, np.int64(2), None)
    assert summary["setting"] == 2 and type(summary["setting"]) is int and summary["chosen"] == "region 2"
    assert summary["share"] == 9 / 34 and len(scored) == 1
    for bad in (True, 2.0, None):
        with pytest.raises(ValueError, match=r"^region must be auto, largest, all, a region number or a point"):
            select_regions(world, bad, None)


def test_a_ground_truth_checked_against_an_unnamed_other_map():
    from topoeval.config import EvalConfig
    from topoeval.errors import TopoevalError
    from topoeval.maps import OccupancyMap
    from topoeval.metrics.ground_truth import build_ground_truth
    from worlds import corridor

    cfg = EvalConfig(nav_pairs=3)
    gt = build_ground_truth(corridor(), cfg)
    other = OccupancyMap(np.zeros((3, 10), np.uint8), 1.0)  # no source
    with pytest.raises(TopoevalError, match="^the ground truth was built for another map than this one$"):
        gt.check(other, cfg, None)


def test_inflated_edge_check_uses_both_ends_and_failed_pairs_are_named():
    from topoeval.config import EvalConfig
    from topoeval.maps import OccupancyMap
    from topoeval.metrics import navigation_family
    from topoeval.metrics.navigation import NavPairs
    from topoeval.metrics.world import GridWorld

    # 10 cm cells: two rooms, x in [0, 5] and [6, 11], y in [0, 5], a wall between with a door at y in [2, 3].
    # a-b runs along y = 2.05 through the door: clear of the walls, but through the door's bottom row of
    # cells, whose centre is 0.1 m from the jamb's, so inflated by 0.18 m; both ends are a metre from any wall
    grid = np.zeros((50, 110), np.uint8)
    grid[:, 50:60] = 1
    grid[20:30, 50:60] = 0
    rooms = OccupancyMap(grid, 0.1)
    g = TopoGraph.from_lists([("a", (4.0, 2.05)), ("b", (7.0, 2.05))], [("a", "b")], frame="ground_truth")
    world = GridWorld(rooms, inflate_radius=0.18)
    pairs = NavPairs(np.array([[3.5, 2.5]]), np.array([[7.5, 2.5]]), np.array([4.0]), 5100)
    values, diag, _ = navigation_family(g, world, g.positions, np.zeros(1, bool), pairs,
                                        EvalConfig(inflate=True, robot_radius=0.18))
    assert values == {"success": 0.0, "spl": 0.0, "success_strict": 0.0, "spl_strict": 0.0}
    nav = diag["navigation"]
    assert nav["pairs"] == 1 and nav["region_cells"] == 5100 and nav["strict_leg_failures"] == 0
    (f,) = nav["failed_pairs"]
    assert f["pair"] == 0 and f["start"] == [3.5, 2.5] and f["goal"] == [7.5, 2.5] and not f["strict_only"]
    assert f["u"] == "a" and f["v"] == "b" and f["blocked_edge"] == ["a", "b"]
    assert nav["failure_reasons"] == {f["reason"]: 1}
    # without inflation the same edge is clear
    values = navigation_family(g, GridWorld(rooms), g.positions, np.zeros(1, bool), pairs, EvalConfig())[0]
    assert values["success"] == 1.0


def test_consistency_sweep_entries_by_hand():
    from topoeval.config import EvalConfig
    from topoeval.metrics import consistency_family

    # u-v 0.6 m apart in truth, 1.2 m in the map: ratio 0.5; u-w 1.5 m apart, only within delta 2
    g = TopoGraph.from_lists([("u", (0.0, 0.0)), ("v", (0.6, 0.0)), ("w", (0.0, 1.5))], frame="ground_truth")
    gt = np.array([[0.0, 0.0, 0], [0.6, 0.0, 0], [0.0, 1.5, 0]])
    est = np.array([[0.0, 0.0, 0], [1.2, 0.0, 0], [0.0, 1.5, 0]])
    values, diag, _ = consistency_family(g, gt, est, EvalConfig(consistency_delta=1.0, delta_sweep=(0.5, 1.0, 2.0)))
    assert values == {"consistency": 0.5, "consistency_pairs": 1}
    # delta 2: u-v 0.5, u-w 1, v-w: truth 1.6155, map 1.9209 -> 0.84101
    vw = np.hypot(0.6, 1.5) / np.hypot(1.2, 1.5)
    sweep = diag["consistency"]["sweep"]
    assert sweep[:2] == [{"delta": 0.5, "consistency": 1.0, "pairs": 0}, {"delta": 1.0, "consistency": 0.5, "pairs": 1}]
    assert sweep[2]["delta"] == 2.0 and sweep[2]["pairs"] == 3 and sweep[2]["consistency"] == pytest.approx((0.5 + 1 + vw) / 3)


def test_split_vertices_warning_lists_regions_by_rank():
    from topoeval.assets.regions import RegionWarning
    from topoeval.maps import OccupancyMap
    from topoeval.metrics import warn_split_vertices
    from topoeval.metrics.world import GridWorld

    # rows 1-3 (so either row order gives y = 2.5 for row 2): a 3 x 2 room at columns 1-2, met first
    # in scan order, and a 3 x 6 room at columns 5-10, the larger, so region 1
    g = np.ones((5, 12), np.uint8)
    g[1:4, 1:3] = 0
    g[1:4, 5:11] = 0
    pos = np.array([[1.5, 2.5, 0], [6.5, 2.5, 0], [9.5, 2.5, 0]])
    with pytest.warns(RegionWarning, match=r"^g\.json: the graph's vertices lie in 2 separate free regions of the map "
                      r"\(2 in region 1, 1 in region 2\); paths between them count as impossible$"):
        assert warn_split_vertices(GridWorld(OccupancyMap(g, 1.0)), pos, "g.json") == 2


def test_split_free_space_warning_names_an_unnamed_map_as_map():
    from topoeval.assets.regions import RegionWarning
    from topoeval.maps import OccupancyMap
    from topoeval.metrics.ground_truth import select_regions
    from topoeval.metrics.world import GridWorld

    # 1 m cells, no source: a 3 x 2 room (6 m^2) and a 3 x 6 room (18 m^2, region 1, 75% of 24 m^2)
    g = np.ones((5, 12), np.uint8)
    g[1:4, 1:3] = 0
    g[1:4, 5:11] = 0
    with pytest.warns(RegionWarning, match=r"^map: the free space is split into 2 regions \(of at least 0\.25 m\^2\); "
                      r"scoring the largest, region 1, 75% of the free space \(choose with region=all"):
        summary = select_regions(GridWorld(OccupancyMap(g, 1.0)), "auto", None)[2]
    assert summary == {"setting": "auto", "chosen": "largest", "scored": [1], "regions": 2, "all_regions": 2,
                       "share": 0.75}


def test_coverage_along_a_corridor_many_tiles_long():
    from topoeval.maps import OccupancyMap
    from topoeval.metrics.connectivity import coverage_mask
    from topoeval.metrics.world import GridWorld

    # 10 cm cells, a corridor 100 cells long (7 tiles of 16): viewpoints at x = 2.0 and 8.0 m see,
    # within 1 m, the cells whose centres lie 0.05-0.95 m away: 20 cells each, in tiles 0-1 and 4-5
    g = np.ones((3, 100), np.uint8)
    g[1] = 0
    world = GridWorld(OccupancyMap(g, 0.1))
    mask = coverage_mask(world, np.array([[2.0, 0.15], [8.0, 0.15]]), g == 0, 1.0)
    assert np.flatnonzero(mask[1]).tolist() == list(range(10, 30)) + list(range(70, 90))
    assert mask.sum() == 40


def test_region_numbers_of_equal_sized_regions_follow_scan_order():
    from topoeval.maps import OccupancyMap
    from topoeval.metrics.ground_truth import region_ids
    from topoeval.metrics.world import GridWorld

    # one row: 60 regions of 1, 2, 1, 2, ... cells between single wall cells, labelled 1-60 left to
    # right; the 2-cell ones come first (larger), each size in scan order, which needs a stable sort
    row = []
    for k in range(60):
        row += [0] * (1 + k % 2) + [1]
    world = GridWorld(OccupancyMap(np.array([row], np.uint8), 1.0))
    assert region_ids(world).tolist() == list(range(2, 61, 2)) + list(range(1, 60, 2))


def test_evaluate_positions_times_the_ground_truth_it_builds():
    import time

    from topoeval.config import EvalConfig
    from topoeval.metrics import evaluate_positions
    from topoeval.metrics.world import GridWorld
    from worlds import corridor

    g = corridor_chain()
    t0 = time.perf_counter()
    *_, timings = evaluate_positions(g, g.positions, GridWorld(corridor()), EvalConfig(nav_pairs=3))
    elapsed = time.perf_counter() - t0
    assert list(timings) == ["nav_ground_truth_paths", "components", "coverage", "consistency", "p_obstacle",
                             "navigation"]
    assert all(0.0 <= v <= elapsed + 1e-6 for v in timings.values())
    assert sum(timings.values()) <= elapsed + 1e-5


def test_landmarks_spread_farthest_first_by_hand():
    from topoeval.metrics._pair_search import landmarks

    # corners 0 - 1 - 2 on a path, edges of length 1 and 2 (CSR, both directions)
    indptr = np.array([0, 1, 3, 4])
    indices = np.array([1, 0, 2, 1])
    weights = np.array([1.0, 1.0, 2.0, 2.0])
    # the first landmark is the corner farthest from corner 0 (2), the second the one farthest from it (0)
    assert landmarks(indptr, indices, weights, 2).tolist() == [[3.0, 0.0], [2.0, 1.0], [0.0, 3.0]]


def test_a_graph_with_every_vertex_kept_is_scored_as_given():
    from topoeval.config import EvalConfig
    from topoeval.metrics import evaluate
    from worlds import corridor

    g = TopoGraph.from_lists([("u", (0.5, 1.5)), ("v", (4.5, 1.5))], [("u", "v"), ("v", "u")], frame="ground_truth")
    assert g.meta == {"dropped_duplicate_edges": 1}
    r = evaluate(g, corridor(), config=EvalConfig(nav_pairs=3))
    assert r.details["graph"].meta == {"dropped_duplicate_edges": 1} and r.details["kept"].tolist() == [True, True]


def test_paths_from_a_point_on_an_obstacle_face():
    import reference as ref
    from topoeval.maps import OccupancyMap
    from topoeval.metrics.world import GridWorld

    # one blocked cell (column 1 of row 0) under a free row; a point on its left or right face goes
    # up the face, over the top (1 cell) and down to the cell centre beyond: 0.5 + 1 + sqrt(0.5)
    g = np.array([[0, 1, 0, 0], [0, 0, 0, 0]], np.uint8)
    starts = np.array([[1.0, 0.5], [2.5, 0.5], [2.0, 0.5], [0.5, 0.5]])
    goals = np.array([[2.5, 0.5], [1.0, 0.5], [0.5, 0.5], [2.0, 0.5]])
    got = GridWorld(OccupancyMap(g, 1.0)).shortest_path_lengths(starts, goals)
    assert np.allclose(got, 1.5 + math.sqrt(0.5), rtol=0, atol=1e-12)
    assert all(abs(ref.shortest_path(g, tuple(s), tuple(t)) - d) < 1e-12 for s, t, d in zip(starts, goals, got))


def test_navigation_without_vertices_has_no_graph_lengths():
    from topoeval.metrics.navigation import NavPairs, navigate
    from topoeval.metrics.world import GridWorld
    from worlds import corridor

    pairs = NavPairs(np.array([[0.5, 1.5], [2.5, 1.5]]), np.array([[8.5, 1.5], [9.5, 1.5]]), np.array([8.0, 7.0]), 10)
    out = navigate(GridWorld(corridor()), np.zeros((0, 3)), np.zeros((0, 2), np.int64), np.zeros(0, bool), pairs)
    assert out.graph_lengths.tolist() == [math.inf, math.inf] and out.reason.tolist() == ["empty_graph"] * 2
    assert out.start_vertex.tolist() == [-1, -1] and not out.success.any()


def test_a_trajectory_on_no_free_cell_falls_back_to_the_largest_region():
    from topoeval.metrics.ground_truth import select_regions
    from topoeval.metrics.world import GridWorld
    from worlds import corridor

    # the only pose is on the wall (row 0): no region holds it, so auto scores the largest, region 1
    scored, nav, summary = select_regions(GridWorld(corridor()), "auto", np.array([[0.5, 0.5]]))
    assert summary["chosen"] == "largest" and summary["scored"] == [1] and summary["share"] == 1.0
    assert len(scored) == 1 and len(nav) == 1


def test_worst_consistency_pairs_keep_pair_order_among_equal_ratios():
    from topoeval.config import EvalConfig
    from topoeval.metrics import consistency_family

    # 40 vertices 0.5 m apart (only neighbours are closer than delta = 1 m); in the estimate the
    # steps alternate 1 m and 2 m: ratios 0.5, 0.25, 0.5, ... The 20 worst are the 19 pairs of 0.25
    # and then the first pair of 0.5, each group in pair order
    n = 40
    g = TopoGraph.from_lists([(f"v{i}", (0.5 * i, 0.0)) for i in range(n)], frame="ground_truth")
    gt = np.column_stack([g.positions[:, :2], np.zeros(n)])
    est = gt.copy()
    est[:, 0] = np.r_[0.0, np.cumsum([1.0 if i % 2 == 0 else 2.0 for i in range(n - 1)])]
    worst = consistency_family(g, gt, est, EvalConfig(worst_pairs=20))[1]["consistency"]["worst_pairs"]
    expected = [(f"v{i}", f"v{i + 1}", 0.25) for i in range(1, n - 1, 2)] + [("v0", "v1", 0.5)]
    assert [(w["u"], w["v"], w["ratio"]) for w in worst] == expected
