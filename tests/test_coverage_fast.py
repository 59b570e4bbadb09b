"""Coverage's visibility sweep (`_kernels.coverage_sweep`) against the plain rule: for every cell and
every viewpoint, the distance test and the exact segment test (docs/metrics.md, "Connectivity")."""

import math

import numpy as np
import pytest

import reference as ref
from topoeval.maps import OccupancyMap
from topoeval.metrics import _kernels as k
from topoeval.metrics.connectivity import coverage_mask, sweep_chunks
from topoeval.metrics.world import GridWorld
from worlds import jagged_walls


def plain(blocked, region, pts, radius):
    """Cell by cell, viewpoint by viewpoint: the rule coverage states, with the segment test it uses."""
    clear = k.clearance(blocked)
    r2 = radius * radius
    out = np.zeros(region.shape, bool)
    for r, c in zip(*np.nonzero(region)):
        cx, cy = c + 0.5, r + 0.5
        for px, py in pts:
            if (cx - px) ** 2 + (cy - py) ** 2 <= r2 and not k.segment_blocked_fast(blocked, clear, px, py, cx, cy):
                out[r, c] = True
                break
    return out


def sweep(blocked, region, pts, radius, chunks=1, order=None):
    pts = np.ascontiguousarray(pts, float).reshape(-1, 2)
    order = np.arange(len(pts), dtype=np.int64) if order is None else np.asarray(order, np.int64)
    ptr = np.linspace(0, len(pts), chunks + 1).round().astype(np.int64)
    return k.coverage_sweep(np.ascontiguousarray(blocked, np.uint8), k.clearance(blocked),
                            np.ascontiguousarray(region), pts, float(radius), order, ptr)[0]


def tiled(blocked, region, pts, radius):
    """The per-cell kernel: 16 x 16 tiles, each testing its candidate viewpoints nearest first."""
    pts = np.ascontiguousarray(pts, float)
    ptr, idx = k.tile_candidates(pts, *region.shape, 16, radius + 16 * 0.7072)
    return k.coverage_blocks(np.ascontiguousarray(blocked, np.uint8), k.clearance(blocked),
                             np.ascontiguousarray(region), pts, float(radius), 16, ptr, idx)


