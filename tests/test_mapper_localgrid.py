"""The `localgrid` mapper: end to end on a small scene, determinism, blind to ground truth, the
pose graph and grid kernels on exactly known inputs, and repeated identical rooms that make scan
matching ambiguous."""

from __future__ import annotations

import math

import numpy as np
import pytest

from topoeval.config import EvalConfig
from topoeval.maps import FREE, OCCUPIED, OccupancyMap
from topoeval.mappers import MapperError, get_mapper, run_mapper
from topoeval.mappers.localgrid.grid import LocalGrid, segment_check
from topoeval.mappers.localgrid.mapper import LocalGridParams
from topoeval.mappers.localgrid.pose_graph import Constraint, between, compose, inverse, optimize, transform
from topoeval.metrics import evaluate
from topoeval.trajectory import Trajectory

pytest.importorskip("trimesh")

CFG = EvalConfig(nav_pairs=200)


# --- worlds ------------------------------------------------------------------------------------
ROOM, WALL = 4.0, 0.1


def rooms_along_corridor(rooms: int = 4, room: float = ROOM, wall: float = WALL, res: float = 0.05) -> OccupancyMap:
    """Identical square rooms north of a 2 m corridor, each with its door and a box at the same place."""
    pitch = room + wall
    w = int(round((rooms * pitch + wall) / res))
    h = int(round((2.0 + wall + room + wall + wall) / res))
    g = np.full((h, w), FREE, np.uint8)

    def box(x0, y0, x1, y1, v=OCCUPIED):
        g[int(round(y0 / res)):int(round(y1 / res)), int(round(x0 / res)):int(round(x1 / res))] = v

    W, H = w * res, h * res
    box(0, 0, W, wall)
    box(0, H - wall, W, H)
    box(0, 0, wall, H)
    box(W - wall, 0, W, H)
    ywall = wall + 2.0
    box(0, ywall, W, ywall + wall)
    for k in range(rooms):
        x0 = wall + k * pitch
        if k:
            box(x0 - wall, ywall, x0, H)
        box(x0 + 1.5, ywall, x0 + 2.5, ywall + wall, FREE)           # the door
        box(x0 + 0.6, ywall + wall + 2.6, x0 + 1.3, ywall + wall + 3.3)  # a cabinet, same place in every room
        box(x0 + 3.0, ywall + wall + 0.4, x0 + 3.4, ywall + wall + 1.4)  # a shelf
    return OccupancyMap(g, res, (0.0, 0.0, 0.0), source="rooms-along-corridor")


def waypoint_run(points, speed: float = 0.8, turn_rate: float = 1.2, rate_hz: float = 15.0) -> Trajectory:
    """Drive straight between waypoints, turning on the spot to face each next one."""
    poses = []
    x, y = points[0]
    yaw = math.atan2(points[1][1] - y, points[1][0] - x)
    poses.append((x, y, yaw))
    for nx, ny in points[1:]:
        target = math.atan2(ny - y, nx - x)
        d_yaw = (target - yaw + math.pi) % (2 * math.pi) - math.pi
        for s in range(1, int(abs(d_yaw) / (turn_rate / rate_hz)) + 1):
            poses.append((x, y, yaw + math.copysign(s * turn_rate / rate_hz, d_yaw)))
        yaw = target
        dist = math.hypot(nx - x, ny - y)
        steps = max(int(dist / (speed / rate_hz)), 1)
        for s in range(1, steps + 1):
            poses.append((x + (nx - x) * s / steps, y + (ny - y) * s / steps, yaw))
        x, y = nx, ny
    poses = np.array(poses)
    return Trajectory.from_planar(np.arange(len(poses)) / rate_hz, poses)


