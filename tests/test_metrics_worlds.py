"""Every metric on tiny worlds whose answers are computed by hand."""

import math

import numpy as np
import pytest

from topoeval.config import EvalConfig
from topoeval.errors import InputError
from topoeval.graph import TopoGraph
from topoeval.maps import OccupancyMap
from topoeval.metrics import consistency, evaluate, reconstruct_positions
from topoeval.metrics.navigation import NavPairs, navigate
from topoeval.metrics.world import GridWorld
from topoeval.trajectory import Trajectory, yaw_to_quat
from worlds import corridor, l_hall, two_rooms

CFG = EvalConfig(nav_pairs=200, run_height_sweep="never")


def chain(points, frame="ground_truth"):
    verts = [(i, p) for i, p in enumerate(points)]
    return TopoGraph.from_lists(verts, [(i, i + 1) for i in range(len(points) - 1)], frame=frame)


def blocked(world_map, a, b):
    return bool(GridWorld(world_map).segments_blocked(np.array([a], float), np.array([b], float))[0])


# --- safety: the exact segment test -----------------------------------------------------------
@pytest.mark.parametrize("a, b, expected", [
    ((0.5, 1.5), (9.5, 1.5), False),  # along the corridor
    ((0.5, 1.0), (9.5, 1.0), False),  # along the wall's face: touching is not crossing
    ((0.5, 1.0), (9.5, 1.01), False),
    ((0.5, 0.99), (9.5, 1.5), True),  # starts inside the wall
    ((2.5, 1.5), (2.5, 2.5), True),  # into the wall
    ((0.5, 1.5), (0.5, 1.5), False),  # a point
])
def test_corridor_segments(a, b, expected):
    assert blocked(corridor(), a, b) is expected


@pytest.mark.parametrize("a, b, expected", [
    ((4.5, 0.5), (6.5, 0.5), True),  # through the wall
    ((4.5, 2.5), (6.5, 2.5), False),  # through the door
    ((4.5, 1.5), (6.5, 3.5), False),  # grazes both door jambs exactly at their corners
    ((4.5, 1.4), (6.5, 3.4), True),  # 0.1 lower: clips the lower jamb
    ((5.0, 0.5), (5.0, 1.9), False),  # along the wall's left face
    ((5.5, 0.5), (5.5, 4.5), True),  # inside the wall, along its length
])
def test_two_room_segments(a, b, expected):
    assert blocked(two_rooms(), a, b) is expected


def test_no_slipping_through_a_diagonal_pinch():
    g = np.array([[0, 1], [1, 0]], np.uint8)  # free cells touch only at the corner (1, 1)
    m = OccupancyMap(g, 1.0)
    assert blocked(m, (0.5, 0.5), (1.5, 1.5))
    assert blocked(m, (0.2, 0.8), (1.8, 1.2))
    w = GridWorld(m)
    assert w.regions[1] == 2
    assert math.isinf(w.shortest_path_lengths(np.array([[0.5, 0.5]]), np.array([[1.5, 1.5]]))[0])


def test_p_obstacle_counts_crossing_edges():
    pts = [(0.5, 0.5), (4.5, 0.5), (6.5, 0.5), (8.5, 0.5), (8.5, 2.5), (4.5, 2.5)]
    g = TopoGraph.from_lists(list(enumerate(pts)), [(0, 1), (1, 2), (2, 3), (3, 4), (4, 5), (5, 0)], frame="ground_truth")
    r = evaluate(g, two_rooms(), config=CFG)
    # (1, 2) crosses the wall at y = 0.5; (4, 5) passes the door at y = 2.5
    assert r["p_obstacle"] == pytest.approx(1 / 6)
    assert r.diagnostics["p_obstacle"]["blocked_edges"] == [[1, 2]]


# --- connectivity ---------------------------------------------------------------------------
def test_components_exclude_small_ones():
    pts = [(x + 0.5, 1.5) for x in range(10)]
    # components {0..4} (5 vertices), {5, 6, 7} (3: an outlier), {8, 9} (2: outlier)
    g = TopoGraph.from_lists(list(enumerate(pts)), [(0, 1), (1, 2), (2, 3), (3, 4), (5, 6), (6, 7), (8, 9)],
                             frame="ground_truth")
    r = evaluate(g, corridor(), config=CFG)
    assert r["components"] == 1
    assert r.diagnostics["components"]["sizes"] == [5, 3, 2]
    assert evaluate(g, corridor(), config=CFG.replace(min_component_size=3))["components"] == 2
    # coverage uses the main component only: centres x = 0.5 .. 4.5 within 1 m of it, plus 5.5
    r = evaluate(g, corridor(), config=CFG.replace(coverage_radius=1.0))
    assert r["coverage"] == pytest.approx(6 / 10)


