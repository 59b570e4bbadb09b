"""What the corners' scans leave out before the exact tests: corners that cannot see the scanning
corner in their own octants, and for a segment the scan kept clear up to its last strip, all but one
cell. Against the unfiltered scan, the exact segment test and the all-pairs graph on noisy grids."""

import numpy as np
import pytest

from topoeval.metrics import _kernels as k
from topoeval.maps import OccupancyMap
from topoeval.metrics import _visibility as v
from topoeval.metrics.world import GridWorld
from visibility_edges import all_pair_edges, scan_edges


def noisy(h, w, seed, density):
    """Random blocked cells with a wall: many corners, short and long views."""
    rng = np.random.default_rng(seed)
    g = (rng.random((h, w)) < density).astype(np.uint8)
    g[h // 3, 2: w - 5] = 1
    return g


def scan(vg, a, keep, kmode, upper=True):
    n = len(vg.corners)
    out, sure = np.empty(n, np.int64), np.empty(n, np.bool_)
    m = v._scan_into(vg.idx, vg.corners[a, 0], vg.corners[a, 1], vg.narrow[a], np.zeros(n, np.int64), 1, upper,
                     out, sure, keep, kmode)
    return out[:m], sure[:m]


def test_way_back_in_octants_by_cone():
    # a corner east of p at (3, 1) sees p along (-3, -1): in the west cone's half with dy <= 0 (bit 2)
    assert v._way_back_in_octants(np.uint8(1 << 2), 0, 3.0, 1.0)
    assert not v._way_back_in_octants(np.uint8(1 << 3), 0, 3.0, 1.0)
    # a corner north of p (cone 2) at (dx, dy) = (1, 3) sees p along (-1, -3): the south cone, dx <= 0 (bit 6)
    assert v._way_back_in_octants(np.uint8(1 << 6), 2, 3.0, 1.0)
    # west (cone 1, a = -x) at (dx, dy) = (-2, 2): back along (2, -2), a diagonal: bits 0 and 7
    assert v._way_back_in_octants(np.uint8(1 << 0), 1, 2.0, 2.0)
    assert v._way_back_in_octants(np.uint8(1 << 7), 1, 2.0, 2.0)
    assert not v._way_back_in_octants(np.uint8(1 << 5), 1, 2.0, 2.0)
    # south (cone 3, a = -y) at (dx, dy) = (0, -4): back along (0, 4), in both halves of the north cone
    assert v._way_back_in_octants(np.uint8(1 << 4), 3, 4.0, 0.0)
    assert v._way_back_in_octants(np.uint8(1 << 5), 3, 4.0, 0.0)


@pytest.mark.parametrize("seed", range(4))
def test_filtered_scan_lists_exactly_the_corners_that_see_back(seed):
    g = noisy(30, 40, seed, (0.05, 0.1, 0.2, 0.3)[seed])
    vg = GridWorld(OccupancyMap(g, 1.0)).visibility_graph()
    for keep in (vg.narrow, vg.wide):
        for a in range(0, len(vg.corners), 3):
            for upper in (True, False):
                full, full_sure = scan(vg, a, keep, 0, upper)
                got, got_sure = scan(vg, a, keep, 1, upper)
                d = vg.corners[full] - vg.corners[a]
                back = np.array([v._in_oct(keep[c], -dx, -dy) for c, (dx, dy) in zip(full, d)], bool)
                assert got.tolist() == full[back].tolist()
                assert got_sure.tolist() == full_sure[back].tolist()


@pytest.mark.parametrize("seed", range(3))
def test_filtered_scans_give_the_all_pairs_graph(seed):
    g = noisy(35, 45, seed + 10, (0.04, 0.12, 0.25)[seed])
    world = GridWorld(OccupancyMap(g, 1.0))
    assert scan_edges(world) == all_pair_edges(world)


def test_last_cell_is_the_one_the_segment_comes_through():
    g = np.zeros((4, 4), np.uint8)
    g[1, 1] = 1  # the cell with corners (1, 1), (2, 1), (1, 2), (2, 2)
    assert not v._last_cell_free(g, 3.0, 2.0, 2.0, 2.0)  # arriving at (2, 2) from the south-west
    assert v._last_cell_free(g, -3.0, 2.0, 2.0, 2.0)  # from the south-east: cell (1, 2)
    assert not v._last_cell_free(g, -1.0, -1.0, 1.0, 1.0)  # at (1, 1) from the north-east, diagonally
    assert v._last_cell_free(g, 3.0, 0.0, 2.0, 2.0)  # along a lattice line: never both cells


@pytest.mark.parametrize("seed", range(6))
def test_last_cell_test_agrees_with_the_exact_segment_test_where_the_scan_is_sure(seed):
    rng = np.random.default_rng(seed)
    g = noisy(int(rng.integers(12, 40)), int(rng.integers(12, 40)), seed + 20, (0.05, 0.15, 0.3)[seed % 3])
    vg = GridWorld(OccupancyMap(g, 1.0)).visibility_graph()
    n = len(vg.corners)
    pts = rng.random((60, 2)) * g.shape[::-1]
    pts[30:] = np.floor(pts[30:] * 2) / 2  # cell centres, sides and lattice points
    pts = np.vstack([vg.corners, pts[~v.outside_free_space(g, pts)]])
    checked = 0
    for px, py in pts:
        listed, sure = v.scan_candidates(vg.idx, px, py, -1, np.zeros(n, np.int64), 1)
        for c in listed[sure]:
            bx, by = vg.corners[c]
            free = v._last_cell_free(g, bx - px, by - py, bx, by)
            assert free == (not k.segment_blocked(g, px, py, bx, by))
            checked += 1
    assert checked > 100


def runs_by_numpy(g):
    """`_runs` the slow way: the first blocked and the first free cell at or after each row."""
    n, m = g.shape
    nb, fr = np.full((n + 1, m), n), np.full((n + 1, m), n)
    for s in range(m):
        for r in range(n):
            b = np.flatnonzero(g[r:, s] != 0)
            f = np.flatnonzero(g[r:, s] == 0)
            nb[r, s] = r + b[0] if len(b) else n
            fr[r, s] = r + f[0] if len(f) else n
    return nb, fr


@pytest.mark.parametrize("rows, dtype", [(9, np.int16), (2 ** 15, np.int32)])
def test_runs_fit_their_type(rows, dtype):
    g = np.zeros((rows, 3), np.uint8)
    g[[0, 2, 3, rows - 1], 0] = 1
    g[1:5, 2] = 1
    nb, fr = v._runs(g)
    assert nb.dtype == fr.dtype == dtype
    if rows < 100:
        want_nb, want_fr = runs_by_numpy(g)
        assert np.array_equal(nb, want_nb) and np.array_equal(fr, want_fr)
    else:  # the values beyond int16
        assert nb[5, 0] == rows - 1 and fr[rows - 1, 0] == rows and nb[5, 2] == rows and nb[rows, 1] == rows


@pytest.mark.parametrize("seed", range(3))
def test_scan_index_first_corner_at_and_summed_area(seed):
    rng = np.random.default_rng(seed)
    g = noisy(int(rng.integers(5, 30)), int(rng.integers(5, 30)), seed, 0.2)
    corners = v.convex_corners(g)[0]
    corners = corners[rng.permutation(len(corners))]  # any order
    idx = v.scan_index(g, corners)
    h, w = g.shape
    for ptr, pos, ids, first, line_of, pos_of, n_lines, n_pos in (
            (idx[2], idx[3], idx[4], idx[10], corners[:, 0], corners[:, 1], w, h),
            (idx[7], idx[8], idx[9], idx[11], corners[:, 1], corners[:, 0], h, w)):
        assert first.shape == (n_pos + 2, n_lines + 1)
        for l in range(n_lines + 1):
            on = np.flatnonzero(line_of == l)
            assert sorted(ids[ptr[l]:ptr[l + 1]].tolist()) == sorted(on.tolist())
            assert np.all(np.diff(pos[ptr[l]:ptr[l + 1]]) > 0)
            for q in range(n_pos + 2):
                assert first[q, l] == np.sum(pos_of[on] < q)
    sat = idx[12]
    r, c = rng.integers(0, h + 1), rng.integers(0, w + 1)
    assert sat[r, c] == g[:r, :c].sum() and sat[h, w] == g.sum()