def corridor_episode(tmp_path, noise_options=None, rooms: int = 4):
    from topoeval.scenes import map_to_scene
    from topoeval.sim import open_episode, simulate

    m = rooms_along_corridor(rooms)
    scene = map_to_scene(m, name="rooms")
    pts = [(0.6, 1.05)]
    for k in range(rooms):
        cx = WALL + k * (ROOM + WALL) + ROOM / 2
        pts += [(cx, 1.05), (cx, 3.6), (cx - 0.8, 4.6), (cx, 3.6), (cx, 1.05)]
    pts += [(0.6, 1.05)]
    path = simulate(scene, out=tmp_path / "rooms.episode", trajectory=waypoint_run(pts), noise="paper", seed=3,
                    noise_options=noise_options, gt_map=m)
    return open_episode(path)


@pytest.fixture(scope="module")
def rooms_episode(tmp_path_factory):
    return corridor_episode(tmp_path_factory.mktemp("rooms"), noise_options={"sigma_w": 0.03})


@pytest.fixture(scope="module")
def small_episode(tmp_path_factory):
    from topoeval.scenes import get_scene
    from topoeval.sim import open_episode, simulate

    path = simulate(get_scene("apartment:7"), out=tmp_path_factory.mktemp("apt") / "apt.episode", noise="paper",
                    seed=1, max_length_m=30.0)
    return open_episode(path)


def _planar(traj, t):
    """(x, y, yaw) of a trajectory at time t."""
    return traj.planar()[int(np.argmin(np.abs(traj.timestamps - t)))]


def _eval(graph, ep, poses):
    est = ep.gt_trajectory() if poses == "gt" else ep.odom_trajectory()
    return evaluate(graph, ep.gt_map, ep.gt_trajectory(), est, CFG).values


# --- kernels on known inputs -----------------------------------------------------------------
def test_pose_algebra_round_trips():
    a, b = np.array([1.0, -2.0, 0.7]), np.array([0.3, 0.4, -2.9])
    np.testing.assert_allclose(compose(a, between(a, b)), b, atol=1e-12)
    np.testing.assert_allclose(compose(a, inverse(a)), 0.0, atol=1e-12)


def test_pose_graph_closes_a_square():
    # four 2 m sides with a small turn error, closed by a loop constraint back to the start
    side = np.array([2.0, 0.0, math.pi / 2 + 0.05])
    poses = [np.zeros(3)]
    for _ in range(3):
        poses.append(compose(poses[-1], side))
    cons = [Constraint(i, i + 1, side, 0.05, 0.02) for i in range(3)]
    cons.append(Constraint(3, 0, np.array([2.0, 0.0, math.pi / 2]), 0.01, 0.005, loop=True))
    out, err = optimize(np.array(poses), cons)
    np.testing.assert_allclose(out[0], 0.0, atol=1e-12)  # the first location stays put
    closing = between(out[3], out[0])
    np.testing.assert_allclose(closing, [2.0, 0.0, math.pi / 2], atol=0.02)
    assert err.max() < 3.0


def test_chain_covariance_compounds_along_the_chain():
    from topoeval.mappers.localgrid.pose_graph import chain_covariance, chain_tree

    poses = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [9.0, 9.0, 0.0]])
    cons = [Constraint(0, 1, poses[1], 0.1, 0.01), Constraint(1, 2, poses[1], 0.1, 0.01)]
    dist, pred = chain_tree(4, cons, 0)
    np.testing.assert_allclose(dist[:3], [0.0, 1.0, 2.0])
    cov = chain_covariance(poses, cons, 0, dist, pred)
    np.testing.assert_allclose(cov[0], 0.0)
    np.testing.assert_allclose(cov[1], np.diag([0.01, 0.01, 1e-4]))
    # the second step adds its own noise, and the first heading error swings it sideways by 1 m
    np.testing.assert_allclose(cov[2], [[0.02, 0.0, 0.0], [0.0, 0.0201, 1e-4], [0.0, 1e-4, 2e-4]], atol=1e-12)
    assert np.isinf(cov[3]).all()  # no chain reaches it