@pytest.mark.parametrize("radius, expected", [(5.0, 1.0), (1.0, 1.0), (0.9, 0.4)])
def test_corridor_coverage(radius, expected):
    g = chain([(0.5, 1.5), (3.5, 1.5), (6.5, 1.5), (9.5, 1.5)])
    r = evaluate(g, corridor(), config=CFG.replace(coverage_radius=radius))
    assert r["components"] == 1
    assert r["coverage"] == pytest.approx(expected)


def test_l_hall_coverage_is_line_of_sight():
    # from (0.5, 5.5) the 12 cells of the vertical arm are visible, and of the horizontal arm only
    # cell (0, 2), whose centre (2.5, 0.5) is seen passing below the inner corner (2, 2)
    g = TopoGraph.from_lists([(i, (0.5, 5.5)) for i in range(4)], [(0, 1), (1, 2), (2, 3)], frame="ground_truth")
    g = g.replace(positions=np.array([[0.5, 5.5, 0], [0.5, 5.4, 0], [0.6, 5.5, 0], [0.6, 5.4, 0]]))
    r = evaluate(g, l_hall(), config=CFG.replace(coverage_radius=10.0))
    assert r.diagnostics["coverage"]["region_cells"] == 20
    covered = r.details["covered"]
    assert covered[0, 2] and not covered[1, 2] and not covered[0, 3]
    # the other three viewpoints are a little right/below and see slightly different cells
    one = evaluate(chain([(0.5, 5.5)] * 1), l_hall(), config=CFG.replace(coverage_radius=10.0))
    assert one["coverage"] == pytest.approx(13 / 20)


def test_coverage_denominator_is_the_trajectory_regions():
    m = two_rooms()
    closed = m.with_grid(np.where(np.arange(11)[None, :] == 5, 1, m.grid).astype(np.uint8))  # door shut
    g = chain([(1.5, 1.5), (2.5, 1.5), (3.5, 1.5), (3.5, 2.5)])
    gt = Trajectory.from_planar([0, 1], [[1.5, 1.5, 0], [2.5, 2.5, 0]])
    r = evaluate(g, closed, gt, gt, config=CFG.replace(coverage_radius=20.0))
    assert r.diagnostics["coverage"]["region_cells"] == 25 and r["coverage"] == 1.0


# --- consistency ----------------------------------------------------------------------------
def test_bifurcated_corridor_is_flagged():
    # forward pass at x = i + 0.5, return pass at x = i + 0.75; drift put the return pass 3 m away
    fwd = np.array([[i + 0.5, 1.5, 0] for i in range(10)])
    ret = np.array([[i + 0.75, 1.5, 0] for i in range(10)])
    gt = np.vstack([fwd, ret])
    est = np.vstack([fwd, ret + [0, 3, 0]])
    value, pairs, ratios = consistency(gt, est, 1.0)
    # pairs closer than 1 m: (F_i, R_i) at 0.25 m (10 of them) and (R_i, F_i+1) at 0.75 m (9)
    assert len(pairs) == 19
    expected = (10 * 0.25 / math.hypot(0.25, 3) + 9 * 0.75 / math.hypot(0.75, 3)) / 19
    assert value == pytest.approx(expected)
    assert consistency(gt, gt, 1.0)[0] == 1.0


