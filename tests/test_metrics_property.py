"""The metrics against deliberately simple, slow reference implementations on random worlds."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

import reference as ref
from topoeval.config import EvalConfig
from topoeval.errors import InputError
from topoeval.graph import TopoGraph
from topoeval.maps import OccupancyMap
from topoeval.metrics import consistency, evaluate
from topoeval.metrics import _kernels as k
from topoeval.metrics.world import GridWorld

SETTINGS = settings(deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)


@st.composite
def grids(draw, max_side=6, density=0.35):
    h = draw(st.integers(2, max_side))
    w = draw(st.integers(2, max_side))
    cells = draw(st.lists(st.floats(0, 1), min_size=h * w, max_size=h * w))
    return (np.array(cells).reshape(h, w) < density).astype(np.uint8)


def coord(limit):
    """Points on the lattice, on half-cells, or anywhere: the degenerate cases matter most."""
    return st.one_of(st.integers(0, limit).map(float), st.integers(0, 2 * limit).map(lambda v: v / 2),
                     st.floats(0, limit, allow_nan=False))


@SETTINGS
@given(data=st.data())
def test_segment_test_matches_exact_geometry(data):
    g = data.draw(grids(8))
    h, w = g.shape
    a = (data.draw(coord(w)), data.draw(coord(h)))
    b = (data.draw(coord(w)), data.draw(coord(h)))
    assert k.segment_blocked(g, a[0], a[1], b[0], b[1]) == ref.segment_blocked(g, a, b)
    clear = k.clearance(g)
    assert k.segment_blocked_fast(g, clear, a[0], a[1], b[0], b[1]) == ref.segment_blocked(g, a, b)


def test_segment_fast_path_on_long_segments():
    rng = np.random.default_rng(3)
    g = (rng.random((60, 60)) < 0.02).astype(np.uint8)
    clear = k.clearance(g)
    for _ in range(300):
        a, b = rng.uniform(0, 60, 2), rng.uniform(0, 60, 2)
        assert k.segment_blocked_fast(g, clear, *a, *b) == k.segment_blocked(g, *a, *b) == ref.segment_blocked(g, a, b)


@settings(SETTINGS, max_examples=25)
@given(g=grids(5), data=st.data())
def test_any_angle_shortest_paths_are_exact(g, data):
    free = np.argwhere(g == 0)
    if len(free) < 2:
        return
    i = data.draw(st.integers(0, len(free) - 1))
    j = data.draw(st.integers(0, len(free) - 1))
    s = (free[i][1] + 0.5, free[i][0] + 0.5)
    t = (free[j][1] + 0.5, free[j][0] + 0.5)
    d = GridWorld(OccupancyMap(g, 1.0)).shortest_path_lengths(np.array([s]), np.array([t]))[0]
    expected = ref.shortest_path(g, s, t)
    if math.isinf(expected):
        assert math.isinf(d)
        return
    assert d == expected or abs(d - expected) < 1e-9
    # bounds: never shorter than the straight line, never longer than an 8-connected grid path
    assert d >= math.dist(s, t) - 1e-9
    assert d <= ref.grid8_length(g, tuple(free[i]), tuple(free[j])) + 1e-9


@st.composite
def worlds_and_graphs(draw, max_side=6, max_vertices=7):
    g = draw(grids(max_side, 0.25))
    h, w = g.shape
    n = draw(st.integers(0, max_vertices))
    pts = [(draw(st.floats(0.01, w - 0.01)), draw(st.floats(0.01, h - 0.01))) for _ in range(n)]
    pairs = draw(st.lists(st.tuples(st.integers(0, max(n - 1, 0)), st.integers(0, max(n - 1, 0))), max_size=12))
    edges = [(a, b) for a, b in pairs if n and a != b]
    graph = TopoGraph.from_lists(list(enumerate(pts)), edges, frame="ground_truth")
    return OccupancyMap(g, 1.0), graph


@settings(SETTINGS, max_examples=40)
@given(wg=worlds_and_graphs())
def test_components_coverage_and_p_obstacle(wg):
    m, graph = wg
    cfg = EvalConfig(nav_pairs=0, coverage_radius=2.5, run_height_sweep="never")
    r = evaluate(graph, m, config=cfg)
    n_comp, _ = ref.components(graph.num_vertices, graph.edges.tolist())
    assert r["components"] == n_comp
    edges = graph.edges.tolist()
    crossing = [ref.segment_blocked(m.grid, graph.positions[u, :2], graph.positions[v, :2]) for u, v in edges]
    assert r["p_obstacle"] == (sum(crossing) / len(edges) if edges else 0.0)
    # coverage: the largest free region (no trajectory), viewpoints of the main component
    labels = ref.regions4(m.grid)
    if labels.max() == 0:
        assert r["coverage"] == 0
        return
    largest = np.bincount(labels.ravel())[1:].argmax() + 1
    main = sorted(ref.main_component(graph.num_vertices, edges))
    views = [tuple(graph.positions[i, :2]) for i in main]
    assert r["coverage"] == ref.coverage(m.grid, labels == largest, views, 2.5)


@settings(SETTINGS, max_examples=40)
@given(n=st.integers(0, 12), data=st.data())
def test_consistency_matches_double_loop(n, data):
    pts = st.tuples(st.floats(-3, 3), st.floats(-3, 3))
    gt = np.array([data.draw(pts) for _ in range(n)]).reshape(-1, 2)
    est = np.array([data.draw(pts) for _ in range(n)]).reshape(-1, 2)
    delta = data.draw(st.floats(0.1, 4))
    value, pairs, _ = consistency(np.column_stack([gt, np.zeros(n)]), np.column_stack([est, np.zeros(n)]), delta)
    expected, count = ref.consistency(gt.tolist(), est.tolist(), delta)
    assert len(pairs) == count and math.isclose(value, expected, rel_tol=1e-12, abs_tol=1e-12)


@settings(SETTINGS, max_examples=12)
@given(wg=worlds_and_graphs(5, 6))
def test_success_and_spl(wg):
    m, graph = wg
    cfg = EvalConfig(nav_pairs=4, seed=1, run_height_sweep="never")
    labels = ref.regions4(m.grid)
    if labels.max() == 0 or np.bincount(labels.ravel())[1:].max() < 2:  # nothing to draw pairs from: refused
        with pytest.raises(InputError, match="fewer than 2 free cells"):
            evaluate(graph, m, config=cfg)
        return
    r = evaluate(graph, m, config=cfg)
    pairs = r.details["pairs"]
    gt = [ref.shortest_path(m.grid, tuple(s), tuple(g)) for s, g in zip(pairs.starts, pairs.goals)]
    assert np.allclose(pairs.gt_lengths, gt)
    if graph.num_vertices == 0:
        assert r["success"] == 0 and r["spl"] == 0
        return
    success, spl = ref.navigation(m.grid, [tuple(p) for p in graph.positions[:, :2]], graph.edges.tolist(),
                                  [tuple(s) for s in pairs.starts], [tuple(g) for g in pairs.goals], gt)
    assert math.isclose(r["success"], success) and math.isclose(r["spl"], spl, abs_tol=1e-9)
