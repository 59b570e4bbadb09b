"""Polyanya over the rectangle mesh: the mesh covers the free cells exactly, and the lengths are the
visibility graph's and the slow reference's (hand-checked worlds; random speckle, jagged-wall,
staircase and thin-gap grids; ends at centres, on sides, at lattice points and anywhere)."""

import math

import numba
import numpy as np
import pytest

import reference as ref
import test_visibility_octants as tvo
from topoeval.maps import OccupancyMap
from topoeval.metrics import _polyanya as pa
from topoeval.metrics._mesh import RectMesh
from topoeval.metrics.world import GridWorld


def same(a, b):
    return (math.isinf(a) and math.isinf(b)) or abs(a - b) < 1e-9


# --- the mesh -----------------------------------------------------------------------------------
@pytest.mark.parametrize("method", ["runs", "grown"])
@pytest.mark.parametrize("seed", range(4))
def test_mesh_covers_the_free_cells_and_shares_whole_edges(method, seed):
    rng = np.random.default_rng(seed)
    g = tvo.grid(rng, 9, 11, ["speckle", "jagged", "staircase", "gaps"][seed])
    m = RectMesh(g, method)
    assert ((m.label >= 0) == (g == 0)).all()
    for p, (x0, y0, x1, y1) in enumerate(m.rects):
        assert (m.label[y0:y1, x0:x1] == p).all()  # each rectangle is its cells, all free
    assert (m.label >= 0).sum() == ((m.rects[:, 2] - m.rects[:, 0]) * (m.rects[:, 3] - m.rects[:, 1])).sum()
    owner = np.repeat(np.arange(m.n_polygons), np.diff(m.ptr))
    nxt = np.r_[np.arange(1, len(m.vx)), 0]
    nxt[m.ptr[1:] - 1] = m.ptr[:-1]  # each polygon's last vertex goes back to its first
    for e in np.flatnonzero(m.nbr >= 0):
        f = m.twin[e]
        assert owner[f] == m.nbr[e] and m.nbr[f] == owner[e] and m.twin[f] == e
        # the same segment, run the other way
        assert (m.vx[e], m.vy[e], m.vx[nxt[e]], m.vy[nxt[e]]) == (m.vx[nxt[f]], m.vy[nxt[f]], m.vx[f], m.vy[f])


@pytest.mark.parametrize("seed", range(3))
def test_what_hangs_by_one_edge_is_numbered_as_subtrees(seed):
    g = tvo.grid(np.random.default_rng(seed), 14, 16, ["jagged", "gaps", "speckle"][seed])
    m = RectMesh(g)
    parent, tin, tout = m.tree.T
    neighbours = [set(m.nbr[m.ptr[p]:m.ptr[p + 1]]) - {-1} for p in range(m.n_polygons)]
    for q in range(m.n_polygons):
        below = {p for p in range(m.n_polygons) if tin[q] <= tin[p] <= tout[q]}
        chain = set()  # q and every rectangle whose parents lead to q
        for p in range(m.n_polygons):
            a = p
            while a >= 0 and a != q:
                a = parent[a]
            if a == q:
                chain.add(p)
        assert below == chain
        if parent[q] >= 0:  # only the edge to the parent leaves what hangs from q
            assert {int(r) for p in below for r in neighbours[p]} - below == {parent[q]}


def test_cells_touching_only_at_a_pinch_share_no_edge():
    g = np.array([[0, 1], [1, 0]], np.uint8)
    m = RectMesh(g)
    assert m.n_polygons == 2 and (m.nbr == -1).all()


def test_open_floor_is_few_large_rectangles():
    g = np.zeros((40, 60), np.uint8)
    g[10:12, 20:22] = 1
    assert RectMesh(g).n_polygons <= 6


# --- hand-checkable worlds --------------------------------------------------------------------------
def lengths(g, starts, goals, **kw):
    return pa.Polyanya(np.asarray(g, np.uint8)).lengths(np.array(starts, float), np.array(goals, float), **kw)


def test_open_room_is_a_straight_line():
    # along the border too; the grid's outer corner is outside free space (as beyond the grid)
    got = lengths(np.zeros((5, 6)), [(0.5, 0.5), (1.0, 0.0), (2.5, 2.5), (0.5, 0.5)],
                  [(5.5, 4.5), (6.0, 2.5), (2.5, 2.5), (0.0, 0.0)])
    assert got.tolist() == pytest.approx([math.hypot(5, 4), math.hypot(5, 2.5), 0.0, math.inf], abs=1e-12)


def test_one_wall_goes_round_its_end():
    g = np.zeros((5, 5), np.uint8)
    g[0:4, 2] = 1  # cells x in [2, 3], y in [0, 4]: the way round is over (2, 4) and (3, 4)
    got = lengths(g, [(0.5, 0.5)], [(4.5, 0.5)])
    assert got[0] == pytest.approx(2 * math.hypot(1.5, 3.5) + 1.0, abs=1e-12)


