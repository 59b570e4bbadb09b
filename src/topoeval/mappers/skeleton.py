"""`skeleton`: a topological graph from the skeleton of a growing 2D occupancy grid.

After Y. Yuan and S. Schwertfeger, "Incrementally Building Topology Graphs via Distance Maps",
IEEE RCAR 2019 (IncrementalTopo in Muravyev et al., IEEE Access 2023). Scans are fused into one
global 2D occupancy grid at the poses given; the free space's distance map gives its clearance;
the skeleton of the space a robot fits through is traced into a graph of junctions and ends.
The graph is built incrementally: every few frames the local window around the robot is thinned
again and stitched into the global skeleton, whose loose ends are joined to a piece within
`stitch_radius`. There is no pose correction: when the robot comes back with drifted poses, the
new local skeleton does not meet the old one and the graph breaks apart; walls smear and double.
Vertices of degree 2 are removed.

What differs from the original: the point cloud is first turned into a virtual 2D scan (nearest
obstacle per direction in the robot's height band); the distance map is an exact Euclidean one
(SciPy) instead of a Gaussian-kernel one, and scikit-image's thinning of the free space (obstacles
inflated by the robot radius) replaces the Laplacian ridge filter and thinning; stitching joins
skeleton images rather than local graphs. Since topoeval scores edges as straight segments, a
degree-2 vertex is kept where dropping it would make an edge stray from the skeleton by more than
`chord_tolerance` of its clearance (otherwise every bend of a corridor would become an edge
through a wall).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage as ndi

from ..graph import TopoGraph
from ._grid import GrowingGrid
from ._scan import virtual_scan
from ._skeletongraph import simplify, trace_skeleton
from .base import Mapper, MapperFrame, check, param
from .registry import register_mapper


@dataclass(frozen=True)
class SkeletonParams:
    resolution: float = param(0.05, "grid cell size, m")
    robot_radius: float = param(0.18, "the skeleton keeps to free space at least this far from obstacles, m")
    robot_height: float = param(0.88, "points between floor_clearance and this height (above the floor) are obstacles, m")
    floor_clearance: float = param(0.1, "points lower than this are floor: the ray to them is free, m")
    max_range: float = param(8.0, "points farther than this are not used (the direction counts as clear up to it), m")
    scan_bins: int = param(360, "directions of the virtual 2D scan made from the point cloud")
    update_every: int = param(10, "frames between skeleton updates of the local window (also after local_radius / 2 of travel, and when the graph is asked for)")
    local_radius: float = param(4.0, "the local window, this far around the robot, is thinned again at each update, m")
    context: float = param(1.5, "the window is thinned with this much of the grid around it, m")
    stitch_radius: float = param(0.3, "a skeleton end this close to another piece of skeleton is joined to it, m")
    min_branch: float = param(0.5, "spurs shorter than this are pruned, m")
    min_region_area: float = param(0.5, "drivable regions smaller than this (e.g. inside furniture) get no skeleton, m²")
    hole_area: float = param(0.02, "unseen or occupied specks smaller than this inside free space are ignored, m²")
    chord_tolerance: float = param(0.5, "an edge may stray from its skeleton branch by this fraction of the clearance")
    free_threshold: float = param(-0.2, "log-odds below which an observed cell is free")

    def __post_init__(self) -> None:
        for name in ("resolution", "max_range", "local_radius"):
            check(getattr(self, name) > 0, f"{name} must be positive, got {getattr(self, name)}")
        for name in ("context", "stitch_radius", "robot_radius", "min_branch", "min_region_area", "hole_area", "chord_tolerance", "floor_clearance"):
            check(getattr(self, name) >= 0, f"{name} must be >= 0, got {getattr(self, name)}")
        check(self.robot_height > self.floor_clearance, "robot_height must be above floor_clearance")
        check(self.scan_bins >= 8, f"scan_bins must be at least 8, got {self.scan_bins}")
        check(self.update_every >= 1, f"update_every must be at least 1, got {self.update_every}")


def scan_rays(frame: MapperFrame, p: "SkeletonParams") -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
    """World xy of the ends of the frame's virtual scan rays, whether each is a return, and the origin."""
    scan = virtual_scan(frame.points, floor_clearance=p.floor_clearance, robot_height=p.robot_height,
                        max_range=p.max_range, bins=p.scan_bins)
    x, y, yaw, _ = frame.planar()
    ok = np.isfinite(scan.end_xy[:, 0])
    e = scan.end_xy[ok]
    c, s = np.cos(yaw), np.sin(yaw)
    xy = np.column_stack([x + c * e[:, 0] - s * e[:, 1], y + s * e[:, 0] + c * e[:, 1]])
    return xy, scan.hit[ok], (x, y)


