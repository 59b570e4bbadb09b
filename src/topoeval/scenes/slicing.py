"""Ground-truth 2D maps of triangle meshes, by slicing the band an upright robot sweeps.

The robot occupies heights ``[floor_z + floor_clearance, floor_z + robot_height]`` (the obstacle
band). A cell of the map is

- OCCUPIED when any geometry lies in the band over any part of the cell (a surface crossing the band,
  a horizontal surface inside it: a 0.75 m table top blocks a 0.88 m robot over its whole footprint),
  or when the cell centre lies inside a closed solid that spans the band (the inside of a thick wall);
- FREE when it is not occupied and the nearest surface below the band at the cell centre is an
  upward-facing floor within `floor_tolerance` of `floor_z`;
- UNKNOWN otherwise (no floor: outside the building, a stairwell, a hole in a scan).

Surfaces are rasterised exactly (a triangle clipped to the band marks every cell whose open
interior it meets), so a wall at least one cell thick, or any surface at all, cannot leak. Solids are
told from their faces' orientation: looking down from the band's top, a downward-facing first surface
means the point is inside something. Everything runs in two Numba kernels over the triangles.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

from ..errors import InputError, TopoevalError
from ..maps import FREE, OCCUPIED, UNKNOWN, OccupancyMap

DEFAULT_ROBOT_HEIGHT = 0.88
DEFAULT_FLOOR_CLEARANCE = 0.05
DEFAULT_FLOOR_TOLERANCE = 0.1

_SNAP = 1e-4  # cell-unit coordinates this close to a grid line are put on it (0.05 m is not exact in binary, float32 files less so)
_SHIFT = 1e-3  # cells: a vertical face on a grid line is pushed into its solid, so it marks the inside cell


def mesh_arrays(mesh: Any) -> tuple[np.ndarray, np.ndarray]:
    """(V, 3) float vertices and (F, 3) int faces of a trimesh.Trimesh, a (vertices, faces) pair or anything with both."""
    if isinstance(mesh, tuple) and len(mesh) == 2:
        v, f = mesh
    else:
        v, f = getattr(mesh, "vertices", None), getattr(mesh, "faces", None)
    if v is None or f is None:
        raise InputError(f"expected a triangle mesh, got {type(mesh).__name__}")
    v = np.asarray(v, dtype=np.float64).reshape(-1, 3)
    f = np.asarray(f, dtype=np.int64).reshape(-1, 3)
    if len(f) == 0 or len(v) == 0:
        raise InputError("mesh has no triangles")
    if f.min() < 0 or f.max() >= len(v):
        raise InputError("mesh faces index missing vertices")
    if not np.all(np.isfinite(v)):
        raise InputError("mesh has NaN or infinite vertices")
    return v, f


def estimate_floor_z(mesh: Any, *, bin_m: float = 0.02, share: float = 0.5) -> float:
    """Height of the floor: the lowest level holding at least `share` of the largest level's upward-facing area.

    Levels are `bin_m`-high bins of near-horizontal upward-facing triangles weighted by area. Taking the
    lowest strong level rather than the strongest picks the floor over the tops of ceiling slabs and,
    in a multi-storey mesh, the ground floor (pass `floor_z` to slice another storey).
    """
    v, f = mesh_arrays(mesh)
    tri = v[f]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area2 = np.linalg.norm(n, axis=1)
    up = (area2 > 0) & (n[:, 2] > 0.95 * area2)
    if not np.any(up):
        raise InputError("mesh has no upward-facing horizontal surface to serve as a floor; pass floor_z")
    z = tri[up, :, 2].mean(axis=1)
    w = area2[up]
    idx = np.floor((z - z.min()) / bin_m).astype(np.int64)
    hist = np.bincount(idx, weights=w)
    level = int(np.argmax(hist >= share * hist.max()))
    sel = idx == level
    order = np.argsort(z[sel])
    cum = np.cumsum(w[sel][order])
    return float(z[sel][order][np.searchsorted(cum, cum[-1] / 2)])


@numba.njit(cache=True)
def _clip_z(src, n, c, s, dst):
    """Sutherland–Hodgman: keep the part of polygon src[:n] with s * (z - c) >= 0."""
    m = 0
    for i in range(n):
        a = src[i]
        b = src[(i + 1) % n]
        da = s * (a[2] - c)
        db = s * (b[2] - c)
        if da >= 0.0:
            dst[m] = a
            m += 1
        if (da >= 0.0) != (db >= 0.0):
            t = da / (da - db)
            dst[m] = a + t * (b - a)
            m += 1
    return m


@numba.njit(cache=True)
def _snap(x):
    r = np.floor(x + 0.5)
    return r if abs(x - r) < _SNAP else x


@numba.njit(cache=True)
def _raster_band(tri, shift, zlo, zhi, out):
    """Mark out[row, col] for every cell whose open interior meets a triangle clipped to zlo <= z <= zhi.

    tri: (F, 3, 3) vertices with x, y in cell units and z in metres; shift: (F, 2) per-triangle xy offset.
    """
    h, w = out.shape
    buf_a = np.empty((8, 3))
    buf_b = np.empty((8, 3))
    px = np.empty(8)
    py = np.empty(8)
    enx = np.empty(8)
    eny = np.empty(8)
    emin = np.empty(8)
    emax = np.empty(8)
    for k in range(tri.shape[0]):
        if min(tri[k, 0, 2], tri[k, 1, 2], tri[k, 2, 2]) > zhi or max(tri[k, 0, 2], tri[k, 1, 2], tri[k, 2, 2]) < zlo:
            continue
        for i in range(3):
            buf_a[i] = tri[k, i]
        n = _clip_z(buf_a, 3, zlo, 1.0, buf_b)
        if n == 0:
            continue
        n = _clip_z(buf_b, n, zhi, -1.0, buf_a)
        if n == 0:
            continue
        umin = 1e300
        umax = -1e300
        vmin = 1e300
        vmax = -1e300
        for i in range(n):
            px[i] = _snap(buf_a[i, 0]) + shift[k, 0]
            py[i] = _snap(buf_a[i, 1]) + shift[k, 1]
            umin = min(umin, px[i])
            umax = max(umax, px[i])
            vmin = min(vmin, py[i])
            vmax = max(vmax, py[i])
        # separating axes besides x and y: the normals of the polygon's edges
        ne = 0
        for i in range(n):
            j = (i + 1) % n
            ex = px[j] - px[i]
            ey = py[j] - py[i]
            if abs(ex) + abs(ey) < 1e-12:
                continue
            nx, ny = -ey, ex
            lo, hi = 1e300, -1e300
            for q in range(n):
                d = nx * px[q] + ny * py[q]
                lo = min(lo, d)
                hi = max(hi, d)
            enx[ne] = nx
            eny[ne] = ny
            emin[ne] = lo
            emax[ne] = hi
            ne += 1
        c0 = max(int(np.floor(umin)), 0)
        c1 = min(int(np.floor(umax)), w - 1)
        r0 = max(int(np.floor(vmin)), 0)
        r1 = min(int(np.floor(vmax)), h - 1)
        for r in range(r0, r1 + 1):
            if vmax <= r or vmin >= r + 1:
                continue
            for c in range(c0, c1 + 1):
                if out[r, c] or umax <= c or umin >= c + 1:
                    continue
                hit = True
                for e in range(ne):
                    half = 0.5 * (abs(enx[e]) + abs(eny[e]))
                    cp = enx[e] * (c + 0.5) + eny[e] * (r + 0.5)
                    if cp + half <= emin[e] or cp - half >= emax[e]:
                        hit = False
                        break
                if hit:
                    out[r, c] = True


@numba.njit(cache=True)
def _first_below(tri, probe, zbuf, facing):
    """Per cell centre, the highest surface at or below `probe`: its height and facing (+1 up, -1 down).

    On a tie a downward face wins: two solids touching (a wall standing on a floor slab) put the
    point inside the upper one.
    """
    h, w = zbuf.shape
    for k in range(tri.shape[0]):
        u0, v0, z0 = tri[k, 0, 0], tri[k, 0, 1], tri[k, 0, 2]
        u1, v1, z1 = tri[k, 1, 0], tri[k, 1, 1], tri[k, 1, 2]
        u2, v2, z2 = tri[k, 2, 0], tri[k, 2, 1], tri[k, 2, 2]
        if min(z0, z1, z2) > probe:
            continue
        area2 = (u1 - u0) * (v2 - v0) - (u2 - u0) * (v1 - v0)
        if abs(area2) < 1e-12:
            continue
        face = 1 if area2 > 0 else -1
        c0 = max(int(np.ceil(min(u0, u1, u2) - 0.5)), 0)
        c1 = min(int(np.floor(max(u0, u1, u2) - 0.5)), w - 1)
        r0 = max(int(np.ceil(min(v0, v1, v2) - 0.5)), 0)
        r1 = min(int(np.floor(max(v0, v1, v2) - 0.5)), h - 1)
        for r in range(r0, r1 + 1):
            pv = r + 0.5
            for c in range(c0, c1 + 1):
                pu = c + 0.5
                b0 = ((u1 - pu) * (v2 - pv) - (u2 - pu) * (v1 - pv)) / area2
                b1 = ((u2 - pu) * (v0 - pv) - (u0 - pu) * (v2 - pv)) / area2
                b2 = 1.0 - b0 - b1
                if b0 < -1e-9 or b1 < -1e-9 or b2 < -1e-9:
                    continue
                z = b0 * z0 + b1 * z1 + b2 * z2
                if z > probe + 1e-9:
                    continue
                if z > zbuf[r, c] + 1e-6:
                    zbuf[r, c] = z
                    facing[r, c] = face
                elif z >= zbuf[r, c] - 1e-6 and face < 0:
                    zbuf[r, c] = max(zbuf[r, c], z)
                    facing[r, c] = -1


def slice_mesh(
    mesh: Any,
    *,
    resolution: float = 0.05,
    floor_z: float | None = None,
    robot_height: float = DEFAULT_ROBOT_HEIGHT,
    floor_clearance: float = DEFAULT_FLOOR_CLEARANCE,
    floor_tolerance: float = DEFAULT_FLOOR_TOLERANCE,
    padding: float = 0.1,
    extent: tuple[float, float, float, float] | None = None,
    source: str = "",
) -> OccupancyMap:
    """The ground-truth occupancy map of a z-up triangle mesh (metres).

    mesh: trimesh.Trimesh, or a ((V, 3) vertices, (F, 3) faces) pair.
    resolution: metres per cell.
    floor_z: floor height; estimated from the mesh when None (`estimate_floor_z`).
    robot_height: top of the obstacle band above the floor, m (the paper's agent: 0.88 m).
    floor_clearance: bottom of the band above the floor, m, so that the floor and thin rugs are not obstacles.
    floor_tolerance: how far below `floor_z` an upward surface still counts as floor, m.
    padding: margin around the mesh's horizontal bounds, m. The grid's origin is snapped to a
        multiple of `resolution`, so walls on a resolution grid fall on cell boundaries.
    extent: (xmin, ymin, xmax, ymax) of the grid instead (no snapping, no padding).
    """
    if not (resolution > 0 and math.isfinite(resolution)):
        raise InputError(f"resolution must be positive, got {resolution}")
    if not robot_height > floor_clearance >= 0:
        raise InputError(f"need robot_height > floor_clearance >= 0, got {robot_height} and {floor_clearance}")
    v, f = mesh_arrays(mesh)
    if floor_z is None:
        floor_z = estimate_floor_z((v, f))
    if extent is None:
        pad = math.ceil(max(padding, 0.0) / resolution - 1e-9)
        x0 = (math.floor(v[:, 0].min() / resolution + _SNAP) - pad) * resolution
        y0 = (math.floor(v[:, 1].min() / resolution + _SNAP) - pad) * resolution
        x1 = (math.ceil(v[:, 0].max() / resolution - _SNAP) + pad) * resolution
        y1 = (math.ceil(v[:, 1].max() / resolution - _SNAP) + pad) * resolution
        x0, y0, x1, y1 = (round(e, 9) for e in (x0, y0, x1, y1))
    else:
        x0, y0, x1, y1 = (float(e) for e in extent)
    w = max(int(round((x1 - x0) / resolution)), 1)
    h = max(int(round((y1 - y0) / resolution)), 1)
    if w * h > 200_000_000:
        raise InputError(f"map of {w} x {h} cells is too large; use a coarser resolution")

    tri = v[f].copy()
    tri[:, :, 0] = (tri[:, :, 0] - x0) / resolution
    tri[:, :, 1] = (tri[:, :, 1] - y0) / resolution
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    nxy = normal[:, :2]
    norm = np.linalg.norm(nxy, axis=1)
    shift = np.zeros((len(tri), 2))
    vertical = norm > 1e-12
    shift[vertical] = -_SHIFT * nxy[vertical] / norm[vertical, None]

    zlo = floor_z + floor_clearance
    zhi = floor_z + robot_height
    band = np.zeros((h, w), dtype=np.bool_)
    _raster_band(tri, shift, zlo, zhi, band)
    zbuf = np.full((h, w), -np.inf)
    facing = np.zeros((h, w), dtype=np.int8)
    _first_below(tri, zhi, zbuf, facing)

    occupied = band | (facing < 0)
    floor = (facing > 0) & (zbuf >= floor_z - floor_tolerance)
    grid = np.full((h, w), UNKNOWN, dtype=np.uint8)
    grid[floor] = FREE
    grid[occupied] = OCCUPIED
    try:
        return OccupancyMap(grid, resolution, (x0, y0, 0.0), source=source)
    except TopoevalError as err:  # pragma: no cover - the grid is built valid
        raise InputError(str(err)) from None
