"""The octants a shortest path can bend in at a corner (`bend_octants`), and exact path lengths on
noisy grids (speckle, jagged walls, diagonal staircases and pinches, thin gaps) against the slow
reference, with starts and goals anywhere: cell centres, cell sides, lattice points, inside cells."""

import heapq
import math

import numpy as np
import pytest

import reference as ref
from topoeval.maps import OccupancyMap
from topoeval.metrics import _pair_search as ps
from topoeval.metrics import _visibility as v
from topoeval.metrics.world import GridWorld


def octants_at(g, point):
    corners, quad = v.convex_corners(g)
    narrow, wide = v.bend_octants(g, corners, quad)
    i = next(i for i, c in enumerate(corners) if tuple(c) == point)
    return int(quad[i]), int(narrow[i]), int(wide[i])


def test_a_lone_blocked_cell_keeps_both_octants_on_both_sides():
    g = np.zeros((5, 5), np.uint8)
    g[2, 2] = 1
    # corner (3, 3) wraps the cell at its south-west; its free sides run north-west and south-east:
    # west-high (bit 3), north-low (4), south-high (7), east-low (0)
    assert octants_at(g, (3.0, 3.0)) == (0, 0b10011001, 0b10011001)


def test_a_corner_on_a_straight_staircase_is_no_bend():
    rows, cols = np.indices((6, 6))
    g = (rows + cols <= 4).astype(np.uint8)  # a wall stepping down to the right
    # corner (3, 3) wraps cell (row 2, col 2) at its south-west; that cell's diagonal neighbours
    # along the wall, (row 3, col 1) and (row 1, col 3), shut the near octants of both sides, and
    # each far octant would pair only with the other side's near one
    quad, narrow, wide = octants_at(g, (3.0, 3.0))
    assert quad == 0 and narrow == 0 and wide == (1 << 4) | (1 << 0)


def test_a_side_closed_beyond_its_free_cell_keeps_only_what_pairs_with_the_other():
    g = np.zeros((4, 5), np.uint8)
    g[1, 1] = 1  # corner (2, 2) wraps it at its south-west
    g[2, 0] = 1  # the cell beyond the north-west free cell, westwards: the near octant there is shut
    quad, narrow, wide = octants_at(g, (2.0, 2.0))
    assert quad == 0
    assert wide == 0b10011001 & ~(1 << 3)  # west-high shut
    assert narrow == wide & ~(1 << 0)  # east-low would pair only with west-high


# --- exact lengths against the reference ------------------------------------------------------------
def grid(rng, h, w, kind):
    g = np.zeros((h, w), np.uint8)
    if kind == "speckle":
        g = (rng.random((h, w)) < rng.uniform(0.08, 0.4)).astype(np.uint8)
    elif kind == "jagged":
        for c in range(w):
            g[: rng.integers(0, 3), c] = 1
            g[h - rng.integers(0, 3):, c] = 1
        for r in range(h):
            g[r, : rng.integers(0, 3)] = 1
        g[rng.random((h, w)) < 0.06] = 1
    elif kind == "staircase":
        for _ in range(rng.integers(2, 5)):
            r, c, d = rng.integers(0, h), rng.integers(0, w), rng.choice([-1, 1])
            for k in range(rng.integers(3, 9)):
                if 0 <= r + k < h and 0 <= c + d * k < w:
                    g[r + k, c + d * k] = 1
                    if rng.random() < 0.4 and 0 <= c + d * (k + 1) < w:
                        g[r + k, c + d * (k + 1)] = 1
    else:  # walls with thin gaps
        g[rng.integers(1, h - 1), :] = 1
        g[:, rng.integers(1, w - 1)] = 1
        g[rng.random((h, w)) < 0.05] = 1
        free_row = np.flatnonzero(g.all(axis=1))
        for r in free_row:
            g[r, rng.integers(0, w, 2)] = 0
        for c in np.flatnonzero(g.all(axis=0)):
            g[rng.integers(0, h, 2), c] = 0
    return g


def points(rng, g, n):
    h, w = g.shape
    free = np.argwhere(g == 0)
    out = []
    for r, c in free[rng.integers(0, len(free), n)]:
        kind = rng.integers(4)
        if kind == 0:
            out.append((c + 0.5, r + 0.5))
        elif kind == 1:  # a lattice point with at most one blocked cell round it: free or a convex corner
            i, j = c + rng.integers(0, 2), r + rng.integers(0, 2)
            ok = 0 < i < w and 0 < j < h and g[j - 1:j + 1, i - 1:i + 1].sum() <= 1
            out.append((i, j) if ok else (c + 0.5, r + 0.5))
        elif kind == 2:
            out.append((c + rng.integers(0, 2), r + rng.random()) if rng.random() < 0.5 else (c + rng.random(), r + rng.integers(0, 2)))
        else:
            out.append((c + rng.random(), r + rng.random()))
    return np.array(out, float)


