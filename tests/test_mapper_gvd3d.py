"""gvd3d's compiled kernels against plain definitions on small random inputs.

The kernels replace sorting and array passes of the same computations, so the results must be equal,
not close: which ray each end voxel keeps, which bins are linked, which voxels are on the GVD, which
of several equally near obstacles the feature transform returns.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy import ndimage as ndi

from topoeval.mappers._edt import feature_transform
from topoeval.mappers._voxels import GrowingVoxels, _first_per_voxel, _integrate3
from topoeval.mappers.gvd3d import _FORWARD, _OFFS, _bin_links, _best_per_bin, _gvd, _gvd_voxels, _to_world


def first_per_voxel(lin, hit):
    """Per distinct code: the first index with a return, else the first index."""
    keep = {}
    for k in range(len(lin)):
        c = int(lin[k])
        if c not in keep or (hit[k] and not hit[keep[c]]):
            keep[c] = k
    return sorted(keep.values())


@pytest.mark.parametrize("seed", range(5))
def test_one_ray_per_end_voxel(seed):
    rng = np.random.default_rng(seed)
    stamp = np.zeros(41, np.int32)
    for frame in range(1, 4):  # the same stamps serve frame after frame
        lin = rng.integers(-1, 40, 60)
        hit = rng.random(60) < 0.6
        got = np.flatnonzero(_first_per_voxel(lin, hit, stamp, np.int32(frame)))
        assert got.tolist() == first_per_voxel(lin, hit)


def test_one_ray_per_end_voxel_by_hand():
    lin = np.array([3, 3, 5, 3, 5, -1])
    hit = np.array([False, True, False, True, False, False])
    keep = _first_per_voxel(lin, hit, np.zeros(10, np.int32), np.int32(1))
    assert np.flatnonzero(keep).tolist() == [1, 2, 5]  # the first return of 3, the first free end of 5 and of -1


def integrate_by_sorting(vox: GrowingVoxels, origin, ends, hit):
    """GrowingVoxels.integrate with its end voxels chosen by a stable sort, as a reference."""
    ends = np.asarray(ends, np.float64).reshape(-1, 3)
    allp = np.vstack([ends[:, :2], np.asarray(origin, np.float64)[None, :2]])
    cells = np.floor(allp / vox.voxel).astype(np.int64)[:, ::-1]
    vox._fit(cells.min(axis=0) - 1, cells.max(axis=0) + 1)
    v = vox.to_voxels(ends)
    key = np.floor(v).astype(np.int64)
    lin = (key[:, 1] * vox.shape[1] + key[:, 0]) * (vox.nz + 2) + np.clip(key[:, 2], -1, vox.nz)
    order = np.lexsort((~hit, lin))
    ls = lin[order]
    lead = np.ones(len(ls), bool)
    lead[1:] = ls[1:] != ls[:-1]
    sel = order[lead]
    vox.frames += 1
    _integrate3(vox.logodds, vox.mark, vox.frame_tag(), vox.to_voxels(np.asarray(origin)[None])[0],
                np.ascontiguousarray(v[sel]), np.ascontiguousarray(hit[sel]), vox.l_hit, vox.l_miss, vox.l_min,
                vox.l_max)


@pytest.mark.parametrize("seed", range(3))
def test_integrate_matches_the_sorted_reference(seed):
    rng = np.random.default_rng(seed)
    a, b = GrowingVoxels(0.1, -0.2, 2.0, chunk_m=1.0), GrowingVoxels(0.1, -0.2, 2.0, chunk_m=1.0)
    for step in range(6):  # the robot walks, so the map grows between frames
        origin = np.array([0.4 * step, 0.1 * step, 0.8])
        # points snapped to a 5 cm lattice, so that several share an end voxel
        ends = origin + np.round(rng.uniform(-2.0, 2.0, (300, 3)) * 20) / 20
        hit = rng.random(300) < 0.7
        a.integrate(origin, ends, hit)
        integrate_by_sorting(b, origin, ends, hit)
        assert np.array_equal(a.offset, b.offset)
        assert np.array_equal(a.logodds, b.logodds)


def test_frame_tags_repeat_after_255_frames():
    """Frames tag the voxels they update with a byte, so tags come back: the log-odds stay those of
    frames told apart forever (an int32 frame number per voxel)."""
    rng = np.random.default_rng(0)
    vox = GrowingVoxels(0.1, -0.2, 1.2, chunk_m=1.0)
    origin = np.array([0.05, 0.05, 0.55])
    corners = np.array([[-0.95, -0.95, 0.05], [1.05, 1.05, 1.05]])
    vox.integrate(origin, corners, np.array([True, False]))  # the map's extent, fixed from here on
    shape = vox.shape
    ref, mark = vox.logodds.copy(), np.full(shape, -1, np.int32)
    cells = np.array([(a, b, c) for a in range(-9, 11) for b in range(-9, 11) for c in range(0, 11)])
    for frame in range(2, 700):
        pick = cells[rng.choice(len(cells), 40, replace=False)]  # 40 different end voxels
        ends = (pick + 0.5) * 0.1 + [0, 0, -0.2]
        hit = rng.random(40) < 0.5
        vox.integrate(origin, ends, hit)
        _integrate3(ref, mark, np.int32(frame), vox.to_voxels(origin[None])[0], vox.to_voxels(ends), hit,
                    vox.l_hit, vox.l_miss, vox.l_min, vox.l_max)
    assert vox.shape == shape and vox.frames == 699
    assert np.array_equal(vox.logodds, ref)


def bin_links(gvd, code, inner):
    """Unordered code pairs of 26-adjacent GVD voxels in different bins, one of the two inner."""
    idx = {tuple(v): n for n, v in enumerate(np.argwhere(gvd))}
    out = set()
    for (p, n), (q, m) in itertools.combinations(idx.items(), 2):
        if max(abs(np.subtract(p, q))) == 1 and code[n] != code[m] and (inner[n] or inner[m]):
            out.add((min(code[n], code[m]), max(code[n], code[m])))
    return out


@pytest.mark.parametrize("seed", range(5))
def test_bin_links_match_brute_force(seed):
    rng = np.random.default_rng(seed)
    gvd = rng.random((7, 6, 5)) < 0.3
    gi, gj, gk = np.nonzero(gvd)
    code = (gi // 3) * 4 + (gj // 3) * 2 + gk // 3  # bins of 3x3x3 voxels: codes 0-11
    inner = rng.random(len(gi)) < 0.5
    got = _bin_links(np.array(gvd.shape, np.int64), gi, gj, gk, code, inner, 12, _FORWARD)
    assert {(int(c) // 12, int(c) % 12) for c in got} == bin_links(gvd, code, inner)


def gvd_from_distances(free, dist, fi, fj, fk, dmin, dmax, cos_thr, min_basis):
    """The GVD test written out, with the clearance taken from SciPy's distance transform."""
    out = np.zeros(free.shape, bool)
    for i, j, k in np.argwhere(free):
        d = np.float32(dist[i, j, k])
        if d < dmin or d > dmax:
            continue
        dirs = []
        for o in [(0, 0, 0), *_OFFS.tolist()]:
            a, b, c = i + o[0], j + o[1], k + o[2]
            if not (0 <= a < free.shape[0] and 0 <= b < free.shape[1] and 0 <= c < free.shape[2]):
                continue
            w = np.array([fi[a, b, c] - i, fj[a, b, c] - j, fk[a, b, c] - k], float)
            if not w.any():
                continue
            w /= np.linalg.norm(w)
            if all(u @ w < cos_thr for u in dirs):
                dirs.append(w)
            if len(dirs) >= min_basis:
                break
        out[i, j, k] = len(dirs) >= min_basis
    return out