@register_mapper
class SkeletonMapper(Mapper):
    name = "skeleton"
    description = "IncrementalTopo: skeleton of a growing 2D occupancy grid, degree-2 vertices removed (Yuan & Schwertfeger 2019)"
    Params = SkeletonParams

    def __init__(self, params=None, **overrides) -> None:
        super().__init__(params, **overrides)
        p = self.params
        self.grid = GrowingGrid(p.resolution)
        self.skel = np.zeros((0, 0), np.uint8)
        self.clear = np.zeros((0, 0), np.float32)
        self._skel_offset = np.zeros(2, np.int64)
        self._since = 0
        self._dirty = False
        self._floor_z: float | None = None
        self._graph: TopoGraph | None = None
        self._ids: dict[tuple[int, int], int] = {}
        self._robot: tuple[float, float] | None = None
        self._last_update: tuple[float, float] | None = None

    # --- frames --------------------------------------------------------------------------------
    def update(self, frame: MapperFrame) -> None:
        p = self.params
        xy, hit, origin = scan_rays(frame, p)
        if self._floor_z is None:
            self._floor_z = float(frame.pose[2])
        self.grid.integrate(origin, xy, hit, frame.timestamp, footprint_radius=p.robot_radius)
        self._robot = origin
        self._since += 1
        self._dirty = True
        # windows must overlap however far apart the frames are (recorded logs are sparse)
        moved = self._last_update is None or np.hypot(origin[0] - self._last_update[0], origin[1] - self._last_update[1]) >= p.local_radius / 2
        if self._since >= p.update_every or moved:
            self._update_skeleton()
            self._last_update = origin

    # --- skeleton ------------------------------------------------------------------------------
    def _sync_layers(self) -> None:
        """Grow the skeleton and clearance layers with the grid."""
        g = self.grid
        if self.skel.shape == g.shape and np.array_equal(self._skel_offset, g.offset):
            return
        skel = np.zeros(g.shape, np.uint8)
        clear = np.zeros(g.shape, np.float32)
        if self.skel.size:
            r0, c0 = (self._skel_offset - g.offset).astype(int)
            h, w = self.skel.shape
            skel[r0:r0 + h, c0:c0 + w] = self.skel
            clear[r0:r0 + h, c0:c0 + w] = self.clear
        self.skel, self.clear, self._skel_offset = skel, clear, g.offset.copy()

    def _update_skeleton(self) -> None:
        """Thin the local window around the robot again and stitch it into the global skeleton."""
        self._since = 0
        self._dirty = False
        if self._robot is None:
            return
        self.grid.take_changes()
        self._sync_layers()
        p = self.params
        res = p.resolution
        h, w = self.grid.shape
        (rr, cc) = np.floor(np.asarray(self._robot)[::-1] / res).astype(np.int64) - self.grid.offset
        k = int(np.ceil(p.local_radius / res))
        m = int(np.ceil(p.context / res))
        R0, C0 = max(rr - k - m, 0), max(cc - k - m, 0)
        R1, C1 = min(rr + k + m, h - 1), min(cc + k + m, w - 1)
        if R1 <= R0 or C1 <= C0:
            return
        crop = (slice(R0, R1 + 1), slice(C0, C1 + 1))
        lo = self.grid.logodds[crop]
        free = np.isfinite(self.grid.stamp[crop]) & (lo < p.free_threshold)
        # specks of unseen or occupied cells inside free space (chair legs, gaps between rays)
        holes, n = ndi.label(~free)
        if n:
            sizes = np.bincount(holes.ravel())
            small = sizes * res * res < p.hole_area
            small[0] = False
            free |= small[holes]
        dist = ndi.distance_transform_edt(free) * res
        room = dist >= max(p.robot_radius, res)
        regions, n = ndi.label(room)
        if n:
            sizes = np.bincount(regions.ravel())
            big = sizes * res * res >= p.min_region_area
            big[0] = False
            room &= big[regions]
        from skimage.morphology import skeletonize

        sk = skeletonize(room)
        # only the window itself is replaced; the context around it is thinned with less to go on
        i0, j0 = max(rr - k, 0), max(cc - k, 0)
        i1, j1 = min(rr + k, h - 1), min(cc + k, w - 1)
        win = (slice(i0, i1 + 1), slice(j0, j1 + 1))
        sub = (slice(i0 - R0, i1 + 1 - R0), slice(j0 - C0, j1 + 1 - C0))
        self.skel[win] = sk[sub]
        self.clear[win] = dist[sub]
        self._graph = None

    # --- graph ---------------------------------------------------------------------------------
    def graph(self) -> TopoGraph:
        if self._dirty or self._since:
            self._update_skeleton()
        if self._graph is None:
            self._graph = self._build_graph()
        return self._graph

    def _stitched(self) -> np.ndarray:
        """The skeleton with each loose end joined to the nearest other piece within stitch_radius.

        Windows thinned at different times meet at seams a pixel or two apart; these are joined.
        Where the robot came back with drifted poses, the pieces lie farther apart and stay apart.
        """
        from scipy.spatial import cKDTree
        from skimage.draw import line

        skel = self.skel.copy()
        mask = skel.astype(bool)
        labels, n = ndi.label(mask, structure=np.ones((3, 3), int))
        if n < 2 or self.params.stitch_radius <= 0:
            return skel
        nbrs = ndi.convolve(mask.astype(np.uint8), np.ones((3, 3), np.uint8), mode="constant") - mask
        ends = np.argwhere(mask & (nbrs <= 1))
        if len(ends) == 0:
            return skel
        pts = np.argwhere(mask)
        tree = cKDTree(pts)
        lab = labels[pts[:, 0], pts[:, 1]]
        radius = self.params.stitch_radius / self.params.resolution
        for (r, c), near in zip(ends, tree.query_ball_point(ends, radius)):
            near = np.asarray(near, int)
            near = near[lab[near] != labels[r, c]]
            if len(near) == 0:
                continue
            q = pts[near[np.argmin(np.hypot(pts[near, 0] - r, pts[near, 1] - c))]]
            rr, cc = line(int(r), int(c), int(q[0]), int(q[1]))
            if np.all(self.grid.logodds[rr, cc] <= 0):
                skel[rr, cc] = 1
        return skel

    def _anchor_times(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """The last time each vertex's cell was observed (a filled speck takes its neighbours' time)."""
        st = self.grid.stamp
        t = st[rows, cols].copy()
        h, w = st.shape
        for rad in (1, 2, 3):
            bad = np.flatnonzero(~np.isfinite(t))
            if len(bad) == 0:
                break
            rr = np.clip(rows[bad, None, None] + np.arange(-rad, rad + 1)[None, :, None], 0, h - 1)
            cc = np.clip(cols[bad, None, None] + np.arange(-rad, rad + 1)[None, None, :], 0, w - 1)
            t[bad] = np.nanmax(np.where(np.isfinite(st[rr, cc]), st[rr, cc], -np.inf).reshape(len(bad), -1), axis=1)
            t[~np.isfinite(t)] = np.nan
        t[~np.isfinite(t)] = np.nanmax(st) if np.isfinite(st).any() else 0.0
        return t

    def _build_graph(self) -> TopoGraph:
        p = self.params
        res = p.resolution
        meta = {"method": self.name}
        if self.skel.size == 0:
            return TopoGraph((), np.zeros((0, 3)), np.zeros(0), np.zeros((0, 2), np.int64), np.zeros(0), meta=meta)
        h, w = self.skel.shape
        skel = self._stitched()
        pix = np.flatnonzero(skel.ravel()).astype(np.int64)
        _, _, ends, ptr, path = trace_skeleton(skel, pix)
        vpix, edges = simplify(ends, ptr, path, w, self.clear / res, min_branch=p.min_branch / res,
                               tolerance=p.chord_tolerance)
        rows, cols = vpix // w, vpix % w
        xy = self.grid.cell_centres(rows, cols)
        keys = list(zip((rows + self.grid.offset[0]).tolist(), (cols + self.grid.offset[1]).tolist()))
        ids = tuple(self._ids.setdefault(k, len(self._ids)) for k in keys)
        t = self._anchor_times(rows, cols)
        z = np.full(len(vpix), self._floor_z or 0.0)
        attrs = tuple({"clearance": round(float(c), 4)} for c in self.clear[rows, cols])
        pos = np.column_stack([xy, z])
        return TopoGraph(ids, pos, t, edges, np.full(len(edges), np.nan), "estimate", attrs, (), meta)
