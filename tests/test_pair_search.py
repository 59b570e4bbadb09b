"""The pair searches' cheaper inner loop: the edges packed one int32 each (far corner, `ext`), a heap
whose pops follow the plain binary heap's order exactly (ties included), and without landmarks no
bound cache. Hand cases, and lengths with and without landmarks against the slow reference."""

import math

import numpy as np
import pytest
from test_visibility_octants import Reference, grid, points

from topoeval.maps import OccupancyMap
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


class PlainHeap:
    """The binary heap with an index per item, as plainly written (the order the searches' heap keeps)."""

    def __init__(self, n):
        self.k, self.v, self.pos = [], [], [-1] * n

    def put(self, key, val):
        i = self.pos[val]
        if i < 0:
            i = len(self.k)
            self.k.append(key)
            self.v.append(val)
        while i > 0 and self.k[(i - 1) // 2] > key:
            p = (i - 1) // 2
            self.k[i], self.v[i] = self.k[p], self.v[p]
            self.pos[self.v[i]] = i
            i = p
        self.k[i], self.v[i], self.pos[val] = key, val, i

    def take(self):
        key, val = self.k[0], self.v[0]
        self.pos[val] = -1
        k, v = self.k.pop(), self.v.pop()
        if self.k:
            i, size = 0, len(self.k)
            while 2 * i + 1 < size:
                m = 2 * i + 1
                if m + 1 < size and self.k[m + 1] < self.k[m]:
                    m += 1
                if k <= self.k[m]:
                    break
                self.k[i], self.v[i] = self.k[m], self.v[m]
                self.pos[self.v[i]] = i
                i = m
            self.k[i], self.v[i], self.pos[v] = k, v, i
        return key, val


@pytest.mark.parametrize("seed", range(4))
def test_the_heap_pops_in_the_plain_heaps_order_with_many_equal_keys(seed):
    rng = np.random.default_rng(seed)
    n = 40
    hk, hv, pos = np.empty(n), np.empty(n, np.int64), np.full(n, -1, np.int64)
    plain, size, keys = PlainHeap(n), 0, {}
    for _ in range(600):
        if size and rng.random() < 0.4:
            got = ps._heap_take(hk, hv, pos, size)
            size = got[2]
            assert got[:2] == plain.take()
            keys.pop(got[1])
            continue
        val = int(rng.integers(n))
        key = float(rng.integers(0, 6))  # few keys: ties everywhere
        if val in keys and key >= keys[val]:
            continue  # the searches only lower a key
        keys[val] = key
        size = ps._heap_set(hk, hv, pos, size, key, val)
        plain.put(key, val)
        assert size == len(plain.k) and hk[:size].tolist() == plain.k and hv[:size].tolist() == plain.v
    assert [p for p in pos] == plain.pos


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