@pytest.mark.parametrize("seed", range(4))
def test_gvd_matches_the_definition(seed):
    rng = np.random.default_rng(seed)
    occ = rng.random((9, 8, 6)) < 0.12
    free = ~occ & (rng.random(occ.shape) < 0.9)
    dist, (fi, fj, fk) = ndi.distance_transform_edt(~occ, return_indices=True)
    ft = ndi.distance_transform_edt(~occ, return_distances=False, return_indices=True)
    want = gvd_from_distances(free, dist, fi, fj, fk, 1.0, 2.5, 0.5, 2)
    got = _gvd(free, ft[0], ft[1], ft[2], 1.0, 2.5, 0.5, 2, _OFFS, (0, 8), (0, 7))
    assert want.any() and np.array_equal(got, want)
    # a box of rows and columns: the same voxels there, none elsewhere
    box = _gvd(free, ft[0], ft[1], ft[2], 1.0, 2.5, 0.5, 2, _OFFS, (2, 5), (-1, 3))
    inside = np.zeros(free.shape, bool)
    inside[2:6, 0:4] = True
    assert np.array_equal(box, want & inside)


def scipy_features(occ):
    return ndi.distance_transform_edt(~occ, return_distances=False, return_indices=True)


def test_feature_transform_by_hand():
    occ = np.zeros((1, 5, 1), bool)
    occ[0, 0, 0] = occ[0, 4, 0] = True
    assert feature_transform(occ)[1].ravel().tolist() == [0, 0, 0, 4, 4]  # a tie goes to the earlier
    # (0, 2) and (2, 0) are equally near the other corners and the centre: columns first, so the
    # nearest in each column, then along the rows the earlier column's, (2, 0)
    occ = np.zeros((3, 3, 1), bool)
    occ[0, 2, 0] = occ[2, 0, 0] = True
    fi, fj, fk = feature_transform(occ)
    assert fi[..., 0].tolist() == [[2, 0, 0], [2, 2, 0], [2, 2, 2]]
    assert fj[..., 0].tolist() == [[0, 2, 2], [0, 0, 2], [0, 0, 0]]
    assert not fk.any()
    assert all((f == -1).all() for f in feature_transform(np.zeros((2, 3, 4), bool)))


