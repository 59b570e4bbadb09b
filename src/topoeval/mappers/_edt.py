"""The exact Euclidean feature transform of a 3D grid, equal to SciPy's, index for index.

`feature_transform(occ)` returns, for every voxel, the index of its nearest occupied voxel, as
`scipy.ndimage.distance_transform_edt(~occ, return_distances=False, return_indices=True)` does.
Where several occupied voxels are equally near, which one is returned matters (gvd3d reads the
directions to neighbours' nearest obstacles), so this is the same algorithm (Maurer, Qi and
Raghavan, IEEE PAMI 25, 2003) with the same passes and the same tie rules: lines along axis 0,
then axis 1, then axis 2; a parabola of the lower envelope is dropped only when strictly hidden;
a voxel keeps the earlier of two equally near sites. Integer arithmetic (SciPy's doubles hold
these small integers exactly) gives the same comparisons. Compiled, without SciPy's generic
iterators and per-line copies: about 3 times faster on gvd3d's windows.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True, inline="always")
def _envelope(h, n, g, pick):  # pragma: no cover - compiled
    """pick[x]: the site nearest x on a line; sites are the x with h[x] >= 0 (squared distance off
    the line). False when the line has no site (pick is then untouched)."""
    last = -1
    for w in range(n):
        hw = h[w]
        if hw < 0:
            continue
        while last >= 1:
            v = g[last]
            u = g[last - 1]
            a = v - u
            b = w - v
            c = a + b
            if c * h[v] - b * h[u] - a * hw - a * b * c <= 0:
                break
            last -= 1
        last += 1
        g[last] = w
    if last < 0:
        return False
    q = 0
    for x in range(n):
        s = g[q]
        d1 = (s - x) * (s - x) + h[s]
        while q < last:
            s2 = g[q + 1]
            d2 = (s2 - x) * (s2 - x) + h[s2]
            if d1 <= d2:
                break
            d1 = d2
            q += 1
        pick[x] = g[q]
    return True


@numba.njit(cache=True, nogil=True)
def _feature_transform(occ, fi, fj, fk, r0, r1, c0, c1):  # pragma: no cover - compiled
    """The transform of rows r0..r1 and columns c0..c1 (inclusive); lines are independent, so
    the lines along axes 1 and 2 outside them are skipped (those along axis 0 are all needed)."""
    ny, nx, nz = occ.shape
    m = max(ny, nx, nz)
    h = np.empty(m, np.int64)
    g = np.empty(m, np.int64)
    pick = np.empty(m, np.int64)
    ti = np.empty(m, np.int32)
    tj = np.empty(m, np.int32)
    # axis 0: the nearest occupied voxel of each column, the earlier one of two equally near (what
    # the envelope gives when every site is on the line); -1 marks a column without one. Swept
    # plane by plane, forward for the last one at or before, backward for the first one at or after.
    last = np.full((nx, nz), -1, np.int32)
    for x in range(ny):
        for j in range(nx):
            for k in range(nz):
                if occ[x, j, k]:
                    last[j, k] = x
                fi[x, j, k] = last[j, k]
    last[:, :] = -1
    for x in range(ny - 1, -1, -1):
        for j in range(nx):
            for k in range(nz):
                if occ[x, j, k]:
                    last[j, k] = x
                b = fi[x, j, k]
                a = last[j, k]
                if a >= 0 and (b < 0 or a - x < x - b):
                    fi[x, j, k] = a
    # axis 1: sites are the voxels with a feature, at the squared distance to it
    for i in range(r0, r1 + 1):
        for k in range(nz):
            for x in range(nx):
                f = fi[i, x, k]
                h[x] = (f - i) * (f - i) if f >= 0 else -1
                ti[x] = f
            if _envelope(h, nx, g, pick):
                for x in range(nx):
                    p = pick[x]
                    fi[i, x, k] = ti[p]
                    fj[i, x, k] = p
    # axis 2
    for i in range(r0, r1 + 1):
        for j in range(c0, c1 + 1):
            for x in range(nz):
                f = fi[i, j, x]
                e = fj[i, j, x]
                h[x] = (f - i) * (f - i) + (e - j) * (e - j) if f >= 0 else -1
                ti[x] = f
                tj[x] = e
            if _envelope(h, nz, g, pick):
                for x in range(nz):
                    p = pick[x]
                    fi[i, j, x] = ti[p]
                    fj[i, j, x] = tj[p]
                    fk[i, j, x] = p


def feature_transform(occ: np.ndarray, rows: tuple[int, int] | None = None,
                      cols: tuple[int, int] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(fi, fj, fk) int32: the index of each voxel's nearest True voxel of the 3D array `occ`.

    Equal to SciPy's `distance_transform_edt(~occ, return_indices=True)` indices wherever `occ`
    has a True voxel; with none, every index is -1 (SciPy's result is then undefined). rows,
    cols: (first, last) along axes 0 and 1 (clipped to the array) to compute only that block,
    nearest voxels still sought in the whole array; every index outside the block is -1.
    """
    occ = np.ascontiguousarray(occ, bool)
    if occ.ndim != 3:
        raise ValueError(f"feature_transform needs a 3D array, got {occ.ndim}D")
    ny, nx, _ = occ.shape
    r0, r1 = (0, ny - 1) if rows is None else (max(int(rows[0]), 0), min(int(rows[1]), ny - 1))
    c0, c1 = (0, nx - 1) if cols is None else (max(int(cols[0]), 0), min(int(cols[1]), nx - 1))
    fi = np.empty(occ.shape, np.int32)
    fj = np.empty(occ.shape, np.int32)
    fk = np.empty(occ.shape, np.int32)
    if occ.any() and r0 <= r1 and c0 <= c1:
        _feature_transform(occ, fi, fj, fk, r0, r1, c0, c1)
        for f in (fi, fj, fk):
            f[:r0] = f[r1 + 1:] = -1
            f[:, :c0] = f[:, c1 + 1:] = -1
    else:
        fi[...] = fj[...] = fk[...] = -1
    return fi, fj, fk