def test_best_rotation_recovers_the_heading():
    from topoeval.mappers.localgrid.loop_closure import best_rotation, descriptor

    g = LocalGrid(240, 0.05)
    rng = np.random.default_rng(0)
    g.logodds[rng.integers(0, 240, 300), rng.integers(0, 240, 300)] = 3.0
    ref = descriptor(g, np.zeros(3), 0.6, 5.4)
    for yaw in (0.3, -1.0, 2.5):
        sim, est = best_rotation(descriptor(g, np.array([0.0, 0.0, yaw]), 0.6, 5.4), ref)
        assert sim > 0.7 and abs(math.remainder(est - yaw, math.tau)) <= math.tau / 60


def test_a_waiting_closure_needs_a_second_that_agrees():
    """Two closures from a drifted stretch (locations 2, 3) back to the start (0, 1): each is far
    from where the map puts it, but they agree with each other; a wrong second one does not."""
    from topoeval.mappers.localgrid.mapper import _Location

    m = get_mapper("localgrid")
    m.locs = [_Location(LocalGrid(4, 0.05), 0.0) for _ in range(4)]
    drift = np.array([5.0, 5.0, 0.3])
    m.poses = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], drift, compose(drift, [1.0, 0.0, 0.0])])
    m.constraints = [Constraint(0, 1, np.array([1.0, 0.0, 0.0]), 0.02, 0.005),
                     Constraint(1, 2, between(m.poses[1], m.poses[2]), 1.0, 0.2),
                     Constraint(2, 3, np.array([1.0, 0.0, 0.0]), 0.02, 0.005)]
    true2, true3 = np.array([0.0, 0.1, 0.0]), np.array([1.0, 0.1, 0.0])
    z20 = between(true2, m.poses[0])
    m._pending.append((2, 0, z20, None))
    assert not m._agrees(between(between(m.poses[2], m.poses[0]), z20), m._covariance(2)[0])  # far off the map
    assert m._partner(3, 1, between(true3, m.poses[1])) == (2, 0, z20, None)
    assert m._partner(3, 1, between(true3 + np.array([0.0, 2.0, 0.4]), m.poses[1])) is None
    assert m._partner(2, 1, between(true3, m.poses[1])) is None  # from the same location: no second opinion


def _track_errors(filt, jumps: bool, seed: int, frames: int = 1500, dt: float = 1 / 15) -> np.ndarray:
    """Mean (xy, yaw) error of a pose filter along a winding drive, given matches of the true pose
    with 2 cm / 5 mrad jitter and odometry that is exact, or biased as SPEC §5 models it (a held
    bias on speed and turn rate, redrawn every 10 s)."""
    rng = np.random.default_rng(seed)
    truth, bias = np.zeros(3), np.zeros(2)
    cov = np.diag([0.02 ** 2, 0.02 ** 2, 0.005 ** 2])
    errs = []
    for k in range(frames):
        if jumps and k % 150 == 0:
            bias = rng.normal(0.0, [0.0075, 0.015])
        step = np.array([0.1, 0.0, 0.03 * math.sin(k / 40)])
        truth = compose(truth, step)
        filt.predict(step + np.array([bias[0] * dt, 0.0, bias[1] * dt]), dt)
        filt.correct(truth + rng.normal(0.0, [0.02, 0.02, 0.005]), cov)
        e = filt.pose - truth
        errs.append((math.hypot(e[0], e[1]), abs(math.remainder(e[2], math.tau))))
    return np.mean(errs, axis=0)


