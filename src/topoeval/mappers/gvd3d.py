"""`gvd3d`: places from the generalized Voronoi diagram of a 3D distance field, plus a room layer.

After N. Hughes, Y. Chang and L. Carlone, "Hydra: A Real-time Spatial Perception System for 3D
Scene Graph Construction and Optimization", RSS 2022 (its places layer), and the free-space graph
of H. Bavle et al., "S-Graphs+: Real-time Localization and Mapping leveraging Hierarchical
Representations", IEEE RA-L 2023 (same Voronoi idea). Points are fused into a voxel occupancy map
at the poses given; in an active window around the robot a Euclidean distance field (ESDF) to the
occupied voxels is computed, and free voxels whose neighbours' nearest obstacles lie in at least
`min_basis` clearly different directions form the generalized Voronoi diagram (GVD). The GVD is
sparsified into places, one per `place_spacing` cell (the voxel of largest clearance), kept at
whatever height they lie, and two places are linked when their GVD voxels touch. Places leaving
the window are kept as they were (archived). Because places sit midway between floor, ceiling,
walls and furniture, many float over tables and beds and their edges cross furniture footprints:
the problem height thresholding (docs/methodology.md, "Height thresholding") addresses.

Room layer: the free space of the map's robot-height band with obstacles inflated by
`room_inflation` falls apart into rooms (connected components); rooms touching through the
uninflated free space are linked, and where no place edge already joins two linked rooms, the
link adds an edge between their two nearest places, as the paper counted Hydra's room-layer
connections in its places graph.

What differs from the originals: no TSDF, mesh, objects or semantics; the ESDF is recomputed in
the window (an exact EDT, SciPy's to the index) instead of propagated incrementally; places come from binning GVD
voxels instead of Hydra's GVD graph extractor; rooms from 2D inflation instead of Hydra's
dilation of the places graph; no loop closure or pose-graph deformation (Hydra, S-graphs+ have
both), so the graph keeps the odometry's drift.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from scipy import ndimage as ndi

from ..graph import TopoGraph
from ._edt import feature_transform
from ._voxels import GrowingVoxels
from .base import Mapper, MapperFrame, check, param
from .registry import register_mapper


@dataclass(frozen=True)
class Gvd3dParams:
    voxel: float = param(0.1, "voxel size, m")
    max_height: float = param(3.5, "voxels span from 0.2 m below the floor to this height above it, m")
    max_range: float = param(8.0, "points farther than this are not used, m")
    sensor_height: float | None = param(None, "height of the sensor above the floor (rays start there); "
                                              "None: the height of a planar scan's points, else 0.88, m")
    update_every: int = param(10, "frames between updates of the ESDF and places in the active window (also after "
                                  "window_radius - window_margin of travel)")
    window_radius: float = param(5.0, "half-size of the active window around the robot, m")
    window_margin: float = param(1.5, "places are made only this far inside the window's border, m")
    min_clearance: float = param(0.3, "GVD voxels are at least this far from obstacles, m")
    max_clearance: float = param(2.5, "and at most this far (the distance field's reach), m")
    min_basis: int = param(2, "nearest-obstacle directions a GVD voxel needs (2: faces, 3: edges of the GVD)")
    basis_angle: float = param(60.0, "two nearest-obstacle directions differ when more than this apart, degrees")
    place_spacing: float = param(0.7, "one place per cube of this size, m")
    free_threshold: float = param(-0.2, "log-odds below which an observed voxel is free")
    rooms: bool = param(True, "build the room layer and add its connections")
    room_inflation: float = param(0.5, "obstacles are inflated by this much to split the free space into rooms, m")
    min_room_area: float = param(0.5, "cores of rooms (free space left after inflation) smaller than this are not rooms, m²")
    robot_height: float = param(0.88, "top of the band whose free space the room layer uses, m")
    floor_clearance: float = param(0.1, "bottom of that band, m")

    def __post_init__(self) -> None:
        for name in ("voxel", "max_height", "max_range", "window_radius", "min_clearance", "max_clearance",
                     "place_spacing", "room_inflation", "robot_height"):
            check(getattr(self, name) > 0, f"{name} must be positive, got {getattr(self, name)}")
        check(self.sensor_height is None or self.sensor_height >= 0, "sensor_height must be >= 0 or None")
        check(0 <= self.window_margin < self.window_radius, "window_margin must lie in [0, window_radius)")
        check(self.max_clearance > self.min_clearance, "max_clearance must exceed min_clearance")
        check(self.min_basis in (2, 3, 4), f"min_basis must be 2, 3 or 4, got {self.min_basis}")
        check(0 < self.basis_angle < 180, "basis_angle must lie in (0, 180)")
        check(self.update_every >= 1, f"update_every must be at least 1, got {self.update_every}")
        check(self.place_spacing >= self.voxel, "place_spacing must be at least one voxel")
        check(self.min_room_area >= 0 and self.floor_clearance >= 0, "min_room_area and floor_clearance must be >= 0")


_OFFS = np.array([(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1) if (a, b, c) != (0, 0, 0)],
                 np.int64)
_FORWARD = np.array([o for o in _OFFS.tolist() if tuple(o) > (0, 0, 0)], np.int64)


@numba.njit(cache=True, nogil=True)
def _gvd(free, fi, fj, fk, dmin, dmax, cos_thr, min_basis, offs, rows, cols):  # pragma: no cover - compiled
    """GVD voxels: free, clearance in [dmin, dmax] voxels, >= min_basis distinct nearest-obstacle directions.

    fi, fj, fk: the feature transform (index of each voxel's nearest obstacle); the clearance is the
    distance to it, compared in single precision. Only voxels of rows rows[0]..rows[1] and columns
    cols[0]..cols[1] (inclusive) are tested (their neighbours are read wherever they lie); the
    others are left out.
    """
    ny, nx, nz = free.shape
    out = np.zeros(free.shape, np.bool_)
    basis = np.empty((4, 3))
    # flat indices: a neighbour is a fixed step away, bounds checked only next to the border
    step = np.empty(offs.shape[0], np.int64)
    for o in range(offs.shape[0]):
        step[o] = (offs[o, 0] * nx + offs[o, 1]) * nz + offs[o, 2]
    Fi, Fj, Fk, Free, Out = fi.ravel(), fj.ravel(), fk.ravel(), free.ravel(), out.ravel()
    for i in range(max(rows[0], 0), min(rows[1] + 1, ny)):
        for j in range(max(cols[0], 0), min(cols[1] + 1, nx)):
            for k in range(nz):
                n = (i * nx + j) * nz + k
                if not Free[n]:
                    continue
                v0 = Fi[n] - i
                v1 = Fj[n] - j
                v2 = Fk[n] - k
                nrm = math.sqrt(float(v0 * v0 + v1 * v1 + v2 * v2))
                d = np.float32(nrm)
                if d < dmin or d > dmax:
                    continue
                basis[0, 0], basis[0, 1], basis[0, 2] = v0 / nrm, v1 / nrm, v2 / nrm
                count = 1
                border = i == 0 or j == 0 or k == 0 or i == ny - 1 or j == nx - 1 or k == nz - 1
                for o in range(offs.shape[0]):
                    if border:
                        a, b, c = i + offs[o, 0], j + offs[o, 1], k + offs[o, 2]
                        if a < 0 or b < 0 or c < 0 or a >= ny or b >= nx or c >= nz:
                            continue
                    q = n + step[o]
                    w0 = Fi[q] - i
                    w1 = Fj[q] - j
                    w2 = Fk[q] - k
                    m = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
                    if m == 0:
                        continue
                    w0, w1, w2 = w0 / m, w1 / m, w2 / m
                    new = True
                    for e in range(count):
                        if basis[e, 0] * w0 + basis[e, 1] * w1 + basis[e, 2] * w2 >= cos_thr:
                            new = False
                            break
                    if new:
                        basis[count, 0], basis[count, 1], basis[count, 2] = w0, w1, w2
                        count += 1
                        if count >= min_basis:
                            break
                if count >= min_basis:
                    Out[n] = True
    return out


@numba.njit(cache=True, nogil=True)
def _bin_links(shape, gi, gj, gk, code, inner, ncode, fwd):  # pragma: no cover - compiled
    """Codes a * ncode + b (a < b) of bins whose GVD voxels touch, at least one of the two an inner bin.

    Each code once where a table of all pairs is small (tens of GVD voxel pairs per bin pair),
    else repeated: the caller takes the unique codes either way.
    """
    ny, nx, nz = shape[0], shape[1], shape[2]
    lab = np.full((ny, nx, nz), -1, np.int64)
    for n in range(gi.shape[0]):
        lab[gi[n], gj[n], gk[n]] = n
    out = np.empty(gi.shape[0] * fwd.shape[0], np.int64)
    once = ncode * ncode <= 1 << 22
    seen = np.zeros(ncode * ncode if once else 0, np.bool_)
    m = 0
    for n in range(gi.shape[0]):
        for o in range(fwd.shape[0]):
            a, b, c = gi[n] + fwd[o, 0], gj[n] + fwd[o, 1], gk[n] + fwd[o, 2]
            if a < 0 or b < 0 or c < 0 or a >= ny or b >= nx or c >= nz:
                continue
            q = lab[a, b, c]
            if q < 0 or code[q] == code[n] or not (inner[n] or inner[q]):
                continue
            u, v = min(code[n], code[q]), max(code[n], code[q])
            if once:
                if seen[u * ncode + v]:
                    continue
                seen[u * ncode + v] = True
            out[m] = u * ncode + v
            m += 1
    return out[:m]


@numba.njit(cache=True, nogil=True)
def _gvd_voxels(gvd, fi, fj, fk, voxel):  # pragma: no cover - compiled
    """np.nonzero(gvd) and each voxel's clearance in metres (the distance to its feature)."""
    ny, nx, nz = gvd.shape
    n = 0
    for i in range(ny):
        for j in range(nx):
            for k in range(nz):
                n += gvd[i, j, k]
    gi, gj, gk = np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.int64)
    clear = np.empty(n)
    n = 0
    for i in range(ny):
        for j in range(nx):
            for k in range(nz):
                if gvd[i, j, k]:
                    gi[n], gj[n], gk[n] = i, j, k
                    a, b, c = fi[i, j, k] - i, fj[i, j, k] - j, fk[i, j, k] - k
                    clear[n] = math.sqrt(float(a * a + b * b + c * c)) * voxel
                    n += 1
    return gi, gj, gk, clear