def test_bifurcated_corridor_through_the_pipeline():
    # the robot drives the corridor and back; odometry jumped 3 m sideways before the way back
    t = np.arange(20, dtype=float)
    x = np.r_[np.arange(10) + 0.5, 9.75 - np.arange(10)]
    gt = Trajectory.from_planar(t, np.column_stack([x, np.full(20, 1.5), np.zeros(20)]))
    est = Trajectory.from_planar(t, np.column_stack([x, np.r_[np.full(10, 1.5), np.full(10, 4.5)], np.zeros(20)]))
    verts = [{"id": i, "position": est.positions[i].tolist(), "t": t[i]} for i in range(20)]
    g = TopoGraph.from_lists(verts, [(i, i + 1) for i in range(19)])
    r = evaluate(g, corridor(), gt, est, config=CFG)
    expected = (10 * 0.25 / math.hypot(0.25, 3) + 9 * 0.75 / math.hypot(0.75, 3)) / 19
    assert r["consistency_pairs"] == 19 and r["consistency"] == pytest.approx(expected)
    worst = r.diagnostics["consistency"]["worst_pairs"]
    assert worst == sorted(worst, key=lambda p: p["ratio"])
    assert worst[0]["d_gt"] == pytest.approx(0.25) and worst[0]["d_est"] == pytest.approx(math.hypot(0.25, 3))
    # reconstruction put every vertex back in the corridor: nothing crosses the walls
    assert r["p_obstacle"] == 0 and r.diagnostics["reconstruction"]["mode"] == "se2"


def test_consistency_of_an_exact_map_is_one():
    g = chain([(x + 0.5, 1.5) for x in range(10)])
    r = evaluate(g, corridor(), config=CFG.replace(consistency_delta=1.5))
    assert r["consistency"] == 1.0 and r["consistency_pairs"] == 9
    assert [s["pairs"] for s in r.sweeps["consistency_delta"]] == [0, 0, 0, 9, 17]  # d < delta, strictly


# --- navigation -----------------------------------------------------------------------------
def pairs(starts, goals, lengths):
    return NavPairs(np.array(starts, float), np.array(goals, float), np.array(lengths, float), 0)


def test_corridor_navigation_by_hand():
    g = chain([(0.5, 1.5), (3.5, 1.5), (6.5, 1.5), (9.5, 1.5)])
    w = GridWorld(corridor())
    p = pairs([(1.5, 1.5)], [(8.5, 1.5)], [7.0])
    out = navigate(w, g.positions, g.edges, np.zeros(3, bool), p)
    # u = vertex 0 (1 m away), v = vertex 3 (1 m away), graph path 9 m: SPL = 7 / (1 + 9 + 1)
    assert out.success[0] and out.spl[0] == pytest.approx(7 / 11)
    # with a blocked middle edge the same pair fails as "path_blocked"
    out = navigate(w, g.positions, g.edges, np.array([False, True, False]), p)
    assert not out.success[0] and out.reason[0] == "path_blocked" and out.blocked_edge[0] == 1 and out.spl[0] == 0


def test_navigation_failure_reasons():
    w = GridWorld(corridor())
    g = TopoGraph.from_lists([(0, (0.5, 1.5)), (1, (9.5, 1.5))], [], frame="ground_truth")
    p = pairs([(0.5, 1.5)], [(9.5, 1.5)], [9.0])
    out = navigate(w, g.positions, g.edges, np.zeros(0, bool), p)
    assert out.reason[0] == "no_path"
    empty = TopoGraph.from_lists([], [])
    out = navigate(w, empty.positions, empty.edges, np.zeros(0, bool), p)
    assert out.reason[0] == "empty_graph"


def test_spl_is_capped_at_one():
    g = chain([(1.5, 1.5), (8.5, 1.5)])
    w = GridWorld(corridor())
    out = navigate(w, g.positions, g.edges, np.zeros(1, bool), pairs([(1.5, 1.5)], [(8.5, 1.5)], [7.0]))
    assert out.spl[0] == 1.0


def test_strict_variant_needs_free_legs():
    # vertices in the left room; the goal is in the right room, its nearest vertex sees it through no door
    m = two_rooms()
    g = chain([(4.5, 0.5), (4.5, 1.5), (4.5, 2.5), (4.5, 3.5)])
    w = GridWorld(m)
    p = pairs([(4.5, 2.0)], [(6.5, 0.5)], [4.0])
    out = navigate(w, g.positions, g.edges, np.zeros(3, bool), p)
    assert out.success[0] and not out.success_strict[0] and out.strict_reason[0] == "leg_blocked"


def test_any_angle_lengths_by_hand():
    w = GridWorld(two_rooms())
    d = w.shortest_path_lengths(np.array([[2.5, 0.5]]), np.array([[8.5, 0.5]]))
    # around the lower door jamb corners (5, 2) and (6, 2)
    assert d[0] == pytest.approx(1 + 2 * math.sqrt(8.5))
    w = GridWorld(l_hall())
    d = w.shortest_path_lengths(np.array([[0.5, 5.5], [0.5, 0.5]]), np.array([[5.5, 0.5], [1.5, 5.5]]))
    assert d[0] == pytest.approx(2 * math.sqrt(14.5)) and d[1] == pytest.approx(math.hypot(1, 5))