def test_two_mode_filter_follows_exact_odometry_and_corrects_a_biased_one():
    from topoeval.mappers.localgrid.tracking import ModeFilter, PoseFilter

    def biased():
        return PoseFilter(motion_noise=0.01, turn_noise=0.01, bias_walk_v=0.0025, bias_walk_w=0.005)

    def steady():
        return PoseFilter(motion_noise=0.002, turn_noise=0.002, bias_walk_v=0.0, bias_walk_w=0.0, bias_v0=0.0,
                          bias_w0=0.0, floor_xy=2e-4, floor_yaw=1e-4)

    def run(make, jumps):
        return np.mean([_track_errors(make(), jumps, seed) for seed in range(4)], axis=0)

    both = lambda: ModeFilter(biased(), steady(), 0.995)  # noqa: E731
    exact_one, exact_two = run(biased, False), run(both, False)
    # exact odometry: learning biases from jittery matches only adds error; the steady mode does not
    assert np.all(exact_two < 0.75 * exact_one)
    f = both()
    _track_errors(f, False, 0)
    assert f.mu[1] > 0.9
    # biased odometry: as good as the bias-estimating filter alone; the steady mode alone is lost
    jumps_one, jumps_two = run(biased, True), run(both, True)
    assert np.all(jumps_two < 1.1 * jumps_one)
    assert run(steady, True)[0] > 100 * jumps_two[0]


def test_segment_check_sees_walls_and_clearance():
    g = LocalGrid(40, 0.1)
    g.logodds[:] = -1.0
    g.logodds[:, 30] = 2.0  # a wall of cells whose centres are at x = 1.05 m
    h = 20.5  # the centre of cell (20, 20), x = 0.05 m
    assert segment_check(g.logodds, h, h, h + 8, h, 1.5, 0.6, -0.4)[0] is False  # ends 2 cells short of it
    assert segment_check(g.logodds, h, h, h + 9, h, 1.5, 0.6, -0.4)[0] is True   # 1 cell: within the clearance
    assert segment_check(g.logodds, h, h, h + 12, h, 0.0, 0.6, -0.4)[0] is True  # through it
    blocked, known = segment_check(g.logodds, h, h, h + 100, h, 0.0, 0.6, -0.4)
    assert blocked  # leaves the grid


def test_a_corner_between_two_frames_is_bridged():
    """Sparse frames can put the robot round a corner from its location, with no straight clear
    way back: the mapper finds a corner point with a clear way to both, and the graph joins the
    two through it."""
    from topoeval.mappers.localgrid.mapper import _Location
    from topoeval.mappers.localgrid.topology import build_graph

    m = get_mapper("localgrid", grid_radius=3.0)
    g = LocalGrid(120, 0.05)
    g.logodds[:] = -2.0                                   # seen free
    g.logodds[66:78, 66:78] = 3.0                         # a block at x, y in [0.3, 0.9] m
    m.locs = [_Location(g, 0.0)]
    rel = np.array([1.2, 1.2, 0.0])
    assert not m._clear_to(0, rel)
    b = m._bridge(0, rel)
    assert b is not None and m._clear_between(0, np.zeros(2), b) and m._clear_between(0, b, rel[:2])
    detour = math.hypot(*b) + math.hypot(*(rel[:2] - b))
    assert detour < 1.35 * math.hypot(*rel[:2])            # round the block's corner, not far out
    g.logodds[:, 66:78] = 3.0                             # a wall right across: no way round
    assert m._bridge(0, rel) is None
    g.logodds[:, 66:78] = -2.0
    g.logodds[66:78, 66:78] = 3.0
    poses = np.array([[0.0, 0.0, 0.0], [1.2, 1.2, 0.0]])
    cons = [Constraint(0, 1, rel, 0.02, 0.005)]
    graph = build_graph(poses, [0.0, 3.0], [g, g], lambda i: np.zeros((120, 120), np.float32), cons, 0.0,
                        m.params.__class__(grid_radius=3.0, satellite_spacing=0.0), {}, [(0, 1, b)])
    assert graph.num_vertices == 3 and {tuple(e) for e in graph.edges.tolist()} == {(0, 2), (1, 2)}
    np.testing.assert_allclose(graph.positions[2, :2], b)
    assert graph.vertex_attrs[2]["seen_from"] == 0


