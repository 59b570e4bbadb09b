"""What the visibility graph and its searches leave out without changing a length: edges through
another corner (a straight pass there is as short), and, in the searches, edges along which a path
cannot go on taut (`extendable`). Hand cases, a brute-force check of `extendable`, and lengths on
noisy grids against the slow reference with the search's filter on and off."""

import math

import numpy as np
import pytest
from test_visibility_octants import Reference, grid, points

from topoeval.maps import OccupancyMap
from topoeval.metrics import _pair_search as ps
from topoeval.metrics import _visibility as v
from topoeval.metrics.world import GridWorld


def edges(vg):
    rows = np.repeat(np.arange(len(vg.corners)), np.diff(vg.indptr))
    at = {tuple(map(float, c)): i for i, c in enumerate(vg.corners)}
    return {(tuple(vg.corners[a]), tuple(vg.corners[b])) for a, b in zip(rows, vg.indices)}, at


def test_an_edge_through_a_corner_is_left_out_and_the_straight_pass_kept():
    g = np.zeros((10, 10), np.uint8)
    g[2, 2] = g[5, 5] = g[8, 8] = 1  # lone cells: their corners (3, 2), (6, 5), (9, 8) lie on one line
    world = GridWorld(OccupancyMap(g, 1.0))
    vg = world.visibility_graph()
    e, _ = edges(vg)
    a, c, b = (3.0, 2.0), (6.0, 5.0), (9.0, 8.0)
    assert (a, c) in e and (c, b) in e and (c, a) in e and (b, c) in e
    assert (a, b) not in e and (b, a) not in e
    at = v.octants_at(vg.lattice.shape, vg.corners, vg.narrow)
    assert v.through_corner(vg.idx, at, vg.narrow, 3.0, 2.0, 6.0, 6.0)
    assert not v.through_corner(vg.idx, at, vg.narrow, 3.0, 2.0, 3.0, 3.0)  # nothing strictly between
    rng = np.random.default_rng(0)
    starts, goals = points(rng, g, 12), points(rng, g, 12)
    got = world.shortest_path_lengths(starts, goals)
    r = Reference(g)
    for s, t, d in zip(starts, goals, got):
        assert abs(d - r.length(s, t)) < 1e-9


def test_along_a_lattice_row_or_column_the_corners_on_it_are_read():
    g = np.zeros((10, 12), np.uint8)
    g[2, 2] = g[2, 5] = g[2, 8] = 1  # corners (3, 2), (5, 2), (6, 2), (8, 2) on the lattice row y = 2
    for grid_, flip in ((g, False), (np.ascontiguousarray(g.T), True)):
        vg = GridWorld(OccupancyMap(grid_, 1.0)).visibility_graph()
        at = v.octants_at(vg.lattice.shape, vg.corners, vg.narrow)

        def through(x, y, dx, dy):
            if flip:
                x, y, dx, dy = y, x, dy, dx
            return v.through_corner(vg.idx, at, vg.narrow, x, y, dx, dy)

        assert through(3.0, 2.0, 5.0, 0.0) and through(8.0, 2.0, -5.0, 0.0)
        assert through(3.0, 2.0, 3.0, 0.0)  # (6, 2) at the far end, (5, 2) inside
        assert not through(5.0, 2.0, 1.0, 0.0) and not through(3.0, 2.0, 2.0, 0.0)
        e, _ = edges(vg)
        a, b = ((3.0, 2.0), (8.0, 2.0)) if not flip else ((2.0, 3.0), (2.0, 8.0))
        assert (a, b) not in e


def extendable_brute(vg):
    """For each directed edge a->b: some edge b->w with w in the other one of b's two free
    quadrants than a, and a->b->w taut."""
    c, quad = vg.corners, vg.quad
    out = np.zeros(len(vg.indices), bool)
    for a in range(len(c)):
        for e in range(vg.indptr[a], vg.indptr[a + 1]):
            b = vg.indices[e]
            sx = -1.0 if quad[b] in (0, 2) else 1.0
            sy = -1.0 if quad[b] <= 1 else 1.0

            def side(p):  # 1 in the free quadrant towards (-sx, sy), 2 towards (sx, -sy)
                dx, dy = c[p] - c[b]
                return 1 if -sx * dx >= 0 and sy * dy >= 0 else 2

            i = c[b] - c[a]
            for f in range(vg.indptr[b], vg.indptr[b + 1]):
                w = vg.indices[f]
                o = c[w] - c[b]
                if side(w) != side(a) and v._taut(quad[b], i[0], i[1], o[0], o[1]):
                    out[e] = True
                    break
    return out


@pytest.mark.parametrize("kind", ["speckle", "jagged", "staircase", "gaps"])
def test_extendable_matches_brute_force(kind):
    rng = np.random.default_rng(3)
    g = grid(rng, 24, 30, kind)
    vg = GridWorld(OccupancyMap(g, 1.0)).visibility_graph()
    want = extendable_brute(vg)
    assert np.array_equal(vg.ext, want)
    assert want.any() and not want.all()


@pytest.mark.parametrize("seed", [100, 101, 102])
@pytest.mark.parametrize("kind", ["speckle", "jagged", "staircase", "gaps"])
def test_lengths_with_and_without_the_search_filter_match_the_reference(kind, seed):
    rng = np.random.default_rng(seed)
    g = grid(rng, int(rng.integers(6, 9)), int(rng.integers(6, 9)), kind)
    if (g == 0).sum() < 2:
        pytest.skip("no free cells drawn")
    world = GridWorld(OccupancyMap(g, 1.0))
    vg = world.visibility_graph()
    lm = ps.landmarks(*vg.csr, 4)
    starts, goals = points(rng, g, 12), points(rng, g, 12)
    got = vg.shortest_paths(lm, starts, goals)
    kept = vg.ext
    try:
        vg.ext = np.ones_like(kept)
        unfiltered = vg.shortest_paths(lm, starts, goals)
    finally:
        vg.ext = kept
    r = Reference(g)
    for s, t, d, u in zip(starts, goals, got, unfiltered):
        want = r.length(s, t)
        for x in (d, u):
            assert (math.isinf(x) and math.isinf(want)) or abs(x - want) < 1e-9, (s, t, x, want)