def test_inflation_closes_a_narrow_door():
    g = np.zeros((10, 21), np.uint8)
    g[:, 10] = 1
    g[4:6, 10] = 0  # a door 0.2 m wide at 0.1 m per cell
    m = OccupancyMap(g, 0.1)
    s, t = np.array([[0.55, 0.55]]), np.array([[1.55, 0.55]])
    assert np.isfinite(GridWorld(m).shortest_path_lengths(s, t)[0])
    assert np.isinf(GridWorld(m, inflate_radius=0.18).shortest_path_lengths(s, t)[0])


def test_success_and_spl_on_two_rooms():
    # a graph through the door: every pair succeeds; without the door vertex, pairs across fail
    pts = [(1.5, 2.5), (3.5, 2.5), (5.5, 2.5), (7.5, 2.5), (9.5, 2.5), (2.5, 0.5), (8.5, 4.5)]
    g = TopoGraph.from_lists(list(enumerate(pts)), [(0, 1), (1, 2), (2, 3), (3, 4), (0, 5), (4, 6)],
                             frame="ground_truth")
    r = evaluate(g, two_rooms(), config=CFG)
    assert r["success"] == 1.0
    # SPL by hand on two pairs: (1.5, 2.5) -> (9.5, 2.5) straight through the door along the graph, SPL 1;
    # (2.5, 0.5) -> (8.5, 4.5), whose straight line passes the door (y 2.17 at x 5, 2.83 at x 6), by the
    # graph's detour 5-0-1-2-3-4-6 of 8 + 2 sqrt(5)
    w = GridWorld(two_rooms())
    starts, goals = np.array([[1.5, 2.5], [2.5, 0.5]]), np.array([[9.5, 2.5], [8.5, 4.5]])
    gt = np.array([8.0, math.hypot(6, 4)])
    np.testing.assert_allclose(w.shortest_path_lengths(starts, goals), gt, rtol=1e-12)
    out = navigate(w, g.positions, g.edges, np.zeros(g.num_edges, bool), NavPairs(starts, goals, gt, 50))
    assert out.success.tolist() == [True, True]
    np.testing.assert_allclose(out.spl, [1.0, math.hypot(6, 4) / (8 + 2 * math.sqrt(5))], rtol=1e-12)
    cut = TopoGraph.from_lists(list(enumerate(pts)), [(0, 1), (3, 4), (0, 5), (4, 6)], frame="ground_truth")
    r2 = evaluate(cut, two_rooms(), config=CFG)
    reasons = r2.diagnostics["navigation"]["failure_reasons"]
    assert set(reasons) == {"no_path"} and r2["success"] < 1.0


# --- reconstruction and height --------------------------------------------------------------
def test_se2_reconstruction():
    t = np.array([0.0, 1.0])
    gt = Trajectory.from_planar(t, [[1, 1, 0], [2, 1, np.pi / 2]])
    # the method's frame is rotated by 90 degrees and shifted
    est = Trajectory.from_planar(t, [[-1, 1, np.pi / 2], [-1, 2, np.pi]])
    # a vertex 1 m ahead of the estimated pose at t = 1 is 1 m ahead of the true pose at t = 1
    g = TopoGraph.from_lists([{"id": 0, "position": [-2, 2, 0.3], "t": 1.0}], [])
    pos, mode = reconstruct_positions(g, gt, est)
    assert mode == "se2" and np.allclose(pos, [[2, 2, 0.3]])


def test_se3_reconstruction():
    t = np.array([0.0])
    q = np.array([[np.sin(np.pi / 4), 0, 0, np.cos(np.pi / 4)]])  # 90 degrees about x
    gt = Trajectory(t, np.array([[0.0, 0.0, 1.0]]), q)
    est = Trajectory(t, np.array([[5.0, 0.0, 0.0]]), np.array([[0, 0, 0, 1.0]]))
    g = TopoGraph.from_lists([{"id": 0, "position": [5, 1, 0], "t": 0.0}], [])
    pos, mode = reconstruct_positions(g, gt, est)
    assert mode == "se3" and np.allclose(pos, [[0, 0, 2]])