def test_a_blocked_tracking_link_is_joined_along_the_trail():
    """Two consecutive locations whose straight way is blocked in both grids (a wall between them
    with a gap the robot drove through): vertices on the robot's own trail join them, each edge a
    straight clear piece; links the edges already join get none."""
    from topoeval.mappers.localgrid.topology import build_graph, trail_vertices

    g = LocalGrid(120, 0.05)
    g.logodds[:] = -2.0                                   # seen free; cell (col, row) = xy / 0.05 + 60
    g.logodds[20:70, 70:74] = 3.0                         # a wall at x in [0.5, 0.7] m, y from -2 to 0.5 m
    poses = np.array([[0.0, 0.0, 0.0], [1.2, 0.0, 0.0]])
    trail = np.array([[0.0, 0.0], [0.0, 1.0], [0.6, 1.0], [1.2, 1.0], [1.2, 0.0]])
    p = LocalGridParams(grid_radius=3.0, satellite_spacing=0.0)
    cons = [Constraint(0, 1, poses[1], 0.02, 0.005)]
    graph = build_graph(poses, [0.0, 3.0], [g, g], lambda i: np.zeros((120, 120), np.float32), cons, 0.0, p, {}, (),
                        {(0, 1): trail})
    # from (0, 0) the farthest clear trail point is (0.6, 1) (the way to (1.2, 1) grazes the wall's end)
    # and from there the end: one vertex
    assert graph.num_vertices == 3
    assert {tuple(sorted(e)) for e in graph.edges.tolist()} == {(0, 2), (1, 2)}
    np.testing.assert_allclose(graph.positions[2, :2], [0.6, 1.0])
    assert graph.vertex_attrs[2]["seen_from"] == 0 and graph.anchor_times[2] == 0.0
    # already joined by an edge: nothing added
    assert trail_vertices(2, [(0, 1)], {(0, 1): trail}, poses, [g, g], 0.13, p) == ([], [])


def test_params_are_validated():
    with pytest.raises(MapperError, match="spacing"):
        get_mapper("localgrid", spacing=0.0)
    with pytest.raises(MapperError, match="min_spacing"):
        get_mapper("localgrid", spacing=0.5, min_spacing=0.6)


# --- end to end --------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def small_graph(small_episode):
    return run_mapper(small_episode, "localgrid")


def _check_navigable(graph, episode, poses, max_p_obstacle=0.02):
    assert graph.has_anchor_times()
    assert all(len(a["anchor_pose"]) == 3 for a in graph.vertex_attrs)
    v = _eval(graph, episode, poses)
    assert v["components"] == 1
    assert v["p_obstacle"] <= max_p_obstacle
    assert v["consistency"] >= 0.95
    assert v["success"] >= 0.9
    assert v["coverage"] >= 0.8


def test_small_scene_odometry(small_graph, small_episode):
    _check_navigable(small_graph, small_episode, "odom")
    assert small_graph.meta["method"] == "localgrid" and small_graph.frame == "estimate"


def test_small_scene_ground_truth_poses(small_episode):
    graph = run_mapper(small_episode, "localgrid", poses="gt")
    _check_navigable(graph, small_episode, "gt")


def test_lidar_episode(tmp_path):
    """A planar lidar 0.3 m above the floor: table tops higher up are in the map's obstacle band
    but invisible to it, so an edge under a table may cross one."""
    from topoeval.scenes import get_scene
    from topoeval.sim import open_episode, simulate

    ep = open_episode(simulate(get_scene("apartment:7"), out=tmp_path / "lidar.episode", sensor="lidar", noise="paper",
                               seed=1, max_length_m=30.0))
    graph = run_mapper(ep, "localgrid")
    assert graph.num_vertices > 10
    _check_navigable(graph, ep, "odom", max_p_obstacle=0.05)


def test_edges_carry_relative_transforms(small_graph):
    pos = small_graph.positions
    for (a, b), attrs in zip(small_graph.edges.tolist(), small_graph.edge_attrs):
        dx, dy, _ = attrs["transform"]
        assert math.hypot(dx, dy) == pytest.approx(math.hypot(*(pos[b, :2] - pos[a, :2])), abs=1e-3)


