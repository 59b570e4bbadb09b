"""`waypoint`: a graph of visited nodes and predicted "ghost" waypoints, localized by distance.

After D. An et al., "ETPNav: Evolving Topological Planning for Vision-Language Navigation in
Continuous Environments", IEEE TPAMI 2024. Each step a waypoint predictor proposes nearby
navigable waypoints from the panoramic depth; they become ghost nodes, merged with an existing
node or ghost when they fall within `merge_radius` of one. The robot is localized at the nearest
node (or ghost, which then becomes a visited node) in Euclidean distance within
`localize_radius`, else a new node is made where it stands; the localized node is linked to the
ghosts and nodes its waypoints reach. Positions are the poses given: no pose correction, so under
drift a revisited place does not match its old nodes, and what they would have joined stays apart.

What differs from the original: the learned waypoint predictor (a transformer on RGB-D) is
replaced by the free directions of the point cloud: in each of `bins` directions, the range to
the nearest obstacle in the robot's height band (or the floor seen clear), eroded over the robot's
width; waypoints are its angular peaks (non-maximum suppression over `nms_angle`) between
`min_distance` and `max_distance`. A waypoint merges into an existing vertex only if the current
view shows that vertex reachable in a straight line. There is no instruction, no policy and no
visual features: the robot follows the episode's trajectory, and every frame is a step. As
evaluated in the paper, the graph carries no edge between successive nodes that no waypoint
joined (the original links them, since its agent only ever moves to a ghost).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..graph import TopoGraph
from ._scan import virtual_scan
from .base import Mapper, MapperFrame, check, param
from .registry import register_mapper


@dataclass(frozen=True)
class WaypointParams:
    bins: int = param(120, "directions of the free-range profile (the original predictor's 120 headings)")
    min_distance: float = param(0.75, "waypoints are at least this far from the robot, m")
    max_distance: float = param(3.0, "and at most this far (the original predictor's range), m")
    max_waypoints: int = param(5, "waypoints kept per step, farthest-reaching first")
    nms_angle: float = param(30.0, "two waypoints are at least this many degrees apart")
    robot_radius: float = param(0.18, "a free direction must be this wide on each side and keep this clearance, m")
    robot_height: float = param(0.88, "points between floor_clearance and this height (above the floor) are obstacles, m")
    floor_clearance: float = param(0.1, "points lower than this are floor, m")
    max_range: float = param(8.0, "points farther than this are not used, m")
    localize_radius: float = param(0.5, "the robot is at the nearest node within this distance, m")
    merge_radius: float = param(0.5, "a waypoint this close to a node or ghost merges into it, m")
    keep_ghosts: bool = param(True, "the graph includes the ghost nodes never visited")

    def __post_init__(self) -> None:
        check(self.bins >= 8, f"bins must be at least 8, got {self.bins}")
        check(0 < self.min_distance < self.max_distance, "need 0 < min_distance < max_distance")
        check(self.max_waypoints >= 1, "max_waypoints must be at least 1")
        check(0 < self.nms_angle < 180, "nms_angle must lie in (0, 180) degrees")
        for name in ("robot_radius", "floor_clearance"):
            check(getattr(self, name) >= 0, f"{name} must be >= 0")
        for name in ("robot_height", "max_range", "localize_radius", "merge_radius"):
            check(getattr(self, name) > 0, f"{name} must be positive")


def predict_waypoints(points: np.ndarray, p: WaypointParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Candidate waypoints of one frame in the robot frame: ((W, 2) xy, and the scan's (bins,) angles
    and free range (m), for checking what else is reachable)."""
    scan = virtual_scan(points, floor_clearance=p.floor_clearance, robot_height=p.robot_height,
                        max_range=p.max_range, bins=p.bins)
    free = scan.free_range
    # the robot's width: a direction is as clear as the nearest obstacle within its half-width
    step = 2 * math.pi / p.bins
    half = np.clip(np.ceil(np.arcsin(np.minimum(p.robot_radius / np.maximum(free, 1e-6), 1.0)) / step), 0, p.bins // 4).astype(int)
    kmax = int(half.max()) if len(half) else 0
    idx = np.arange(p.bins)
    ring = free[(idx[:, None] + np.arange(-kmax, kmax + 1)[None, :]) % p.bins]
    within = np.abs(np.arange(-kmax, kmax + 1))[None, :] <= half[:, None]
    wide = np.where(within, ring, np.inf).min(axis=1)
    reach = np.minimum(wide - p.robot_radius, p.max_distance)
    # peaks of reach, suppressed within nms_angle of a better one (greedy, best first)
    order = np.argsort(-reach, kind="stable")
    nms = int(round(math.radians(p.nms_angle) / step))
    taken = np.zeros(p.bins, bool)
    chosen = []
    for b in order[: p.bins]:
        if reach[b] < p.min_distance or len(chosen) >= p.max_waypoints:
            break
        if taken[b]:
            continue
        chosen.append(b)
        taken[(b + np.arange(-nms, nms + 1)) % p.bins] = True
    c = np.array(chosen, int)
    xy = np.column_stack([reach[c] * np.cos(scan.angle[c]), reach[c] * np.sin(scan.angle[c])]) if len(c) else np.zeros((0, 2))
    return xy, scan.angle, free


@register_mapper
class WaypointMapper(Mapper):
    name = "waypoint"
    description = "ETPNav: predicted waypoints as ghost nodes, localization by nearest node, no pose correction (An et al. 2024)"
    Params = WaypointParams

    def __init__(self, params=None, **overrides) -> None:
        super().__init__(params, **overrides)
        cap = 256
        self.pos = np.zeros((cap, 3))       # current position of each vertex (ghosts: mean of merged waypoints)
        self.sum = np.zeros((cap, 3))
        self.count = np.zeros(cap)
        self.t = np.zeros(cap)
        self.visited = np.zeros(cap, bool)
        self.n = 0
        self.edges: set[tuple[int, int]] = set()
        self.current = -1
        self._graph: TopoGraph | None = None

    def _add(self, xyz: np.ndarray, t: float, visited: bool) -> int:
        if self.n == len(self.pos):
            for name in ("pos", "sum", "count", "t", "visited"):
                a = getattr(self, name)
                setattr(self, name, np.concatenate([a, np.zeros_like(a)]))
        i = self.n
        self.pos[i] = self.sum[i] = xyz
        self.count[i] = 1
        self.t[i] = t
        self.visited[i] = visited
        self.n += 1
        return i

    def update(self, frame: MapperFrame) -> None:
        p = self.params
        x, y, yaw, z = frame.planar()
        t = frame.timestamp
        here = np.array([x, y, z])
        # localization: the nearest vertex within localize_radius (a ghost reached becomes a node)
        n = self.n
        d = np.hypot(self.pos[:n, 0] - x, self.pos[:n, 1] - y) if n else np.zeros(0)
        k = int(np.argmin(d)) if n else -1
        if n and d[k] <= p.localize_radius:
            if not self.visited[k]:
                self.visited[k] = True
                self.pos[k] = self.sum[k] = here
                self.count[k] = 1
                self.t[k] = t
            cur = k
        else:
            cur = self._add(here, t, True)
        self.current = cur
        # waypoints of this step: merged into what they reach, or new ghosts; linked to the node
        wp, angles, free = predict_waypoints(frame.points, p)
        if len(wp):
            c, s = math.cos(yaw), math.sin(yaw)
            w = np.column_stack([x + c * wp[:, 0] - s * wp[:, 1], y + s * wp[:, 0] + c * wp[:, 1], np.full(len(wp), z)])
            n = self.n
            reachable = self._reachable(x, y, yaw, angles, free) if n else np.zeros(0, bool)
            for q in w:
                n = self.n
                dd = np.hypot(self.pos[:n, 0] - q[0], self.pos[:n, 1] - q[1])
                dd[cur] = np.inf
                if len(reachable) < n:
                    reachable = np.concatenate([reachable, np.ones(n - len(reachable), bool)])
                dd[~reachable] = np.inf
                j = int(np.argmin(dd))
                if dd[j] <= p.merge_radius:
                    if not self.visited[j]:
                        self.sum[j] += q
                        self.count[j] += 1
                        self.pos[j] = self.sum[j] / self.count[j]
                        self.t[j] = t
                else:
                    j = self._add(q, t, False)
                self.edges.add((min(cur, j), max(cur, j)))
        self._graph = None

    def _reachable(self, x: float, y: float, yaw: float, angles: np.ndarray, free: np.ndarray) -> np.ndarray:
        """(n,) bool: vertices the current view shows in a straight, clear line from the robot."""
        n = self.n
        dx, dy = self.pos[:n, 0] - x, self.pos[:n, 1] - y
        r = np.hypot(dx, dy)
        a = (np.arctan2(dy, dx) - yaw + math.pi) % (2 * math.pi)
        b = np.floor(a * (len(angles) / (2 * math.pi))).astype(int) % len(angles)
        return r <= free[b] - self.params.robot_radius + self.params.merge_radius

    def graph(self) -> TopoGraph:
        if self._graph is None:
            self._graph = self._build()
        return self._graph

    def _build(self) -> TopoGraph:
        n = self.n
        keep = np.ones(n, bool) if self.params.keep_ghosts else self.visited[:n].copy()
        e = np.array(sorted(self.edges), np.int64).reshape(-1, 2)
        if len(e):
            e = e[keep[e[:, 0]] & keep[e[:, 1]]]
        new = np.cumsum(keep) - 1
        sel = np.flatnonzero(keep)
        attrs = tuple({"kind": "node" if self.visited[i] else "ghost"} for i in sel)
        return TopoGraph(tuple(int(i) for i in sel), self.pos[sel], self.t[sel], new[e] if len(e) else e,
                         np.full(len(e), np.nan), "estimate", attrs, (), {"method": self.name})
