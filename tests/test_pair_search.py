"""The pair searches' cheaper inner loop: the edges packed one int32 each (far corner, `ext`), an 8-ary
heap with keys lowered in place (its order among equal keys is not a binary heap's: the lengths do
not depend on it), without landmarks no bound cache, and start and goal scans first cut to the
ellipse round the pair. Hand cases, and lengths with and without landmarks against the slow
reference."""

import math

import numpy as np
import pytest
from test_visibility_octants import Reference, grid, points

from topoeval.maps import OCCUPIED, OccupancyMap
from topoeval.metrics import _pair_search as ps
from topoeval.metrics.world import GridWorld


def test_packed_edges_hold_the_far_corner_and_whether_it_goes_on():
    indices = np.array([0, 5, 7, (1 << 30) - 2], np.int64)
    ext = np.array([True, False, True, False])
    packed = ps._pack_edges(indices, ext, (1 << 30) - 1)
    assert packed.dtype == np.int32
    assert (packed >> 1).tolist() == indices.tolist() and (packed & 1).astype(bool).tolist() == ext.tolist()
    assert packed.tolist() == [1, 10, 15, (1 << 31) - 4]
    with pytest.raises(ValueError):
        ps._pack_edges(indices, ext, 1 << 30)  # corner ids that int32 could not hold doubled


