"""Exact ground-truth paths on noisy maps (jagged walls, speckle), and kernels that never index out of range."""

import math

import numpy as np
import pytest

import reference as ref
from topoeval.config import EvalConfig
from topoeval.errors import TopoevalError
from topoeval.graph import TopoGraph
from topoeval.maps import OccupancyMap
from topoeval.metrics import _kernels as k
from topoeval.metrics import _pair_search as ps
from topoeval.metrics import _visibility as v
from topoeval.metrics import check_coordinates, evaluate
from topoeval.metrics.connectivity import coverage_mask
from topoeval.metrics.world import GridWorld
from visibility_edges import all_pair_edges, scan_edges
from worlds import jagged_walls, two_rooms


def noisy_grid(h, w, seed, speckle=0.04):
    """A room with jagged walls (each wall cell pushed in by 0-2 cells) and speckle inside."""
    rng = np.random.default_rng(seed)
    g = jagged_walls(rng, h, w)
    g[rng.random((h, w)) < speckle] = 1
    return g


@pytest.mark.parametrize("seed", range(12))
def test_scanned_visibility_graph_equals_all_pairs(seed):
    rng = np.random.default_rng(seed)
    h, w = rng.integers(3, 45, 2)
    g = (rng.random((h, w)) < rng.uniform(0.03, 0.5)).astype(np.uint8) if seed % 2 else noisy_grid(h + 6, w + 6, seed)
    world = GridWorld(OccupancyMap(g, 1.0))
    assert scan_edges(world) == all_pair_edges(world)


@pytest.mark.parametrize("seed", range(4))
def test_scan_lists_every_visible_corner(seed):
    g = noisy_grid(24, 28, seed, speckle=0.08)
    world = GridWorld(OccupancyMap(g, 1.0))
    vg = world.visibility_graph()
    corners, idx = vg.corners, vg.idx
    stamp = np.zeros(len(corners), np.int64)
    rng = np.random.default_rng(seed)
    free = np.argwhere(g == 0)
    points = [(c + 0.5, r + 0.5) for r, c in free[rng.choice(len(free), 10, replace=False)]]
    for i, (px, py) in enumerate(points):
        listed, sure = v.scan_candidates(idx, px, py, -1, stamp, i + 1)
        listed = set(listed.tolist())
        visible = {j for j, (cx, cy) in enumerate(corners) if not k.segment_blocked(g, px, py, cx, cy)}
        assert visible <= listed
        for j, s in zip(*v.scan_candidates(idx, px, py, -1, np.zeros(len(corners), np.int64), 1)):
            if s:  # "sure" candidates are visible exactly when their last piece is free
                assert (j in visible) == (not k.segment_blocked(g, *(np.array([px, py]) + (1 - 1 / max(abs(corners[j] - (px, py)))) * (corners[j] - (px, py))), *corners[j]))


@pytest.mark.parametrize("seed", range(3))
def test_noisy_map_paths_match_the_reference(seed):
    g = noisy_grid(8, 9, seed, speckle=0.1)
    world = GridWorld(OccupancyMap(g, 1.0))
    rng = np.random.default_rng(seed)
    free = np.argwhere(g == 0)
    pick = free[rng.choice(len(free), (4, 2))]
    starts = np.array([(c + 0.5, r + 0.5) for r, c in pick[:, 0]])
    goals = np.array([(c + 0.5, r + 0.5) for r, c in pick[:, 1]])
    got = world.shortest_path_lengths(starts, goals)
    for s, t, d in zip(starts, goals, got):
        expected = ref.shortest_path(g, tuple(s), tuple(t))
        assert (math.isinf(d) and math.isinf(expected)) or abs(d - expected) < 1e-9


def test_noisy_map_paths_between_8_connected_bounds():
    g = noisy_grid(60, 70, 7, speckle=0.03)
    world = GridWorld(OccupancyMap(g, 1.0))
    labels = world.regions[0]
    region = int(np.bincount(labels.ravel())[1:].argmax()) + 1
    cells = np.argwhere(labels == region)
    rng = np.random.default_rng(0)
    pick = cells[rng.choice(len(cells), (15, 2))]
    starts = pick[:, 0, ::-1] + 0.5
    goals = pick[:, 1, ::-1] + 0.5
    got = world.shortest_path_lengths(starts, goals, region)
    for s, t, (a, b), d in zip(starts, goals, pick, got):
        assert math.dist(s, t) - 1e-9 <= d <= ref.grid8_length(g, tuple(a), tuple(b)) + 1e-9