@numba.njit(cache=True, nogil=True)
def _best_per_bin(code, inner, clear, ncode):  # pragma: no cover - compiled
    """Per inner bin, in code order, the voxel of largest clearance (the first of equals)."""
    best = np.full(ncode, -1, np.int64)
    for n in range(code.shape[0]):
        if inner[n]:
            b = best[code[n]]
            if b < 0 or clear[n] > clear[b]:
                best[code[n]] = n
    m = 0
    for c in range(ncode):
        if best[c] >= 0:
            best[m] = best[c]
            m += 1
    return best[:m]


@numba.njit(cache=True, nogil=True)
def _to_world(pts, r, max_range, max_height, x, y, zf, c, s):  # pragma: no cover - compiled
    """The points within `max_range` (their planar ranges `r`) and below `max_height`, in world
    coordinates, with the smallest, largest and first of their local heights (NaN when none)."""
    out = np.empty((pts.shape[0], 3))
    n = 0
    lo, hi, first = np.nan, np.nan, np.nan
    for k in range(pts.shape[0]):
        p0, p1, p2 = pts[k, 0], pts[k, 1], pts[k, 2]
        if r[k] <= max_range and p2 < max_height:
            out[n, 0] = x + c * p0 - s * p1
            out[n, 1] = y + s * p0 + c * p1
            out[n, 2] = zf + p2
            if n == 0:
                lo, hi, first = p2, p2, p2
            lo, hi = min(lo, p2), max(hi, p2)
            n += 1
    return out[:n], lo, hi, first