class Reference:
    """The reference's shortest paths with the lattice-to-lattice visibility computed once per grid."""

    def __init__(self, g):
        self.g = g
        h, w = g.shape
        self.lattice = [(i, j) for j in range(h + 1) for i in range(w + 1)]
        self.adj = {p: [] for p in self.lattice}
        for a in range(len(self.lattice)):
            for b in range(a + 1, len(self.lattice)):
                p, q = self.lattice[a], self.lattice[b]
                if not ref.segment_blocked(g, p, q):
                    self.adj[p].append(q)
                    self.adj[q].append(p)

    def length(self, s, t):
        s, t = tuple(s), tuple(t)
        if not ref.segment_blocked(self.g, s, t):
            return math.dist(s, t)
        to_t = {p for p in self.lattice if not ref.segment_blocked(self.g, p, t)}
        dist = {}
        heap = [(math.dist(s, p), p) for p in self.lattice if not ref.segment_blocked(self.g, s, p)]
        heapq.heapify(heap)
        best = math.inf
        while heap:
            d, p = heapq.heappop(heap)
            if d >= best:
                break
            if p in dist:
                continue
            dist[p] = d
            if p in to_t:
                best = min(best, d + math.dist(p, t))
            for q in self.adj[p]:
                if q not in dist:
                    heapq.heappush(heap, (d + math.dist(p, q), q))
        return best


@pytest.mark.parametrize("kind", ["speckle", "jagged", "staircase", "gaps"])
@pytest.mark.parametrize("seed", range(2))
def test_paths_anywhere_match_the_reference(kind, seed):
    rng = np.random.default_rng(seed)
    g = grid(rng, int(rng.integers(5, 8)), int(rng.integers(5, 8)), kind)
    if (g == 0).sum() < 2:
        pytest.skip("no free cells drawn")
    world = GridWorld(OccupancyMap(g, 1.0))
    starts, goals = points(rng, g, 12), points(rng, g, 12)
    got = world.shortest_path_lengths(starts, goals)
    r = Reference(g)
    for s, t, d in zip(starts, goals, got):
        want = r.length(s, t)
        assert (math.isinf(d) and math.isinf(want)) or abs(d - want) < 1e-9, (s, t, d, want)


def test_bends_off_the_graph_next_to_the_start_and_goal_are_needed():
    """Paths from inside a corner's cells that bend there in a wide-only octant: without the ways
    off the graph some come out longer (or unfound); with them every one is the reference's."""
    rng = np.random.default_rng(3)
    differ = 0
    for _ in range(12):
        if differ >= 2:
            break
        g = grid(rng, 7, 7, "jagged")
        world = GridWorld(OccupancyMap(g, 1.0))
        vg = world.visibility_graph()
        starts, goals = points(rng, g, 40), points(rng, g, 40)
        lm = ps.landmarks(*vg.csr, 4)
        full = vg.shortest_paths(lm, starts, goals)
        wide = vg.wide
        vg.wide = vg.narrow  # no way off the graph
        try:
            graph_only = vg.shortest_paths(lm, starts, goals)
        finally:
            vg.wide = wide
        assert np.all(graph_only >= full - 1e-9)
        worse = np.flatnonzero(graph_only > full + 1e-9)[:2]
        r = Reference(g) if len(worse) else None
        for k in worse:
            differ += 1
            assert abs(full[k] - r.length(starts[k], goals[k])) < 1e-9
    assert differ > 0


def test_graph_built_in_small_blocks_with_little_room_is_the_same(monkeypatch):
    g = grid(np.random.default_rng(4), 30, 30, "speckle")
    world = GridWorld(OccupancyMap(g, 1.0))
    whole = world.visibility_graph()
    monkeypatch.setattr(v, "NEIGHBOUR_ROOM", 2)
    monkeypatch.setattr(v, "CORNER_BLOCK", 37)
    small = v.VisibilityGraph(world.blocked, world.clear)
    rows = np.repeat(np.arange(len(whole.corners)), np.diff(whole.indptr))
    later = np.bincount(rows[whole.indices > rows], minlength=len(whole.corners))
    assert (later > 2).sum() > 20  # many corners overflow the room of 2
    for name in ("indptr", "indices", "weights"):
        assert np.array_equal(getattr(whole, name), getattr(small, name))