def jagged(h, w, seed, speckle):
    """A room with walls pushed in by 0-2 cells, speckle, and a jagged inner wall with a gap."""
    rng = np.random.default_rng(seed)
    g = jagged_walls(rng, h, w)
    wall = w // 2 + rng.integers(-1, 2, h)
    g[np.arange(h), wall] = 1
    g[h // 3: h // 3 + 2, :] = np.where(np.arange(w) == wall[h // 3], 0, g[h // 3: h // 3 + 2, :])
    g[rng.random((h, w)) < speckle] = 1
    return g


def viewpoints(g, rng, n):
    """Viewpoints of every awkward kind: cell centres, lattice points, on grid lines, a hair off a
    line, anywhere, in blocked cells, on the grid's edge and outside it."""
    h, w = g.shape
    out = []
    for i in range(n):
        x, y = rng.uniform(0, w), rng.uniform(0, h)
        kind = i % 8
        if kind == 0:
            x, y = math.floor(x) + 0.5, math.floor(y) + 0.5
        elif kind == 1:
            x, y = float(round(x)), float(round(y))
        elif kind == 2:
            x = float(round(x))
        elif kind == 3:
            y = round(y) + rng.choice([-1, 1]) * rng.choice([1e-12, 1e-7, 2e-5])
        elif kind == 4:
            x = rng.choice([0.0, float(w), -0.5, w + 0.5, 1e-6])
        out.append((x, y))
    return np.array(out)


@pytest.mark.parametrize("seed", range(6))
def test_sweep_is_the_plain_rule_on_noisy_grids(seed):
    rng = np.random.default_rng(seed)
    g = jagged(int(rng.integers(14, 26)), int(rng.integers(14, 26)), seed, speckle=[0.02, 0.08, 0.2][seed % 3])
    region = g == 0
    pts = viewpoints(g, rng, 16)
    for radius in (0.0, 1.0, math.sqrt(2.0), 3.5, 9.0, 40.0):
        want = plain(g, region, pts, radius)
        assert np.array_equal(sweep(g, region, pts, radius), want), radius
        assert np.array_equal(sweep(g, region, pts, radius, chunks=5, order=rng.permutation(len(pts))), want)


@pytest.mark.parametrize("seed", range(4))
def test_sweep_is_the_tiled_kernel_on_larger_grids(seed):
    """Bigger grids than the plain loop can afford: the per-cell kernel as the reference."""
    rng = np.random.default_rng(100 + seed)
    g = jagged(150, 180, seed, speckle=[0.003, 0.03][seed % 2])
    g[(rng.random(g.shape) < 0.5) & (np.roll(g, 1, 0) == 1)] = 1  # jagged fringes on the walls' sides
    region = g == 0
    pts = viewpoints(g, rng, 60)
    for radius in (6.0, 25.0, 250.0):
        assert np.array_equal(sweep(g, region, pts, radius, chunks=3), tiled(g, region, pts, radius))


def test_sweep_agrees_with_the_exact_reference():
    rng = np.random.default_rng(7)
    for seed in range(3):
        g = jagged(10, 11, seed, speckle=0.1)
        region = g == 0
        pts = viewpoints(g, rng, 5)
        got = sweep(g, region, pts, 4.0)
        assert got.sum() / region.sum() == ref.coverage(g, region, pts, 4.0)


def test_staircases_and_checkerboards():
    """Diagonal walls (pinches everywhere) and a checkerboard of blocked cells."""
    g = np.zeros((20, 20), np.uint8)
    for i in range(20):
        g[i, i] = 1
        g[i, (i + 7) % 20] = 1
    board = (np.add.outer(np.arange(12), np.arange(12)) % 2).astype(np.uint8)
    board[:, :3] = 0
    rng = np.random.default_rng(3)
    for grid in (g, board):
        pts = viewpoints(grid, rng, 24)
        for radius in (2.0, 30.0):
            assert np.array_equal(sweep(grid, grid == 0, pts, radius), plain(grid, grid == 0, pts, radius))


# --- hand-checked cases -----------------------------------------------------------------------------
def wall_grid():
    """5 x 5 cells, a wall in column 2 from row 0 to row 3 (row 4 open)."""
    g = np.zeros((5, 5), np.uint8)
    g[0:4, 2] = 1
    return g


def test_a_wall_hides_the_cells_behind_it():
    # from the centre of cell (0, 0) no segment reaches past the wall: the gap at row 4 is too high
    got = sweep(wall_grid(), wall_grid() == 0, [(0.5, 0.5)], 10.0)
    want = np.zeros((5, 5), bool)
    want[:, 0:2] = True
    assert np.array_equal(got, want)


def test_a_viewpoint_on_a_walls_face_sees_along_it():
    # (2.0, 0.5) lies on the side between a free cell and the wall: free, and it sees columns 0-1
    got = sweep(wall_grid(), wall_grid() == 0, [(2.0, 0.5)], 10.0)
    want = np.zeros((5, 5), bool)
    want[:, 0:2] = True
    assert np.array_equal(got, want)


def test_a_viewpoint_in_a_blocked_cell_or_between_two_sees_nothing():
    g = wall_grid()
    for p in [(2.5, 1.5), (2.5, 2.0), (5.5, 0.5), (math.nan, 1.0), (math.inf, 1.0)]:
        assert not sweep(g, g == 0, [p], 10.0).any(), p


def test_the_radius_is_inclusive():
    g = np.zeros((1, 8), np.uint8)
    got = sweep(g, g == 0, [(0.5, 0.5)], 3.0)
    assert np.flatnonzero(got[0]).tolist() == [0, 1, 2, 3]  # the centre of cell 3 lies exactly 3 away


def test_no_sight_through_a_diagonal_pinch_but_past_a_single_corner():
    g = np.zeros((3, 3), np.uint8)
    g[0, 0] = g[1, 1] = 1
    got = sweep(g, g == 0, [(1.5, 0.5)], 5.0)  # from cell (0, 1): cell (1, 0) lies beyond the pinch (1, 1)
    assert not got[1, 0] and got[0, 1] and got[0, 2]
    one = np.zeros((3, 3), np.uint8)
    one[1, 1] = 1
    got = sweep(one, one == 0, [(0.5, 1.5)], 5.0)  # to (1.5, 2.5): the segment touches the corner (1, 2)
    assert got[2, 1] and not got[1, 2]


def test_coverage_mask_uses_the_sweep_in_the_map_frame():
    rng = np.random.default_rng(5)
    g = jagged(40, 50, 1, speckle=0.05)
    world = GridWorld(OccupancyMap(g, 0.1, origin=(-1.0, 2.0)))
    region = world.raw_regions[0] > 0
    xy = rng.uniform((-1.0, 2.0), (4.0, 6.0), (30, 2))
    cells = world.to_cells(xy)
    assert np.array_equal(coverage_mask(world, xy, region, 1.5), plain(world.raw_blocked, region, cells, 15.0))


def test_chunks_follow_the_threads_and_memory():
    pts = np.array([[0.5, 0.5], [40.0, 1.0], [math.nan, 2.0], [1.0, 60.0]])
    order, ptr = sweep_chunks(pts, 2, 100)
    assert sorted(order.tolist()) == [0, 1, 2, 3] and ptr.tolist() == [0, 1, 2, 3, 4]
    assert sweep_chunks(pts, 8, 1 << 30)[1].tolist() == [0, 4]


# --- the other per-graph kernels: the same answers on one thread or many, in any chunks --------------
def test_segment_batches_on_one_thread_and_many():
    rng = np.random.default_rng(11)
    g = jagged(60, 70, 2, speckle=0.05)
    clear = k.clearance(g)
    a = rng.uniform(-1, 71, (3000, 2))
    b = np.where(rng.random((3000, 1)) < 0.5, a + rng.normal(0, 4, (3000, 2)), rng.uniform(0, 70, (3000, 2)))
    b[::7] = np.round(b[::7])  # lattice points
    one = k._segments_blocked_one(g, clear, a, b)
    assert np.array_equal(one, k._segments_blocked_all(g, clear, a, b))
    assert np.array_equal(one, k.segments_blocked(g, clear, a, b))
    assert one[:300].tolist() == [k.segment_blocked_fast(g, clear, *p, *q) for p, q in zip(a[:300], b[:300])]


def test_graph_paths_in_any_chunks_match_dijkstra():
    from scipy import sparse
    from scipy.sparse import csgraph

    rng = np.random.default_rng(12)
    n = 300
    xy = rng.uniform(0, 50, (n, 2))
    edges = np.array(sorted({tuple(sorted(e)) for e in rng.integers(0, n, (420, 2)) if e[0] != e[1]}))
    w = np.linalg.norm(xy[edges[:, 0]] - xy[edges[:, 1]], axis=1)
    rows = np.r_[edges[:, 0], edges[:, 1]]
    cols = np.r_[edges[:, 1], edges[:, 0]]
    order = np.argsort(rows, kind="stable")
    indptr = np.searchsorted(rows[order], np.arange(n + 1)).astype(np.int64)
    ids = np.r_[np.arange(len(edges)), np.arange(len(edges))][order].astype(np.int64)
    adj = sparse.csr_matrix((np.r_[w, w], (rows, cols)), shape=(n, n))
    comp = csgraph.connected_components(adj, directed=False)[1].astype(np.int64)
    assert comp.max() > 0  # several components: some pairs have no path
    blocked = rng.random(len(edges)) < 0.2
    us, vs = rng.integers(0, n, 400), rng.integers(0, n, 400)
    us[:5] = vs[:5]
    args = (indptr, cols[order].astype(np.int64), np.r_[w, w][order], ids, xy, blocked, us, vs, comp)
    base = k.graph_paths(*args, 1)
    for chunks in (3, 400):
        got = k.graph_paths(*args, chunks)
        assert np.array_equal(got[0], base[0]) and np.array_equal(got[1], base[1])
    want = csgraph.dijkstra(adj, directed=False, indices=us)[np.arange(len(us)), vs]
    assert np.allclose(base[0], want, rtol=1e-12, atol=0) and np.array_equal(np.isinf(base[0]), np.isinf(want))
    assert np.all(base[1][np.isinf(base[0])] == -1) and np.all(base[0][:5] == 0)
    assert np.all(blocked[base[1][base[1] >= 0]])


def test_coverage_mask_picks_the_cheaper_kernel_and_both_agree(monkeypatch):
    from topoeval.metrics import connectivity

    rng = np.random.default_rng(8)
    open_map = (rng.random((120, 120)) < 0.002).astype(np.uint8)
    walls = jagged(120, 120, 3, speckle=0.05)
    for grid, sweeps in ((open_map, False), (walls, True)):
        world = GridWorld(OccupancyMap(grid, 0.05))
        region = world.raw_regions[0] > 0
        xy = world.map.cell_centers(*np.argwhere(grid == 0)[rng.choice(int((grid == 0).sum()), 300)].T)
        order, _ = sweep_chunks(world.to_cells(xy), 1, grid.size)
        radius = 3.0 / 0.05
        assert connectivity.sweep_is_cheaper(world, region, world.to_cells(xy), radius, order) == sweeps
        masks = []
        for factor in (0.0, math.inf):  # per-cell tests, then sweeps
            monkeypatch.setattr(connectivity, "SWEEP_FACTOR", factor)
            masks.append(coverage_mask(world, xy, region, 3.0))
        assert np.array_equal(masks[0], masks[1]) and masks[0].any()