@pytest.mark.parametrize("seed", range(6))
def test_feature_transform_equals_scipy(seed):
    """Index for index, ties included: random grids of every density, and lattices (many ties)."""
    rng = np.random.default_rng(seed)
    for _ in range(40):
        shape = tuple(int(n) for n in rng.integers(1, 16, 3))
        occ = rng.random(shape) < rng.choice([0.002, 0.02, 0.1, 0.4, 0.9])
        if occ.any():
            assert all(np.array_equal(a, b) for a, b in zip(feature_transform(occ), scipy_features(occ)))
    for _ in range(10):
        occ = np.zeros(tuple(int(n) for n in rng.integers(6, 24, 3)), bool)
        occ[rng.integers(0, 3)::rng.integers(2, 7), rng.integers(0, 3)::rng.integers(2, 7), ::rng.integers(2, 7)] = True
        assert all(np.array_equal(a, b) for a, b in zip(feature_transform(occ), scipy_features(occ)))


def test_feature_transform_on_a_window_of_walls():
    """A room-like window as gvd3d sees it: walls, floor, furniture, unobserved gaps."""
    occ = np.zeros((40, 36, 20), bool)
    occ[:, :, 0] = occ[0] = occ[-1] = occ[:, 0] = occ[:, -1] = True
    occ[:, 18, :15] = True
    occ[20:24, 18, :10] = False  # a door
    occ[5:12, 4:10, 6:8] = True  # a table top
    occ[np.random.default_rng(1).random(occ.shape) < 0.3] = False  # holes where nothing was seen
    assert all(np.array_equal(a, b) for a, b in zip(feature_transform(occ), scipy_features(occ)))


@pytest.mark.parametrize("seed", range(3))
def test_to_world_is_the_array_expression(seed):
    """Bit for bit: the same operations in the same order as the array version it replaces."""
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-9, 9, (500, 3))
    pts[:50, 2] = 3.5  # on the height limit: left out
    pts[50:60, :2] = [8.0, 0.0]  # on the range limit: kept
    pts[60, 0] = np.nan
    r = np.hypot(pts[:, 0], pts[:, 1])
    x, y, zf, yaw = rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-1, 1), rng.uniform(-4, 4)
    c, s = np.cos(yaw), np.sin(yaw)
    world, lo, hi, first = _to_world(pts, r, 8.0, 3.5, x, y, zf, c, s)
    kept = pts[(r <= 8.0) & (pts[:, 2] < 3.5)]
    want = np.column_stack([x + c * kept[:, 0] - s * kept[:, 1], y + s * kept[:, 0] + c * kept[:, 1], zf + kept[:, 2]])
    assert np.array_equal(world, want) and len(world) < 450
    assert (lo, hi, first) == (kept[:, 2].min(), kept[:, 2].max(), kept[0, 2])
    assert all(np.isnan(v) for v in _to_world(pts, r, -1.0, 3.5, x, y, zf, c, s)[1:])


@pytest.mark.parametrize("seed", range(4))
def test_best_per_bin_is_the_sorted_choice(seed):
    """Per inner bin, in bin order, the largest clearance, the first of equals: what a stable sort picks."""
    rng = np.random.default_rng(seed)
    code = rng.integers(0, 30, 400)
    inner = rng.random(400) < 0.7
    clear = rng.integers(0, 5, 400) * 0.1  # many equal clearances
    sel = np.flatnonzero(inner)
    order = np.lexsort((-clear[sel], code[sel]))
    lead = np.ones(len(sel), bool)
    lead[1:] = code[sel][order][1:] != code[sel][order][:-1]
    assert _best_per_bin(code, inner, clear, 30).tolist() == sel[order[lead]].tolist()


def test_gvd_voxels_and_their_clearance():
    rng = np.random.default_rng(0)
    gvd = rng.random((6, 5, 4)) < 0.3
    fi, fj, fk = (rng.integers(-3, 9, gvd.shape).astype(np.int32) for _ in range(3))
    gi, gj, gk, clear = _gvd_voxels(gvd, fi, fj, fk, 0.1)
    want = np.nonzero(gvd)
    assert all(np.array_equal(a, b) for a, b in zip((gi, gj, gk), want))
    d2 = (fi[want] - want[0]) ** 2 + (fj[want] - want[1]) ** 2 + (fk[want] - want[2]) ** 2
    assert np.array_equal(clear, np.sqrt(d2.astype(np.float64)) * 0.1)


def test_feature_transform_of_a_block():
    """Rows and columns of a block: SciPy's indices there (nearest voxels sought everywhere), -1 elsewhere."""
    rng = np.random.default_rng(5)
    occ = rng.random((14, 12, 7)) < 0.05
    want = scipy_features(occ)
    got = feature_transform(occ, (3, 9), (-2, 4))
    block = np.zeros(occ.shape, bool)
    block[3:10, 0:5] = True
    for a, b in zip(got, want):
        assert np.array_equal(a[block], b[block]) and (a[~block] == -1).all()
    assert all((f == -1).all() for f in feature_transform(occ, (5, 4), None))