# --- kernels are safe whatever the radius or positions ------------------------------------------
def test_huge_coverage_radius_is_the_whole_map():
    world = GridWorld(two_rooms())
    region = world.raw_regions[0] > 0
    views = np.array([(0.5, 0.5), (9.5, 0.5), (9.5, 4.5), (1e308, 0.5)])
    huge = coverage_mask(world, views, region, 1.0e20)
    assert huge.any() and np.array_equal(huge, coverage_mask(world, views, region, 1.0e4))


@pytest.mark.parametrize("bad", [1e308, -1e10, math.inf, math.nan])
def test_absurd_vertex_coordinates_are_refused_by_name(bad):
    cfg = EvalConfig(nav_pairs=10, run_height_sweep="never", outside_vertices="allow")
    with pytest.raises(TopoevalError, match="'far'") as err:  # refused when the graph is made, or by evaluate
        g = TopoGraph.from_lists([("a", (0.5, 0.5)), ("far", (bad, 0.5))], [("a", "far")], frame="ground_truth")
        evaluate(g, two_rooms(), config=cfg)
    assert "\n" not in str(err.value)
    # a reconstruction that lands far away is refused too
    g = TopoGraph.from_lists([("a", (0.5, 0.5)), ("far", (1.5, 0.5))], [("a", "far")], frame="ground_truth")
    with pytest.raises(TopoevalError, match="vertex 'far' has reconstructed position") as err:
        check_coordinates(g, np.array([[0.5, 0.5, 0.0], [bad, 0.5, 0.0]]))
    assert "\n" not in str(err.value)


def test_segments_and_tiles_with_absurd_ends():
    g = np.zeros((5, 6), np.uint8)
    clear = k.clearance(g)
    for end in (1e308, -1e308, 1e20, math.inf, math.nan):
        assert k.segment_blocked(g, 0.5, 0.5, end, 2.5)
        assert k.segment_blocked_fast(g, clear, end, 0.5, 2.5, 2.5)
    pts = np.array([[1e308, 2.0], [math.nan, 1.0], [-math.inf, 3.0], [2.0, 2.0]])
    ptr, idx = k.tile_candidates(pts, 5, 6, 16, 1e300)
    assert ptr[-1] == len(idx) and set(idx.tolist()) <= {0, 1, 2, 3}
    stamp = np.zeros(1, np.int64)
    world = GridWorld(OccupancyMap(g, 1.0))
    index = world.visibility_graph().idx
    assert len(v.scan_candidates(index, 1e308, 1.0, -1, stamp, 1)[0]) == 0


# --- corner sides and landmark bounds -------------------------------------------------------------
def test_a_corner_walled_in_on_one_side_keeps_edges_on_the_other_only():
    g = np.zeros((3, 3), np.uint8)
    g[0, 0] = g[2, 0] = 1  # corner (1, 1) wraps cell (0, 0); beyond its free cell (1, 0): a wall and the border
    corners, quad = v.convex_corners(g)
    narrow, wide = v.bend_octants(g, corners, quad)
    i = next(i for i, c in enumerate(corners) if tuple(c) == (1.0, 1.0))
    # only the shallow south-east octant leads on (into cell (2, 0)), and a bend between two points
    # outside the corner's cells would need the blocked west side with it: no graph edge at all
    assert quad[i] == 0 and wide[i] == 1 and narrow[i] == 0
    # a path from inside that walled-in cell still bends there
    world = GridWorld(OccupancyMap(g, 1.0))
    d = world.shortest_path_lengths(np.array([[0.5, 1.5]]), np.array([[1.5, 0.5]]))[0]
    assert d == pytest.approx(math.sqrt(2)) and d == pytest.approx(ref.shortest_path(g, (0.5, 1.5), (1.5, 0.5)))


@pytest.mark.parametrize("seed", range(3))
def test_landmark_bounds_change_no_length(seed):
    g = noisy_grid(50, 60, seed, speckle=0.05)
    world = GridWorld(OccupancyMap(g, 1.0))
    labels = world.regions[0]
    region = int(np.bincount(labels.ravel())[1:].argmax()) + 1
    cells = np.argwhere(labels == region)
    rng = np.random.default_rng(seed)
    pick = cells[rng.choice(len(cells), (60, 2))]
    starts, goals = pick[:, 0, ::-1] + 0.5, pick[:, 1, ::-1] + 0.5
    vg = world.visibility_graph(region)
    lm = ps.landmarks(*vg.csr, 16)
    assert np.isfinite(lm).any(axis=0).all()
    plain = vg.shortest_paths(np.zeros((len(vg.corners), 0)), starts, goals)
    bounded = vg.shortest_paths(lm, starts, goals)
    assert np.allclose(plain, bounded, rtol=0, atol=1e-9)
    assert np.array_equal(np.isinf(plain), np.isinf(bounded))