@pytest.mark.parametrize("seed", range(6))
def test_the_heap_takes_out_the_smallest_key_with_many_equal_keys(seed):
    """Against a plain dict of keys: each take is a least key, its item leaves (pos -1), and keys are
    only lowered in place (the size counts each item once). Sizes cross 8-ary levels both ways."""
    rng = np.random.default_rng(seed)
    n = 90
    hk, hv, pos = np.empty(n), np.empty(n, np.int32), np.full(n, -1, np.int32)
    size, keys = 0, {}
    for step in range(3000):
        if size and rng.random() < (0.3 if step < 1500 else 0.7):
            key, val, size = ps._heap_take(hk, hv, pos, size)
            assert key == min(keys.values()) and keys.pop(int(val)) == key and pos[val] == -1
        else:
            val = int(rng.integers(n))
            key = float(rng.integers(0, 6))  # few keys: ties everywhere
            if val in keys and key >= keys[val]:
                continue  # the searches only lower a key
            keys[val] = key
            size = ps._heap_set(hk, hv, pos, size, key, val)
        assert size == len(keys)
        assert all(hk[(i - 1) // 8] <= hk[i] for i in range(1, size))  # the 8-ary heap order
        assert all(pos[hv[i]] == i and hk[i] == keys[int(hv[i])] for i in range(size))
    assert sorted(np.flatnonzero(pos >= 0).tolist()) == sorted(keys)


@pytest.mark.parametrize("landmarks", [0, 3])
@pytest.mark.parametrize("kind", ["speckle", "jagged", "staircase", "gaps"])
def test_lengths_with_and_without_landmarks_match_the_reference(kind, landmarks):
    rng = np.random.default_rng(300 + landmarks)
    g = grid(rng, int(rng.integers(9, 13)), int(rng.integers(9, 13)), kind)
    if (g == 0).sum() < 2:
        pytest.skip("no free cells drawn")
    vg = GridWorld(OccupancyMap(g, 1.0)).visibility_graph()
    starts, goals = points(rng, g, 12), points(rng, g, 12)
    got = vg.shortest_paths(ps.landmarks(*vg.csr, landmarks), starts, goals)
    r = Reference(g)
    for s, t, d in zip(starts, goals, got):
        want = r.length(s, t)
        assert (math.isinf(d) and math.isinf(want)) or abs(d - want) < 1e-9, (s, t, d, want)


def test_many_pairs_without_landmarks_leave_the_scratch_clean():
    """One chunk, so each pair runs on what the last left: its lengths must be those of one pair per
    chunk (fresh scratch), with heaps too small at first as well."""
    rng = np.random.default_rng(17)
    g = grid(rng, 14, 14, "speckle")
    vg = GridWorld(OccupancyMap(g, 1.0)).visibility_graph()
    lm = ps.landmarks(*vg.csr, 0)
    starts, goals = points(rng, g, 60), points(rng, g, 60)
    args = (vg.blocked, vg.clear, vg.idx, vg.corners, vg.quad, vg.narrow, vg.wide, vg.lattice, *vg.csr, vg.ext,
            vg.split, lm, starts, goals)
    shared = ps.pair_shortest_paths(*args, 1, ps.HEAP_ROOM)
    assert np.array_equal(ps.pair_shortest_paths(*args, len(starts), ps.HEAP_ROOM), shared)
    assert np.array_equal(ps.pair_shortest_paths(*args, 1, 1), shared)
    assert np.isfinite(shared).sum() > 10


def _args(vg, starts, goals):
    return (vg.blocked, vg.clear, vg.idx, vg.corners, vg.quad, vg.narrow, vg.wide, vg.lattice, *vg.csr, vg.ext,
            vg.split, ps.landmarks(*vg.csr, 0), np.ascontiguousarray(starts, float),
            np.ascontiguousarray(goals, float))


def test_a_detour_far_longer_than_the_ellipse_is_found_after_the_full_scans():
    """A wall between start and goal: the way round its end is 3.3 times the straight line, so the
    first scans (to 1.5 times it) see no corner the path bends at, and the search must widen."""
    g = np.zeros((24, 21), np.uint8)
    g[:18, 10] = OCCUPIED  # cells x = 10, rows 0..17: the way round is past corners (10, 18) and (11, 18)
    vg = GridWorld(OccupancyMap(g, 1.0)).visibility_graph()
    s, t = np.array([[5.5, 2.5]]), np.array([[15.5, 2.5]])
    want = 2 * math.hypot(4.5, 15.5) + 1.0
    for ellipse in (1.0, 1.5, 3.0, math.inf):
        d = ps.pair_shortest_paths(*_args(vg, s, t), 1, ps.HEAP_ROOM, ellipse)[0]
        assert abs(d - want) < 1e-9, (ellipse, d)


@pytest.mark.parametrize("kind", ["speckle", "jagged", "staircase", "gaps"])
def test_the_ellipse_first_gives_the_lengths_of_full_scans_to_the_bit(kind):
    """Whatever the ellipse, from the straight line itself (every search widens) to none: the same
    corners are settled at the same distances, so the lengths are equal bit for bit (the default's
    against the slow reference: above)."""
    rng = np.random.default_rng(41)
    g = grid(rng, 13, 12, kind)
    vg = GridWorld(OccupancyMap(g, 1.0)).visibility_graph()
    starts, goals = points(rng, g, 60), points(rng, g, 60)
    full = ps.pair_shortest_paths(*_args(vg, starts, goals), 4, ps.HEAP_ROOM, math.inf)
    for ellipse in (1.0, 1.1, 1.5, 2.5):
        assert np.array_equal(ps.pair_shortest_paths(*_args(vg, starts, goals), 4, ps.HEAP_ROOM, ellipse), full)
    assert np.isfinite(full).sum() > 20


def test_short_scans_list_what_full_ones_list_within_each_cone():
    """`scan_within`: every corner that the full scan lists within a cone's reach is listed by the
    short one (which may list more), each at most once; from n0 on, after what was there."""
    from topoeval.metrics import _visibility as v

    rng = np.random.default_rng(5)
    g = grid(rng, 30, 28, "speckle")
    vg = GridWorld(OccupancyMap(g, 1.0)).visibility_graph()
    n = len(vg.corners)
    for p in points(rng, g, 20):
        out, sure = np.empty(n + 3, np.int64), np.empty(n + 3, np.bool_)
        m = v.scan_within(vg.idx, p[0], p[1], np.zeros(n, np.int64), 1, out, sure, *([math.inf] * 4), 0)
        full = dict(zip(out[:m].tolist(), sure[:m].tolist()))
        reach = rng.uniform(0, 12, 4)  # +x, -x, +y, -y
        out[:3] = -7
        k = v.scan_within(vg.idx, p[0], p[1], np.zeros(n, np.int64), 1, out, sure, *reach, 3)
        assert out[:3].tolist() == [-7] * 3
        short = out[3:k].tolist()
        assert len(set(short)) == len(short) and set(short) <= set(full)
        assert all(sure[3 + i] == full[c] for i, c in enumerate(short))
        for c in full:
            dx, dy = vg.corners[c] - p
            r = reach[0] if dx >= abs(dy) else reach[1] if -dx >= abs(dy) else reach[2] if dy > 0 else reach[3]
            if max(abs(dx), abs(dy)) <= r - 1e-9 and not (abs(dx) == abs(dy)):
                assert c in short, (p, c, dx, dy, reach)