@pytest.mark.parametrize("kind", ["speckle", "jagged", "staircase"])
def test_pairs_sharing_scratch_or_threads_give_the_same_lengths(kind):
    """Many pairs through one chunk's scratch arrays (each pair resets what it touched), one pair
    per chunk, heaps too small at first, and 1 or 2 threads: the same lengths to the bit, and the
    reference's."""
    import numba

    rng = np.random.default_rng(11)
    g = grid(rng, 9, 9, kind)
    world = GridWorld(OccupancyMap(g, 1.0))
    vg = world.visibility_graph()
    lm = ps.landmarks(*vg.csr, 4)
    starts, goals = points(rng, g, 80), points(rng, g, 80)
    args = (vg.blocked, vg.clear, vg.idx, vg.corners, vg.quad, vg.narrow, vg.wide, vg.lattice, *vg.csr, vg.ext, vg.split,
            lm, starts, goals)
    shared = ps.pair_shortest_paths(*args, 1, ps.HEAP_ROOM)
    assert np.array_equal(ps.pair_shortest_paths(*args, len(starts), ps.HEAP_ROOM), shared)
    assert np.array_equal(ps.pair_shortest_paths(*args, 3, 1), shared)  # heaps that must grow, pairs rerun
    threads = numba.get_num_threads()
    try:
        for t in {1, min(2, numba.config.NUMBA_NUM_THREADS)}:
            numba.set_num_threads(t)
            assert np.array_equal(vg.shortest_paths(lm, starts, goals), shared)
    finally:
        numba.set_num_threads(threads)
    r = Reference(g)
    for k in range(0, len(starts), 8):
        want = r.length(starts[k], goals[k])
        assert (math.isinf(shared[k]) and math.isinf(want)) or abs(shared[k] - want) < 1e-9


def test_a_start_or_goal_outside_free_space_has_no_path():
    # row y, column x; the blocked cells (row 3, col 2) and (row 4, col 1) touch at the pinch (2, 4)
    g = np.array([[0, 0, 0], [1, 0, 0], [0, 0, 0], [0, 0, 1], [0, 1, 0]], np.uint8)
    world = GridWorld(OccupancyMap(g, 1.0))
    got = world.shortest_path_lengths(np.array([[1.5, 2.5]] * 5),
                                      np.array([[2.0, 4.0], [0.0, 0.0], [2.5, 3.5], [1.0, 1.5], [2.5, 4.5]]))
    # the pinch, the grid's outer corner, inside a blocked cell: no path; on a blocked cell's side
    # next to a free one: straight; the free cell (row 4, col 2): sealed by the pinches (2, 4) and
    # (3, 4) (beyond the grid counts as blocked), so no path either
    assert got[[0, 1, 2, 4]].tolist() == [np.inf] * 4
    assert got[3] == pytest.approx(math.hypot(0.5, 1.0), abs=1e-12)
    assert v.outside_free_space(g, np.array([[np.nan, 1.0], [1.5, 0.5], [0.0, 0.5], [1.0, 1.0 + 1e-12]])).tolist() \
        == [True, False, False, False]


@pytest.mark.parametrize("kind", ["speckle", "staircase"])
def test_ends_on_lattice_points_and_sides_match_the_reference(kind):
    """Goals on lattice points and sides, pinches, blocked sides and the grid's border among them."""
    rng = np.random.default_rng(5)
    g = grid(rng, 5, 5, kind)
    h, w = g.shape
    goals = np.array([(i, j) for j in range(h + 1) for i in range(w + 1)]
                     + [(i + 0.5, j) for j in range(h + 1) for i in range(w)]
                     + [(i, j + 0.5) for j in range(h) for i in range(w + 1)], float)
    goals = goals[rng.choice(len(goals), 24, replace=False)]
    outside = v.outside_free_space(g, goals)
    assert 0 < outside.sum() < len(goals)  # both kinds are drawn
    free = np.argwhere(g == 0)
    starts = np.repeat(free[rng.integers(0, len(free), 1)][:, ::-1] + 0.5, len(goals), axis=0)
    got = GridWorld(OccupancyMap(g, 1.0)).shortest_path_lengths(starts, goals)
    r = Reference(g)
    for s, t, d in zip(starts, goals, got):
        want = r.length(s, t)
        assert (math.isinf(d) and math.isinf(want)) or abs(d - want) < 1e-9, (s, t, d, want)