def _sensor_height(n: int, lo: float, hi: float, first: float, given: float | None) -> float:
    if given is not None:
        return float(given)
    if n and float(hi - lo) < 1e-3:
        return float(first)  # a planar scanner: its points lie at its height
    return 0.88


@register_mapper
class Gvd3dMapper(Mapper):
    name = "gvd3d"
    description = "Hydra / S-graphs+ places: 3D generalized Voronoi graph of an ESDF, at any height, with rooms (Hughes et al. 2022)"
    Params = Gvd3dParams

    def __init__(self, params=None, **overrides) -> None:
        super().__init__(params, **overrides)
        self.vox: GrowingVoxels | None = None
        self._since = 0
        self._last: tuple[float, float, float] | None = None  # x, y, t of the last frame
        self._floor_z = 0.0
        self._last_update: tuple[float, float] | None = None
        # places by bin key (kx, ky, kz): [id, x, y, z, clearance, t]; adjacency by key
        self.places: dict[tuple[int, int, int], list] = {}
        self.adj: dict[tuple[int, int, int], set] = {}
        self._columns: dict[tuple[int, int], set] = {}
        self._next_id = 0
        self._graph: TopoGraph | None = None
        self._pending = False

    def update(self, frame: MapperFrame) -> None:
        p = self.params
        x, y, yaw, zf = frame.planar()
        pts = np.asarray(frame.points, np.float64)
        if self.vox is None:
            self._floor_z = zf
            self.vox = GrowingVoxels(p.voxel, zf - 0.2, p.max_height + 0.2)
        r = np.hypot(pts[:, 0], pts[:, 1])
        world, lo, hi, first = _to_world(np.ascontiguousarray(pts), r, float(p.max_range), float(p.max_height), x, y,
                                         zf, math.cos(yaw), math.sin(yaw))
        origin = np.array([x, y, zf + _sensor_height(len(world), lo, hi, first, p.sensor_height)])
        self.vox.integrate(origin, world, np.ones(len(world), bool))
        self._last = (x, y, frame.timestamp)
        self._since += 1
        self._pending = True
        # windows must overlap however far apart the frames are (recorded logs are sparse)
        lu = self._last_update
        moved = lu is None or math.hypot(x - lu[0], y - lu[1]) >= p.window_radius - p.window_margin
        if self._since >= p.update_every or moved:
            self._update_places()
            self._last_update = (x, y)

    # --- places in the active window -------------------------------------------------------------
    def _update_places(self) -> None:
        self._since = 0
        self._pending = False
        if self.vox is None or self._last is None:
            return
        p = self.params
        vox = self.vox
        x, y, t = self._last
        R = p.window_radius
        ny, nx, nz = vox.shape
        lo = np.floor(np.array([y - R, x - R]) / p.voxel).astype(np.int64) - vox.offset
        hi = np.floor(np.array([y + R, x + R]) / p.voxel).astype(np.int64) - vox.offset
        i0, j0 = max(int(lo[0]), 0), max(int(lo[1]), 0)
        i1, j1 = min(int(hi[0]), ny - 1), min(int(hi[1]), nx - 1)
        if i1 <= i0 or j1 <= j0:
            return
        L = vox.logodds[i0:i1 + 1, j0:j1 + 1]
        occ = L > 0
        free = L < p.free_threshold
        if not occ.any():
            return
        inner_r = R - p.window_margin
        bx = np.floor(np.array([x - inner_r, x + inner_r]) / p.place_spacing).astype(np.int64)
        by = np.floor(np.array([y - inner_r, y + inner_r]) / p.place_spacing).astype(np.int64)
        # Only GVD voxels of inner bins and their neighbours make places and links (a link needs
        # an inner end), so the GVD is tested in the window's rows and columns of inner bins and
        # one more on each side; each row's and column's key comes from its centres as below.
        ci = vox.centres(np.arange(i0, i1 + 1), np.zeros(i1 - i0 + 1, np.int64), np.zeros(i1 - i0 + 1, np.int64))
        cj = vox.centres(np.zeros(j1 - j0 + 1, np.int64), np.arange(j0, j1 + 1), np.zeros(j1 - j0 + 1, np.int64))
        ky = np.floor(ci[:, 1] / p.place_spacing).astype(np.int64)
        kx = np.floor(cj[:, 0] / p.place_spacing).astype(np.int64)
        rows = np.flatnonzero((ky > by[0]) & (ky < by[1]))
        cols = np.flatnonzero((kx > bx[0]) & (kx < bx[1]))
        cos_thr = math.cos(math.radians(p.basis_angle))
        if len(rows) and len(cols):
            # SciPy's EDT indices, exactly, where the GVD test reads them (its voxels, their neighbours)
            fi, fj, fk = feature_transform(occ, (int(rows[0]) - 2, int(rows[-1]) + 2), (int(cols[0]) - 2, int(cols[-1]) + 2))
            gvd = _gvd(free, fi, fj, fk, p.min_clearance / p.voxel, p.max_clearance / p.voxel, cos_thr, p.min_basis,
                       _OFFS, (int(rows[0]) - 1, int(rows[-1]) + 1), (int(cols[0]) - 1, int(cols[-1]) + 1))
        else:
            fi = fj = fk = np.full(free.shape, -1, np.int32)
            gvd = np.zeros(free.shape, bool)
        gi, gj, gk, clear = _gvd_voxels(gvd, fi, fj, fk, p.voxel)
        # bins of the place grid (world-aligned, so keys are stable between updates)
        centres = vox.centres(gi + i0, gj + j0, gk)
        keys = np.floor(np.column_stack([centres[:, 0], centres[:, 1], centres[:, 2] - self._floor_z]) / p.place_spacing).astype(np.int64)
        # the inner bins are rebuilt: forget their old places
        for kx in range(int(bx[0]) + 1, int(bx[1])):
            for ky in range(int(by[0]) + 1, int(by[1])):
                for key in list(self._columns.get((kx, ky), ())):
                    self._remove(key)
        if len(gi) == 0:
            self._graph = None
            return
        inner = (keys[:, 0] > bx[0]) & (keys[:, 0] < bx[1]) & (keys[:, 1] > by[0]) & (keys[:, 1] < by[1])
        # bin codes: their order is the keys' lexicographic order
        kmin = keys.min(axis=0)
        span = keys.max(axis=0) - kmin + 1
        code = ((keys[:, 0] - kmin[0]) * span[1] + (keys[:, 1] - kmin[1])) * span[2] + (keys[:, 2] - kmin[2])
        ncode = int(span[0] * span[1] * span[2])
        # one place per inner bin: its voxel of largest clearance, bins in key order
        for b in _best_per_bin(code, inner, clear, ncode):
            key = (int(keys[b, 0]), int(keys[b, 1]), int(keys[b, 2]))
            self.places[key] = [self._next_id, float(centres[b, 0]), float(centres[b, 1]), float(centres[b, 2]),
                                float(clear[b]), float(t)]
            self._next_id += 1
            self._columns.setdefault(key[:2], set()).add(key)
            self.adj.setdefault(key, set())
        # edges: GVD voxels touching across two bins link the bins' places
        links = np.unique(_bin_links(np.array(gvd.shape, np.int64), gi, gj, gk, code, inner, ncode, _FORWARD))
        ends = np.concatenate([links // ncode, links % ncode])
        rest, kz = np.divmod(ends, span[2])
        kx, ky = np.divmod(rest, span[1])
        ka = np.column_stack([kx + kmin[0], ky + kmin[1], kz + kmin[2]]).tolist()
        for a, b in zip(map(tuple, ka[:len(links)]), map(tuple, ka[len(links):])):
            if a in self.places and b in self.places:
                self.adj[a].add(b)
                self.adj[b].add(a)
        self._graph = None

    def _remove(self, key: tuple[int, int, int]) -> None:
        self.places.pop(key, None)
        for nb in self.adj.pop(key, ()):
            self.adj.get(nb, set()).discard(key)
        col = self._columns.get(key[:2])
        if col is not None:
            col.discard(key)

    # --- graph ---------------------------------------------------------------------------------
    def graph(self) -> TopoGraph:
        if self._pending:
            self._update_places()
        if self._graph is None:
            self._graph = self._build_graph()
        return self._graph

    def _build_graph(self) -> TopoGraph:
        keys = list(self.places)
        index = {k: i for i, k in enumerate(keys)}
        rows = [self.places[k] for k in keys]
        ids = tuple(int(r[0]) for r in rows)
        pos = np.array([r[1:4] for r in rows], float).reshape(-1, 3)
        clear = [r[4] for r in rows]
        t = np.array([r[5] for r in rows], float)
        edges = sorted({(min(index[a], index[b]), max(index[a], index[b])) for a in keys for b in self.adj[a] if b in index})
        e = np.array(edges, np.int64).reshape(-1, 2)
        layer = ["places"] * len(e)
        meta: dict = {"method": self.name}
        room_of = np.full(len(keys), -1)
        if self.params.rooms and len(keys):
            room_of, extra, n_rooms, n_links = self._room_layer(pos, e)
            meta["rooms"] = n_rooms
            meta["room_links"] = n_links
            meta["room_edges_added"] = len(extra)
            if len(extra):
                e = np.vstack([e, extra])
                layer += ["rooms"] * len(extra)
        vattrs = tuple({"clearance": round(c, 4), "room": int(r)} for c, r in zip(clear, room_of))
        eattrs = tuple({"layer": s} for s in layer)
        return TopoGraph(ids, pos, t, e, np.full(len(e), np.nan), "estimate", vattrs, eattrs, meta)

    def _room_layer(self, pos: np.ndarray, edges: np.ndarray):
        """Rooms of the inflated 2D free space, their links, and the place edges the links add."""
        from skimage.segmentation import watershed

        p = self.params
        vox = self.vox
        assert vox is not None
        k0 = max(int(math.floor((p.floor_clearance + 0.2) / p.voxel)), 0)
        k1 = min(int(math.ceil((p.robot_height + 0.2) / p.voxel)), vox.nz)
        band = vox.logodds[:, :, k0:k1]
        blocked = np.any(band > 0, axis=2)
        free2d = np.any(band < p.free_threshold, axis=2) & ~blocked
        none = np.full(len(pos), -1)
        if not free2d.any():
            return none, np.zeros((0, 2), np.int64), 0, 0
        dist = ndi.distance_transform_edt(free2d) * p.voxel
        core, n = ndi.label(dist > p.room_inflation)
        if n == 0:
            return none, np.zeros((0, 2), np.int64), 0, 0
        sizes = np.bincount(core.ravel()) * p.voxel ** 2
        keep = sizes >= p.min_room_area
        keep[0] = False
        relabel = np.zeros(n + 1, np.int64)
        relabel[keep] = np.arange(1, int(keep.sum()) + 1)
        core = relabel[core]
        n_rooms = int(keep.sum())
        if n_rooms == 0:
            return none, np.zeros((0, 2), np.int64), 0, 0
        # every free cell goes to the room it is reached from first; rooms touching are linked
        part = watershed(-dist, markers=core, mask=free2d)
        a, b = part[:, :-1], part[:, 1:]
        c, d = part[:-1, :], part[1:, :]
        pa = np.concatenate([a.ravel(), c.ravel()])
        pb = np.concatenate([b.ravel(), d.ravel()])
        m = (pa > 0) & (pb > 0) & (pa != pb)
        links = np.unique(np.sort(np.column_stack([pa[m], pb[m]]), axis=1), axis=0) if m.any() else np.zeros((0, 2), np.int64)
        # the room of each place: that of its cell, else of the nearest cell of a room
        lab = part.copy()
        _, (ii, jj) = ndi.distance_transform_edt(lab == 0, return_indices=True)
        cells = np.floor(pos[:, :2] / vox.voxel).astype(np.int64)[:, ::-1] - vox.offset
        ci = np.clip(cells[:, 0], 0, lab.shape[0] - 1)
        cj = np.clip(cells[:, 1], 0, lab.shape[1] - 1)
        room = lab[ii[ci, cj], jj[ci, cj]]
        joined = set()
        if len(edges):
            ra, rb = room[edges[:, 0]], room[edges[:, 1]]
            joined = {(min(u, v), max(u, v)) for u, v in zip(ra.tolist(), rb.tolist()) if u != v}
        extra = []
        for u, v in links.tolist():
            if (u, v) in joined:
                continue
            iu, iv = np.flatnonzero(room == u), np.flatnonzero(room == v)
            if len(iu) == 0 or len(iv) == 0:
                continue
            dd = np.linalg.norm(pos[iu, None, :] - pos[None, iv, :], axis=2)
            k = int(np.argmin(dd))
            extra.append((int(iu[k // len(iv)]), int(iv[k % len(iv)])))
        return room, np.array(extra, np.int64).reshape(-1, 2), n_rooms, len(links)