def test_deterministic(small_graph, small_episode):
    again = run_mapper(small_episode, "localgrid")
    assert again.ids == small_graph.ids
    np.testing.assert_array_equal(again.positions, small_graph.positions)
    np.testing.assert_array_equal(again.edges, small_graph.edges)
    np.testing.assert_array_equal(again.anchor_times, small_graph.anchor_times)


def test_never_reads_ground_truth(small_graph, small_episode):
    """The same episode with its ground-truth poses replaced by garbage gives the same graph."""
    from topoeval.sim import open_episode

    poisoned = open_episode(small_episode.path)
    garbage = np.random.default_rng(0).normal(size=small_episode.gt_poses.shape) * 100.0
    poisoned.__dict__["gt_poses"] = garbage  # what frames() hands out as each frame's gt_pose
    assert np.array_equal(next(poisoned.frames(0, 1)).gt_pose, garbage[0])
    dirty = run_mapper(poisoned, "localgrid")
    np.testing.assert_array_equal(small_graph.positions, dirty.positions)
    np.testing.assert_array_equal(small_graph.edges, dirty.edges)
    np.testing.assert_array_equal(small_graph.anchor_times, dirty.anchor_times)


# --- ambiguous scan matching ---------------------------------------------------------------------
@pytest.mark.parametrize("wide", [False, True])
def test_identical_rooms_are_not_linked(rooms_episode, wide):
    """Repeated identical rooms: a wrong loop closure would join two rooms (edges through walls,
    distant places merged). With `wide`, the loop search window spans neighbouring rooms, so only
    the uniqueness and free-space checks stand between the mapper and a false closure."""
    params = {"loop_gate": 5.0, "loop_gate_max": 6.0} if wide else {}
    mapper = get_mapper("localgrid", **params)
    graph = run_mapper(rooms_episode, mapper)
    v = _eval(graph, rooms_episode, "odom")
    assert v["p_obstacle"] <= 0.02
    assert v["consistency"] >= 0.95
    assert v["components"] == 1
    # every closure kept joins the right places: its relative pose is the true one between the
    # two locations' frames (the robot's true poses when each was made)
    gt = rooms_episode.gt_trajectory()
    loops = [c for c in mapper.constraints if c.loop]
    for c in loops:
        true = between(_planar(gt, mapper.locs[c.i].t), _planar(gt, mapper.locs[c.j].t))
        assert math.hypot(*(c.z[:2] - true[:2])) < 0.3 and abs(math.remainder(c.z[2] - true[2], math.tau)) < 0.05
    if wide:
        assert mapper.stats["loop_tries"] > 50  # the wide window did put rival rooms in reach


def test_fit_cost_truncates_each_point():
    from topoeval.mappers.localgrid.matching import fit_cost

    field = np.zeros((20, 20), np.float32)
    field[:, :] = np.arange(20, dtype=np.float32)[None, :] * 0.1  # 0.1 m more per column
    # metres (x, y) lie at cells x / 0.1 + 10: the centres of columns 0, 1 and 4, and off the grid
    pts = np.array([[-0.95, 0.05], [-0.85, 0.05], [-0.55, 0.05], [5.0, 0.05]])
    # bilinear at a cell centre gives that cell: 0.0, 0.1, 0.4 capped at 0.3, off the grid 0.3
    assert fit_cost(field, pts, np.zeros(3), 0.1, 0.3) == pytest.approx(0.0 + 0.01 + 0.09 + 0.09, abs=1e-6)


