"""The visibility graph's assembly from the corners' neighbour lists: the lists end to end, the CSR in
angular order and which edges can go on taut, against plain numpy definitions and the former
pass over all edges."""

import numpy as np
import pytest

from topoeval.maps import OccupancyMap
from topoeval.metrics import _visibility as v
from topoeval.metrics.world import GridWorld


def noisy(h, w, seed, density):
    rng = np.random.default_rng(seed)
    g = (rng.random((h, w)) < density).astype(np.uint8)
    g[h // 2, 3: w - 4] = 1
    return g


def tangent(quad, d):
    """`_tangent` for an array of directions d (E, 2)."""
    p = d[:, 0] * d[:, 1]
    return np.where((quad == 0) | (quad == 3), p <= 0, p >= 0)


def random_edges(rng, n, size, m):
    """n corners on a small lattice (many collinear directions), random quadrants, and m distinct
    edges a < b tangent at both ends, as a graph's edges are."""
    corners = rng.integers(0, size, (n, 2)).astype(np.float64)
    corners = np.unique(corners, axis=0)
    corners = corners[rng.permutation(len(corners))]
    n = len(corners)
    quad = rng.integers(0, 4, n).astype(np.int8)
    a, b = rng.integers(0, n, (2, m))
    a, b = np.minimum(a, b), np.maximum(a, b)
    d = corners[b] - corners[a]
    ok = (a < b) & tangent(quad[a], d) & tangent(quad[b], -d)
    pairs = np.unique(np.column_stack([a[ok], b[ok]]), axis=0)
    return corners, quad, pairs[:, 0], pairs[:, 1]


def csr_by_numpy(corners, quad, a, b):
    """Each row: its neighbours by (`_angle_key`, index), their lengths, and how many have a key
    below 1.5 (quadrant 0)."""
    n = len(corners)
    rows, cols = np.r_[a, b], np.r_[b, a]
    d = corners[cols] - corners[rows]
    key = np.array([v._angle_key(quad[r], dx, dy) for r, (dx, dy) in zip(rows, d)])
    order = np.lexsort((cols, key, rows))
    rows, cols, key = rows[order], cols[order], key[order]
    indptr = np.r_[0, np.cumsum(np.bincount(rows, minlength=n))]
    weights = np.hypot(corners[rows, 0] - corners[cols, 0], corners[rows, 1] - corners[cols, 1])
    split = indptr[:-1] + np.bincount(rows[key < 1.5], minlength=n)
    return indptr, cols, weights, split


def later_lists(rng, n, a, b):
    """The edges as each corner's later neighbours (count, lists end to end), in shuffled order."""
    order = np.lexsort((rng.random(len(a)), a))
    return np.bincount(a, minlength=n).astype(np.int64), b[order].astype(np.int32)


@pytest.mark.parametrize("seed", range(5))
def test_csr_rows_in_angular_order_then_by_index(seed):
    rng = np.random.default_rng(seed)
    n, size, m = ((40, 8, 6000), (300, 30, 30000), (120, 12, 6000), (400, 40, 60000), (60, 6, 6000))[seed]
    corners, quad, a, b = random_edges(rng, n, size, m)
    count, later = later_lists(rng, len(corners), a, b)
    got = v._csr(corners, quad, count, later)
    want = csr_by_numpy(corners, quad, a, b)
    for g, w in zip(got, want):
        assert np.array_equal(g, w)
    assert got[1].dtype == np.int64 and got[3].dtype == np.int64
    rows = np.repeat(np.arange(len(corners)), np.diff(got[0]))
    d = (corners[got[1]] - corners[rows]).astype(np.int64)
    unit = d // np.gcd(d[:, 0], d[:, 1])[:, None]
    assert len(np.unique(np.column_stack([rows, unit]), axis=0)) < len(rows)  # equal directions in a row


@pytest.mark.parametrize("seed", range(3))
def test_csr_of_a_graph_is_its_rows_in_angular_order(seed):
    g = noisy(30 + 5 * seed, 40, seed, (0.05, 0.12, 0.25)[seed])
    vg = GridWorld(OccupancyMap(g, 1.0)).visibility_graph()
    rows = np.repeat(np.arange(len(vg.corners)), np.diff(vg.indptr))
    up = rows < vg.indices
    for got, want in zip((vg.indptr, vg.indices, vg.weights, vg.split),
                         csr_by_numpy(vg.corners, vg.quad, rows[up], vg.indices[up])):
        assert np.array_equal(got, want)


def test_gather_takes_the_long_rows_from_their_own_lists():
    nb = np.array([[5, 6, -1], [7, 8, 9], [-1, -1, -1], [1, 2, 3]], np.int32)
    count = np.array([2, 4, 0, 5], np.int64)
    over = np.array([1, 3])
    extra = np.array([7, 8, 9, 10, 1, 2, 3, 4, 11], np.int32)
    offsets = np.array([0, 4, 9], np.int64)
    got = v._gather(nb, count, over, extra, offsets)
    assert got.tolist() == [5, 6, 7, 8, 9, 10, 1, 2, 3, 4, 11]
    assert v._gather(nb[:1], count[:1], np.zeros(0, np.int64), np.zeros(0, np.int32), np.zeros(1, np.int64)).tolist() == [5, 6]


def extendable_by_pass(corners, quad, indptr, indices):
    """The former `extendable`: the extreme edge of each free quadrant found by a pass over each row
    with cross products, whatever the rows' order."""
    n = len(indptr) - 1
    best = {}
    for b in range(n):
        f = -np.array(v._blocked_side(quad[b]))
        for e in range(indptr[b], indptr[b + 1]):
            o = f * (corners[indices[e]] - corners[b])
            k = 0 if o[0] >= 0 and o[1] <= 0 else 1
            if (b, k) not in best:
                best[b, k] = o
                continue
            cr = best[b, k][0] * o[1] - best[b, k][1] * o[0]
            if (k == 0 and cr < 0) or (k == 1 and cr > 0):
                best[b, k] = o
    ext = np.zeros(len(indices), bool)
    for a in range(n):
        for e in range(indptr[a], indptr[a + 1]):
            b = indices[e]
            f = -np.array(v._blocked_side(quad[b]))
            i = f * (corners[b] - corners[a])
            k = 1 if -i[0] >= 0 and -i[1] <= 0 else 0
            if (b, k) in best:
                ext[e] = v._taut(0, i[0], i[1], *best[b, k])
    return ext


@pytest.mark.parametrize("seed", range(4))
def test_extendable_reads_the_last_edge_of_each_quadrant(seed):
    rng = np.random.default_rng(seed + 7)
    if seed < 2:
        corners, quad, a, b = random_edges(rng, 150, (8, 25)[seed], 3000)
        indptr, indices, _, split = v._csr(corners, quad, *later_lists(rng, len(corners), a, b))
    else:
        vg = GridWorld(OccupancyMap(noisy(30, 35, seed, 0.1 * seed), 1.0)).visibility_graph()
        corners, quad, indptr, indices, split = vg.corners, vg.quad, vg.indptr, vg.indices, vg.split
        assert np.array_equal(vg.ext, v.extendable(corners, quad, indptr, indices, split))
    got = v.extendable(corners, quad, indptr, indices, split)
    want = extendable_by_pass(corners, quad, indptr, indices)
    assert np.array_equal(got, want) and 0 < got.sum() < len(got)


def convex_corners_by_numpy(blocked, region=None):
    """The former `convex_corners`: the four cells of every lattice point as shifted padded grids."""
    h, w = blocked.shape
    pad = np.ones((h + 2, w + 2), dtype=bool)
    pad[1:-1, 1:-1] = blocked != 0
    sw, se, nw, ne = pad[:-1, :-1], pad[:-1, 1:], pad[1:, :-1], pad[1:, 1:]
    one = (sw.astype(np.int8) + se + nw + ne) == 1
    if region is not None:
        rp = np.zeros((h + 2, w + 2), dtype=bool)
        rp[1:-1, 1:-1] = region
        one &= rp[:-1, :-1] | rp[:-1, 1:] | rp[1:, :-1] | rp[1:, 1:]
    j, i = np.nonzero(one)
    quad = np.where(sw[j, i], 0, np.where(se[j, i], 1, np.where(nw[j, i], 2, 3))).astype(np.int8)
    return np.column_stack([i, j]).astype(np.float64), quad


def bend_octants_by_numpy(blocked, corners, quad):
    """The former `bend_octants`, over all corners at once."""
    h, w = blocked.shape
    pad = np.ones((h + 4, w + 4), dtype=bool)
    pad[2:-2, 2:-2] = blocked != 0
    x, y = corners[:, 0].astype(np.int64), corners[:, 1].astype(np.int64)
    sx = np.where((quad == 0) | (quad == 2), -1, 1)
    sy = np.where(quad <= 1, -1, 1)

    def free(dx, dy):
        return ~pad[y + (dy - 1) // 2 + 2, x + (dx - 1) // 2 + 2]

    def bit(o_pos, o_neg, toward, across):
        return (1 << (2 * np.where(toward > 0, o_pos, o_neg) + (across > 0))).astype(np.uint8)

    w2, n2, s1, e1 = free(3 * sx, -sy), free(sx, -3 * sy), free(-sx, 3 * sy), free(-3 * sx, sy)
    a_near, a_far, b_near, b_far = bit(0, 1, sx, -sy), bit(2, 3, -sy, sx), bit(2, 3, sy, -sx), bit(0, 1, -sx, sy)
    z = np.uint8(0)
    wide = np.where(w2, a_near, z) | np.where(n2, a_far, z) | np.where(s1, b_near, z) | np.where(e1, b_far, z)
    narrow = (np.where(w2 & (s1 | e1), a_near, z) | np.where(n2 & s1, a_far, z)
              | np.where(s1 & (w2 | n2), b_near, z) | np.where(e1 & w2, b_far, z))
    return narrow.astype(np.uint8), wide.astype(np.uint8)


@pytest.mark.parametrize("seed", range(6))
def test_corners_and_their_octants_as_by_whole_grids(seed):
    rng = np.random.default_rng(seed + 30)
    h, w = (int(v_) for v_ in rng.integers(1, 40, 2))
    g = (rng.random((h, w)) < (0.05, 0.2, 0.4, 0.6, 0.9, 0.0)[seed]).astype(np.uint8)
    region = rng.random((h, w)) < 0.3
    for reg in (None, region):
        got, want = v.convex_corners(g, reg), convex_corners_by_numpy(g, reg)
        assert all(np.array_equal(a, b) and a.dtype == b.dtype for a, b in zip(got, want))
        got, want = v.bend_octants(g, *got), bend_octants_by_numpy(g, *want)
        assert all(np.array_equal(a, b) and a.dtype == b.dtype for a, b in zip(got, want))


def test_stable_order_is_a_stable_argsort():
    rng = np.random.default_rng(3)
    key = rng.integers(0, 7, 500)
    order = rng.permutation(500)
    assert np.array_equal(v._stable_order(key, 7, order), order[np.argsort(key[order], kind="stable")])


@pytest.mark.parametrize("seed", range(3))
def test_scan_index_orders_as_by_argsort(seed):
    rng = np.random.default_rng(seed + 40)
    g = noisy(int(rng.integers(5, 40)), int(rng.integers(5, 40)), seed, 0.2)
    corners = v.convex_corners(g)[0]
    corners = corners[rng.permutation(len(corners))]
    h, w = g.shape
    x, y = corners[:, 0].astype(np.int64), corners[:, 1].astype(np.int64)
    by_row = np.argsort(y * (w + 2) + x, kind="stable")
    by_col = by_row[np.argsort(x[by_row], kind="stable")]
    idx = v.scan_index(g, corners)
    assert np.array_equal(idx[4], by_col) and np.array_equal(idx[9], by_row)
    assert np.array_equal(idx[3], y[by_col]) and np.array_equal(idx[8], x[by_row])
    assert np.array_equal(idx[2], np.searchsorted(x[by_col], np.arange(w + 2)))
    nbr, frr = v._runs(np.ascontiguousarray(g.T))
    assert np.array_equal(idx[5], nbr) and np.array_equal(idx[6], frr)