def test_a_pinch_is_refused():
    # blocked (row 1, col 1) and (row 2, col 0) touch at the lattice point (1, 2), which the
    # straight segment passes through; the way round goes over (1, 1), (2, 1) and (2, 2)
    g = np.array([[0, 0, 0], [0, 1, 0], [1, 0, 0], [0, 0, 0]], np.uint8)
    got = lengths(g, [(0.5, 1.5), (0.5, 0.5)], [(1.5, 2.5), (1.0, 2.0)])
    assert got[0] == pytest.approx(2 + math.sqrt(2), abs=1e-12)
    assert ref.shortest_path(g, (0.5, 1.5), (1.5, 2.5)) == pytest.approx(got[0], abs=1e-9)
    assert math.isinf(got[1])  # ending on the pinch itself
    assert math.isinf(lengths([[0, 1], [1, 0]], [(0.5, 0.5)], [(1.5, 1.5)])[0])


def test_an_unreachable_goal_has_no_path():
    g = np.zeros((6, 6), np.uint8)
    g[2:5, 2] = g[2:5, 4] = g[2, 2:5] = g[4, 2:5] = 1  # a sealed cell at (row 3, col 3)
    got = lengths(g, [(0.5, 0.5)] * 4, [(3.5, 3.5), (2.5, 2.5), (np.nan, 1.0), (7.0, 1.0)])
    assert np.isinf(got).all()


# --- against the visibility graph and the reference ----------------------------------------------
@pytest.mark.parametrize("kind", ["speckle", "jagged", "staircase", "gaps"])
@pytest.mark.parametrize("seed", range(1))
def test_lengths_anywhere_match_the_reference_and_the_visibility_graph(kind, seed):
    rng = np.random.default_rng(seed)
    g = tvo.grid(rng, int(rng.integers(5, 8)), int(rng.integers(5, 8)), kind)
    if (g == 0).sum() < 2:
        pytest.skip("no free cells drawn")
    starts, goals = tvo.points(rng, g, 16), tvo.points(rng, g, 16)
    got = lengths(g, starts, goals)
    vg = GridWorld(OccupancyMap(g, 1.0)).shortest_path_lengths(starts, goals)
    r = tvo.Reference(g)
    for s, t, d, e in zip(starts, goals, got, vg):
        assert same(d, r.length(s, t)) and same(d, e), (s, t, d, e)


@pytest.mark.parametrize("kind", ["speckle", "jagged", "staircase", "gaps"])
def test_larger_noisy_grids_match_the_visibility_graph(kind):
    rng = np.random.default_rng(11)
    g = tvo.grid(rng, 30, 34, kind)
    starts, goals = tvo.points(rng, g, 60), tvo.points(rng, g, 60)
    vg = GridWorld(OccupancyMap(g, 1.0)).shortest_path_lengths(starts, goals)
    for method in ("runs", "grown"):
        got = pa.Polyanya(g, method).lengths(starts, goals)
        assert all(same(a, b) for a, b in zip(got, vg))


def test_ends_on_lattice_points_and_sides_match_the_reference():
    rng = np.random.default_rng(5)
    g = tvo.grid(rng, 5, 5, "staircase")
    h, w = g.shape
    goals = np.array([(i, j) for j in range(h + 1) for i in range(w + 1)]
                     + [(i + 0.5, j) for j in range(h + 1) for i in range(w)]
                     + [(i, j + 0.5) for j in range(h) for i in range(w + 1)], float)
    free = np.argwhere(g == 0)
    starts = np.repeat(free[rng.integers(0, len(free), 1)][:, ::-1] + 0.5, len(goals), axis=0)
    got = lengths(g, starts, goals)
    r = tvo.Reference(g)
    assert all(same(d, r.length(s, t)) for s, t, d in zip(starts, goals, got))


def test_landmark_bounds_change_no_length_and_save_work():
    g = tvo.grid(np.random.default_rng(3), 40, 44, "jagged")
    rng = np.random.default_rng(0)
    starts, goals = tvo.points(rng, g, 40), tvo.points(rng, g, 40)
    p = pa.Polyanya(g)
    plain = p.lengths(starts, goals)
    plain_pops = p.counts[:, 1].sum()
    bounded = p.lengths(starts, goals, landmarks=4)
    assert all(same(a, b) for a, b in zip(plain, bounded))
    assert p.counts[:, 1].sum() < plain_pops


def test_lengths_do_not_depend_on_chunks_threads_or_room():
    g = tvo.grid(np.random.default_rng(2), 30, 30, "speckle")
    rng = np.random.default_rng(1)
    starts, goals = tvo.points(rng, g, 50), tvo.points(rng, g, 50)
    p = pa.Polyanya(g)
    want = p.lengths(starts, goals)
    m = p.mesh
    bad = np.isinf(want)
    s, t = starts.copy(), goals.copy()
    s[bad] = t[bad] = -1.0
    none = np.zeros((50, 0))
    for chunks, room in ((1, 16), (50, 16), (3, 1 << 12)):
        got = pa.pair_lengths(m.ptr, m.vx, m.vy, m.nbr, m.twin, m.degree, m.tree, m.rects, m.vs, p.lattice, m.label,
                              p.n_corners, s, t, np.zeros((0, max(p.n_corners, 1))), none, none, chunks, room,
                              np.zeros((50, 2), np.int64))
        assert np.array_equal(got[~bad], want[~bad])
    threads = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        assert np.array_equal(p.lengths(starts, goals), want)
    finally:
        numba.set_num_threads(threads)