def _mapper_seeing(room: np.ndarray, pose: np.ndarray, **params):
    """A mapper with one location whose grid is `room` (log-odds, 120 x 120 at 5 cm), and the scan
    of the room's walls seen from `pose` (within 2.5 m)."""
    from topoeval.mappers.localgrid.mapper import _Location

    m = get_mapper("localgrid", grid_radius=3.0, **params)
    g = LocalGrid(120, 0.05)
    g.logodds[:] = room
    g.version = 5
    m.locs, m.poses, m.cur = [_Location(g, 0.0)], np.zeros((1, 3)), 0
    walls = g.obstacle_points(0.6, 0.1)
    pts = transform(inverse(pose), walls)
    return m, pts[np.hypot(pts[:, 0], pts[:, 1]) < 2.5]


def _tracker_on(room: np.ndarray, pose: np.ndarray, pred: np.ndarray, sigmas: tuple, **params):
    """A mapper with one location whose grid is `room` (log-odds), the filter at `pred` with
    standard deviations `sigmas`, tracking a scan of the room's walls seen from `pose`."""
    m, pts = _mapper_seeing(room, pose, **params)
    for f in getattr(m.filter, "models", [m.filter]):
        f.pose = pred.copy()
        f.cov[:3, :3] = np.diag(np.square(sigmas))
    m.filter.pose = pred.copy()
    m._track(0, pts)
    return m.rel


def test_tracking_searches_as_far_as_the_prediction_is_uncertain():
    """A room corner seen with the prediction 0.5 rad and 0.4 m off (sparse scans, biased
    odometry): Gauss-Newton from the prediction alone stays off; the correlative search over the
    prediction's 3-sigma window finds the pose."""
    room = np.full((120, 120), -2.0)
    room[20:100, 20:23] = 3.0      # a wall at x = -2 m
    room[20:23, 20:100] = 3.0      # and one at y = -2 m
    room[60:100, 80:83] = 3.0      # a stub at x = +1 m, y from 0 to 2 m
    truth = np.array([0.0, 0.0, 0.0])
    pred = np.array([0.3, -0.25, 0.5])
    found = _tracker_on(room, truth, pred, (0.2, 0.2, 0.2))
    assert math.hypot(*found[:2]) < 0.05 and abs(found[2]) < 0.02
    local = _tracker_on(room, truth, pred, (0.2, 0.2, 0.2), track_sigmas=0.0)
    assert abs(local[2]) > 0.05


def test_tracking_leaves_a_corridor_s_length_to_the_odometry():
    """Two parallel walls: the scan pins the sideways position and the heading, not the position
    along them; the searched pose keeps the prediction's."""
    room = np.full((120, 120), -2.0)
    room[38:41, :] = 3.0           # walls at y = -1 m and y = +1 m
    room[80:83, :] = 3.0
    truth = np.array([0.0, 0.0, 0.0])
    pred = np.array([0.3, 0.15, 0.1])
    found = _tracker_on(room, truth, pred, (0.15, 0.15, 0.1))
    assert abs(found[1]) < 0.05 and abs(found[2]) < 0.02
    assert abs(found[0] - 0.3) < 0.1


def test_a_paired_closure_leaves_the_other_waiting_one_for_the_same_target(small_episode, monkeypatch):
    """Two closures from one location to one target may wait at once; taking the later one with a
    partner removes that one only (comparing the waiting tuples would compare their arrays)."""
    from collections import deque

    mapper = get_mapper("localgrid")
    run_mapper(small_episode, mapper)
    cov = np.diag([0.01, 0.01, 0.001])
    first = (mapper.cur, 0, np.array([0.1, 0.0, 0.0]), cov)
    second = (mapper.cur, 0, np.array([0.2, 0.0, 0.0]), cov)
    mapper._pending = deque([first, second], maxlen=16)
    monkeypatch.setattr(mapper, "_agrees", lambda err, c: False)
    monkeypatch.setattr(mapper, "_partner", lambda c, d, z: second)
    monkeypatch.setattr(mapper, "_accept_loop", lambda closures: True)
    assert mapper._take_loop(0, np.zeros(3), None, cov)
    assert len(mapper._pending) == 1 and mapper._pending[0] is first
    assert mapper.stats["loops_paired"] == 1
