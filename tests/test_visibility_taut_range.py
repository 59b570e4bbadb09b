"""The searches read, at each corner, only the edges along which the path can go on taut: rows in
angular order (`_csr`), the other quadrant than the way in, from its first taut edge on
(`_taut_range`), so that there they need no `_taut` test of their own. Hand case, every way in on
noisy grids against a plain pass over the row, and lengths against the slow reference."""

import math

import numpy as np
import pytest
from test_visibility_octants import Reference, grid, points

from topoeval.maps import OccupancyMap
from topoeval.metrics import _pair_search as ps
from topoeval.metrics import _visibility as v
from topoeval.metrics.world import GridWorld


def wanted(vg, c, p):
    """The edges of c's row, by a plain pass, in the other quadrant than p and taut there."""
    cx, cy = vg.corners[c]
    ix, iy = cx - vg.corners[p, 0], cy - vg.corners[p, 1]
    side = ps._side(vg.quad[c], -ix, -iy)
    out = []
    for e in range(vg.indptr[c], vg.indptr[c + 1]):
        dx, dy = vg.corners[vg.indices[e]] - (cx, cy)
        if ps._side(vg.quad[c], dx, dy) != side and v._taut(vg.quad[c], ix, iy, dx, dy):
            out.append(e)
    return out


def test_a_lone_cell_corner_reads_the_far_quadrant_from_the_way_in_on():
    g = np.zeros((9, 9), np.uint8)
    g[3, 3] = 1  # corner (4, 4) has its blocked cell towards (-1, -1)
    vg = GridWorld(OccupancyMap(g, 1.0)).visibility_graph()
    at = {tuple(map(int, p)): i for i, p in enumerate(vg.corners)}
    c = at[(4, 4)]
    row = [tuple(map(int, vg.corners[b])) for b in vg.indices[vg.indptr[c]:vg.indptr[c + 1]]]
    assert row == [(4, 3), (3, 4)] and vg.split[c] == vg.indptr[c] + 1  # down the east side, then the north
    # coming in from (3, 4) along the north side, the way on turns down the east side round the cell
    p = at[(3, 4)]
    nbrs = ps._pack_edges(vg.indices, vg.ext, len(vg.corners))
    e0, e1 = ps._taut_range(vg.corners, vg.quad, nbrs, vg.split, c, p, vg.indptr[c], vg.indptr[c + 1])
    assert list(range(e0, e1)) == wanted(vg, c, p)
    assert [tuple(map(int, vg.corners[b])) for b in vg.indices[e0:e1]] == [(4, 3)]


@pytest.mark.parametrize("kind", ["speckle", "jagged", "staircase", "gaps"])
def test_every_way_in_reads_exactly_the_taut_edges_of_the_other_quadrant(kind):
    rng = np.random.default_rng(5)
    g = grid(rng, 24, 30, kind)
    vg = GridWorld(OccupancyMap(g, 1.0)).visibility_graph()
    checked = 0
    nbrs = ps._pack_edges(vg.indices, vg.ext, len(vg.corners))
    for c in range(len(vg.corners)):
        lo, hi = vg.indptr[c], vg.indptr[c + 1]
        sides = [ps._side(vg.quad[c], *(vg.corners[b] - vg.corners[c])) for b in vg.indices[lo:hi]]
        assert sides == sorted(sides) and vg.split[c] == lo + sides.count(0)
        for p in vg.indices[lo:hi]:
            e0, e1 = ps._taut_range(vg.corners, vg.quad, nbrs, vg.split, c, p, lo, hi)
            assert list(range(e0, e1)) == wanted(vg, c, p)  # so the search needs no `_taut` test there
            checked += e1 > e0
    assert checked > 10


@pytest.mark.parametrize("seed", [200, 201])
@pytest.mark.parametrize("kind", ["speckle", "jagged", "staircase", "gaps"])
def test_lengths_reading_only_the_taut_range_match_the_reference(kind, seed):
    rng = np.random.default_rng(seed)
    g = grid(rng, int(rng.integers(9, 13)), int(rng.integers(9, 13)), kind)
    if (g == 0).sum() < 2:
        pytest.skip("no free cells drawn")
    vg = GridWorld(OccupancyMap(g, 1.0)).visibility_graph()
    starts, goals = points(rng, g, 10), points(rng, g, 10)
    got = vg.shortest_paths(ps.landmarks(*vg.csr, 4), starts, goals)
    r = Reference(g)
    for s, t, d in zip(starts, goals, got):
        want = r.length(s, t)
        assert (math.isinf(d) and math.isinf(want)) or abs(d - want) < 1e-9, (s, t, d, want)
