"""The visibility scans' shortcuts: jumps over free strips (a summed-area table of the blocked
cells), and the pair searches' heap that holds each corner once. Open rooms with sparse speckle,
where the scans jump, against the all-pairs graph and the slow reference."""

import numpy as np
import pytest

import reference as ref
from topoeval.maps import OccupancyMap
from topoeval.metrics import _kernels as k
from topoeval.metrics import _pair_search as ps
from topoeval.metrics import _visibility as v
from topoeval.metrics.world import GridWorld
from visibility_edges import all_pair_edges, scan_edges


def open_room(h, w, seed, speckle=0.01):
    """A walled room with a few blocked cells inside: long free stretches for the scans to jump."""
    rng = np.random.default_rng(seed)
    g = np.zeros((h, w), np.uint8)
    g[0, :] = g[-1, :] = g[:, 0] = g[:, -1] = 1
    g[rng.random((h, w)) < speckle] = 1
    g[h // 2, 3: w // 2] = 1  # a wall part-way across
    return g


def test_free_box_counts_blocked_cells_in_both_orientations():
    g = np.zeros((3, 4), np.uint8)
    g[1, 2] = 1  # row 1, column 2
    sat = v.scan_index(g, v.convex_corners(g)[0])[12]
    # cones 0 and 1 run along the columns (across = rows), cones 2 and 3 along the rows
    assert v._free_box(sat, 0, 0, 2, 0, 1)  # rows 0-2 of columns 0-1
    assert not v._free_box(sat, 0, 1, 1, 2, 3)  # row 1 of columns 2-3
    assert v._free_box(sat, 0, 0, 0, 0, 3)  # row 0
    assert not v._free_box(sat, 2, 2, 2, 1, 1)  # column 2 of row 1
    assert v._free_box(sat, 2, 0, 3, 2, 2)  # row 2


@pytest.mark.parametrize("seed", range(4))
def test_scans_with_jumps_give_the_all_pairs_graph(seed):
    rng = np.random.default_rng(seed)
    h, w = rng.integers(30, 60, 2)
    world = GridWorld(OccupancyMap(open_room(h, w, seed), 1.0))
    assert scan_edges(world) == all_pair_edges(world)


@pytest.mark.parametrize("seed", range(3))
def test_scans_from_anywhere_in_open_rooms_list_every_visible_corner(seed):
    g = open_room(40, 50, seed, speckle=0.005)
    world = GridWorld(OccupancyMap(g, 1.0))
    vg = world.visibility_graph()
    rng = np.random.default_rng(seed)
    free = np.argwhere(g == 0)
    pts = [(c + 0.5, r + 0.5) for r, c in free[rng.choice(len(free), 8, replace=False)]]
    pts += [(float(x), float(y)) for x, y in vg.corners[rng.choice(len(vg.corners), 8, replace=False)]]
    for i, (px, py) in enumerate(pts):
        listed, sure = v.scan_candidates(vg.idx, px, py, -1, np.zeros(len(vg.corners), np.int64), 1)
        visible = {j for j, (cx, cy) in enumerate(vg.corners)
                   if (cx, cy) != (px, py) and not k.segment_blocked(g, px, py, cx, cy)}
        assert visible <= set(listed.tolist())
        for j, s in zip(listed, sure):
            if s:  # "sure": visible exactly when the segment's last cell-long piece is free
                d = vg.corners[j] - (px, py)
                a = np.array([px, py]) + (1 - 1 / max(abs(d))) * d
                assert (j in visible) == (not k.segment_blocked(g, *a, *vg.corners[j]))


@pytest.mark.parametrize("seed", range(3))
def test_lengths_in_open_rooms_match_polyanya(seed):
    """Polyanya (`_polyanya`, checked against the slow reference in its own tests) uses no scan."""
    from topoeval.metrics._polyanya import Polyanya

    g = open_room(40, 50, seed, speckle=0.01)
    world = GridWorld(OccupancyMap(g, 1.0))
    rng = np.random.default_rng(seed)
    free = np.argwhere(g == 0)
    pick = free[rng.choice(len(free), (40, 2))]
    starts, goals = pick[:, 0, ::-1] + rng.random((40, 2)), pick[:, 1, ::-1] + 0.5
    got = world.shortest_path_lengths(starts, goals)
    want = Polyanya(world.blocked).lengths(starts, goals)
    assert np.array_equal(np.isinf(got), np.isinf(want))
    fin = np.isfinite(want)
    assert np.abs(got[fin] - want[fin]).max() < 1e-9


def test_lengths_in_a_small_open_room_match_the_reference():
    g = open_room(8, 10, 0, speckle=0.04)
    world = GridWorld(OccupancyMap(g, 1.0))
    starts, goals = np.array([[1.5, 1.5], [8.5, 6.5]]), np.array([[8.5, 6.5], [2.25, 5.75]])
    for s, t, d in zip(starts, goals, world.shortest_path_lengths(starts, goals)):
        assert d == pytest.approx(ref.shortest_path(g, tuple(s), tuple(t)), abs=1e-9)


def test_the_search_heap_holds_each_item_once_and_lowers_keys():
    n = 6
    hk, hv, pos = np.empty(n), np.empty(n, np.int64), np.full(n, -1, np.int64)
    size = 0
    for key, val in [(5.0, 0), (3.0, 1), (4.0, 2), (9.0, 3), (1.0, 4)]:
        size = ps._heap_set(hk, hv, pos, size, key, val)
    size = ps._heap_set(hk, hv, pos, size, 2.0, 3)  # item 3 again, with a lower key: moved, not added
    assert size == 5
    out = []
    while size:
        key, val, size = ps._heap_take(hk, hv, pos, size)
        out.append((key, val))
    assert out == [(1.0, 4), (2.0, 3), (3.0, 1), (4.0, 2), (5.0, 0)]
    assert (pos == -1).all()