def test_reconstruction_errors():
    gt = Trajectory.from_planar([0.0, 1.0], [[0, 0, 0], [1, 0, 0]])
    g = TopoGraph.from_lists([(0, (0, 0))], [])
    with pytest.raises(InputError, match="no anchor time"):
        reconstruct_positions(g, gt, gt)
    g = TopoGraph.from_lists([{"id": 0, "position": [0, 0], "t": 5.0}], [])
    with pytest.raises(InputError, match="no pose within"):
        reconstruct_positions(g, gt, gt)


def test_height_threshold_drops_high_vertices():
    # a vertex 1.2 m up (above a table) and its edges
    pts = [(1.5, 1.5, 0.3), (3.5, 1.5, 1.2), (5.5, 1.5, 0.3), (7.5, 1.5, 0.3), (9.5, 1.5, 0.3)]
    g = TopoGraph.from_lists(list(enumerate(pts)), [(0, 1), (1, 2), (2, 3), (3, 4)], frame="ground_truth")
    r = evaluate(g, corridor(), config=CFG.replace(height_threshold=1.0))
    assert r["vertices"] == 4 and r["edges"] == 2 and r.diagnostics["height"]["dropped_vertices"] == 1
    r = evaluate(g, corridor(), config=CFG.replace(run_height_sweep="auto", height_sweep=(0.5, 1.0, 1.5, None)))
    rows = {row["threshold"]: row for row in r.sweeps["height"]}
    assert rows[None]["vertices"] == 5 and rows[1.5]["vertices"] == 5 and rows[1.0]["vertices"] == 4
    assert rows[0.5]["components"] == 0 and rows[None]["components"] == 1


# --- edge cases -----------------------------------------------------------------------------
def test_empty_graph_scores():
    r = evaluate(TopoGraph.from_lists([], []), corridor(), config=CFG)
    assert r["components"] == 0 and r["coverage"] == 0 and r["success"] == 0 and r["spl"] == 0
    assert r["p_obstacle"] == 0 and r["consistency"] == 1 and r["consistency_pairs"] == 0
    assert r.diagnostics["navigation"]["failure_reasons"] == {"empty_graph": 200}


def test_vertices_outside_the_map():
    g = chain([(0.5, 1.5), (12.0, 1.5), (2.5, 1.5), (3.5, 1.5)])
    with pytest.raises(InputError, match="outside the map"):
        evaluate(g, corridor(), config=CFG)
    r = evaluate(g, corridor(), config=CFG.replace(outside_vertices="allow"))
    assert r["p_obstacle"] == pytest.approx(2 / 3)


def test_determinism():
    g = chain([(0.5, 1.5), (3.5, 1.5), (6.5, 1.5), (9.5, 1.5)])
    a = evaluate(g, corridor(), config=CFG)
    b = evaluate(g, corridor(), config=CFG)
    assert a.values == b.values
    c = evaluate(g, corridor(), config=CFG.replace(seed=1))
    assert c.details["pairs"].starts.tolist() != a.details["pairs"].starts.tolist()


def test_result_round_trip(tmp_path):
    from topoeval.result import EvalResult

    r = evaluate(chain([(0.5, 1.5), (3.5, 1.5), (6.5, 1.5), (9.5, 1.5)]), corridor(), config=CFG)
    r.save(tmp_path / "r.json")
    back = EvalResult.load(tmp_path / "r.json")
    assert back.values == r.values and back.config == r.config and back.version


def test_anchor_poses_replace_the_estimated_trajectory():
    # a method that corrected its poses states them per vertex; its frame is shifted by (10, 0)
    t = np.array([0.0, 1.0])
    gt = Trajectory.from_planar(t, [[1, 1, 0], [2, 1, np.pi / 2]])
    verts = [{"id": 0, "position": [12, 2, 0], "t": 1.0, "attributes": {"anchor_pose": [12, 1, np.pi / 2]}}]
    g = TopoGraph.from_lists(verts, [])
    pos, mode = reconstruct_positions(g, gt, None)
    assert mode == "se2+anchor_poses" and np.allclose(pos, [[2, 2, 0]])  # 1 m ahead of the true pose
    bad = TopoGraph.from_lists([{**verts[0], "attributes": {"anchor_pose": [1, 2]}}], [])
    with pytest.raises(InputError, match="anchor_pose"):
        reconstruct_positions(bad, gt, None)
