"""`localgrid`: locations with local occupancy grids, scan-matched tracking, verified loop closures
and a pose graph, so that the graph stays connected and consistent under odometry drift.

The failure analysis of Muravyev et al. (IEEE Access 2023; docs/methodology.md, "What the paper found") points at two causes: mappers
without pose correction fall apart under drift (IncrementalTopo, ETPNav), and mappers that link
places by appearance alone link through walls (TSGM). This mapper addresses both:

- Each location (vertex) keeps a local log-odds grid of what was seen around it, in its own frame.
  The robot tracks its pose relative to the current location: odometry predicts it, Gauss-Newton
  matching of the frame's obstacle points on the location's distance field corrects it, and a
  two-mode Kalman filter fuses the two (`tracking`): one mode estimates the odometry's
  speed and turn-rate biases, the other trusts the odometry; the matches tell which holds.
  Drift never accumulates beyond the current location.
- A new location is made when the robot is `spacing` away from every location it can attach to,
  or when the straight way back to the current one would lose the robot's clearance. Its grid
  starts with the latest frames integrated in its own frame (and its predecessor's grid, damped),
  and a pose-graph constraint joins it to its predecessor. Where sparse frames put the robot
  round a corner with no clear way back, a vertex at the corner bridges the two.
- Before making one, the mapper looks for a known location to return to (`loop_closure`):
  candidates inside a gate that grows with the constraint chain between them (the drift they
  may have), ranked by a polar place descriptor, each verified geometrically — enough overlap,
  no obstacles in space the other grid saw free (both ways), no rival pose in the window. An
  accepted match becomes a loop-closure constraint, the pose graph is optimised
  (`pose_graph`), and a closure the optimum disagrees with is dropped again. The robot
  then goes on from the known location instead of duplicating it.
- Edges (`topology`) join locations up to `edge_length` apart, joined by a short
  constraint chain, whose straight segment keeps `robot_radius` from every occupied cell in both
  ends' grids over space one of them saw free. Free space far from every location gets a vertex
  of its own, owned by the location whose grid saw it.

Vertices lie at the optimised location poses (a free-space vertex at its place in its owner's
frame), anchored at the owner's creation time, with `anchor_pose` stating the optimised pose, so
the evaluation does not use the odometry trajectory for them. Only the frames' poses (odometry,
or ground truth when run with `poses="gt"`) and range data are used.
"""

from __future__ import annotations

import copy
import functools
import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from ...graph import TopoGraph
from ..base import Mapper, MapperFrame, check, param
from .topology import build_graph
from .grid import LocalGrid, segment_check, thin
from .loop_closure import best_rotation, descriptor, recent_grid, similarity, verify, verify_near
from .matching import distance_field, fit_cost, match_covariance, refine, scores, search
from .pose_graph import (Constraint, between, chain_covariance, chain_lengths, chain_tree, compose, inverse,
                         inverse_covariance, optimize, rotate_covariance, transform, wrap)
from .tracking import GATE, ModeFilter, PoseFilter, search_window
from ..registry import register_mapper


@dataclass(frozen=True)
class LocalGridParams:
    resolution: float = param(0.05, "cell size of the local grids, m")
    grid_radius: float = param(6.0, "half the side of each location's grid, m")
    max_range: float = param(8.0, "rays are cut at this range (the cut end counts as free), m")
    floor_clearance: float = param(0.05, "points lower than this above the floor are floor (free space), m")
    robot_height: float = param(0.88, "points up to this height above the floor (and above floor_clearance) are obstacles, m")
    robot_radius: float = param(0.18, "an edge keeps this clearance from occupied cells, m")
    clearance_tolerance: float = param(0.05, "an edge may pass this much closer to an occupied cell's centre than robot_radius "
                                       "(the cells' own size); new locations are placed with the full radius, m")
    satellite_spacing: float = param(2.0, "free space farther than this from every vertex gets a vertex of its own (0: none), m")
    satellite_range: float = param(4.0, "such a vertex is at most this far from the location whose grid saw it, m")
    satellite_sight: bool = param(True, "free space the grids saw whose nearest vertex is out of sight gets vertices until "
                                  "it sees one (see docs/localgrid.md)")
    spacing: float = param(1.0, "a new location is made when the robot is this far from every location, m")
    min_spacing: float = param(0.3, "no new location closer than this to the current one, m")
    edge_length: float = param(3.0, "longest edge, m")
    edge_chain: float = param(3.0, "an edge needs its ends joined by constraints no longer than this times the edge plus 2 m")
    match_spacing: float = param(0.1, "obstacle points are thinned to one per square of this side for matching, m")
    motion_noise: float = param(0.01, "odometry noise per metre moved, beyond its biases (m/m)")
    turn_noise: float = param(0.01, "odometry turn noise per radian turned and metre moved, beyond its biases (rad)")
    bias_walk_v: float = param(0.0025, "how fast the odometry's speed bias may change, m/s per sqrt(s)")
    bias_walk_w: float = param(0.005, "how fast the odometry's turn-rate bias may change, rad/s per sqrt(s)")
    steady_noise: float = param(0.2, "a second mode of the pose filter trusts the odometry: no biases, and this share "
                                "of its noise (0: one mode only); the matches tell which mode holds")
    mode_stay: float = param(0.995, "chance per frame that the odometry stays in the mode it was in")
    match_noise_xy: float = param(0.02, "frame-to-frame jitter of a scan match, m")
    match_noise_yaw: float = param(0.005, "frame-to-frame jitter of a scan match, rad")
    match_cov: bool = param(False, "a scan match's covariance adds what its cost surface shows (the fit's curvature "
                            "and rival minima) to the jitter above, and a tracking link's constraint takes the "
                            "pose filter's covariance (off: fixed values, and a link made on odometry alone adds what the "
                            "filter's covariance grew by since its last match; see docs/localgrid.md)")
    track_max_rms: float = param(0.15, "a match whose inlier distances have a larger rms is not used, m")
    track_sigmas: float = param(3.0, "tracking searches the scan's pose over this many standard deviations of the "
                                "predicted pose (correlative search, then Gauss-Newton; 0: Gauss-Newton only)")
    track_max_jump: float = param(0.3, "a tracking correction larger than this (m, or 10x it in rad), and beyond the "
                                  "search window, is not fused as it is (track_recover may still take it)")
    track_recover: bool = param(True, "a good match beyond the window or the filter's gate widens the prediction by "
                                "its miss and is searched for again; taken when no rival fits as well (a poor "
                                "fit is first searched for all round in heading; see docs/localgrid.md)")
    carry_frames: int = param(45, "a new location's grid starts with this many of the latest frames, integrated in its frame")
    carry_scale: float = param(0.5, "and with its predecessor's log-odds times this (resampled: blurs a little)")
    trust_chain: float = param(4.0, "locations joined by constraints shorter than this are switched to without a loop test, m")
    loop_gate: float = param(0.5, "loop-closure search radius at zero chain length, m")
    loop_gate_rate: float = param(0.06, "growth of the loop-closure search radius per metre of constraint chain "
                                  "(the radius is at least this, and at least loop_sigmas of the chain's uncertainty)")
    loop_gate_max: float = param(3.0, "largest loop-closure search radius, m")
    loop_yaw_rate: float = param(0.01, "growth of the loop-closure yaw window per metre of chain, rad/m (from 0.1 rad)")
    loop_sigmas: float = param(3.0, "the loop-closure search region spans this many standard deviations of the relative "
                               "pose the pose graph's chained constraints give")
    loop_global: int = param(2, "locations beyond the search region tried per new location, best place descriptor "
                             "over all locations first (0: none)")
    loop_global_similarity: float = param(0.5, "such a location needs at least this descriptor similarity")
    loop_global_window: float = param(1.5, "the robot is searched for this far from such a location's centre, m")
    loop_consistency: float = param(3.0, "a closure more than this many standard deviations from the pose graph's "
                                    "prediction is used only once a second closure agrees with it")
    loop_candidates: int = param(3, "locations tried per loop-closure attempt, best descriptor first")
    loop_every: int = param(8, "frames between loop-closure attempts while no new location is needed")
    loop_min_overlap: float = param(0.5, "a closure needs this share of points on cells the other grid observed")
    loop_min_inliers: float = param(0.8, "and this share of those on its obstacles")
    loop_max_contradiction: float = param(0.1, "and at most this share in space it saw free (and twice this share of its "
                                          "obstacles in space the current grid saw free)")
    loop_ambiguity: float = param(0.9, "a closure, or a tracking recovery, is rejected when another pose in the window "
                                  "scores this fraction of the best")
    loop_recent_scans: bool = param(True, "a closure may also be judged on the scans made at the current location "
                                    "(each matched on its grid: not smeared by drift); it passes when the grid or "
                                    "those scans show no contradiction (off: the grid alone; see docs/localgrid.md)")
    loop_max_error: float = param(4.0, "a closure whose optimised error exceeds this many standard deviations is dropped")
    free_threshold: float = param(-0.4, "log-odds below which a cell is free")
    occupied_threshold: float = param(0.6, "log-odds above which a cell is occupied")

    def __post_init__(self) -> None:
        for name in ("resolution", "grid_radius", "max_range", "spacing", "edge_length", "match_spacing",
                     "track_max_jump", "track_max_rms", "loop_gate_max"):
            check(getattr(self, name) > 0, f"{name} must be positive, got {getattr(self, name)}")
        for name in ("robot_radius", "min_spacing", "floor_clearance", "trust_chain", "loop_gate", "loop_gate_rate",
                     "loop_yaw_rate", "edge_chain", "loop_sigmas", "loop_global_window", "loop_consistency"):
            check(getattr(self, name) >= 0, f"{name} must be >= 0, got {getattr(self, name)}")
        check(self.robot_height > self.floor_clearance, "robot_height must be above floor_clearance")
        check(0 <= self.carry_scale <= 1, f"carry_scale must be in [0, 1], got {self.carry_scale}")
        check(self.steady_noise >= 0, f"steady_noise must be >= 0, got {self.steady_noise}")
        check(0.5 <= self.mode_stay < 1, f"mode_stay must be in [0.5, 1), got {self.mode_stay}")
        check(self.carry_frames >= 0, f"carry_frames must be >= 0, got {self.carry_frames}")
        check(self.min_spacing < self.spacing, "min_spacing must be below spacing")
        check(self.loop_candidates >= 0 and self.loop_every >= 1, "loop_candidates >= 0 and loop_every >= 1")
        check(self.loop_global >= 0, f"loop_global must be >= 0, got {self.loop_global}")
        check(self.free_threshold < 0 < self.occupied_threshold, "need free_threshold < 0 < occupied_threshold")


class _Location:
    __slots__ = ("grid", "t", "field", "field_version", "desc", "desc_version")

    def __init__(self, grid: LocalGrid, t: float) -> None:
        self.grid = grid
        self.t = t
        self.field: np.ndarray | None = None
        self.field_version = -1
        self.desc: np.ndarray | None = None
        self.desc_version = -1


_AZIMUTH_BINS = 1024      # of the virtual scan a depth frame is turned into (0.35 degrees each)
_NO_PRIOR = np.zeros(3)   # Gauss-Newton without a pull towards its start
# tracking's search peaks, and a recovery's rivals, are at least this far apart (m, rad)
_RIVAL_XY, _RIVAL_YAW = 0.3, math.radians(5)
# a recovery widens the prediction so that the miss lies at most this many standard deviations
# off: inside the filter's gate, which the recovered fit must pass
_RECOVER_SIGMAS = 0.8 * GATE
# a tracking fit with fewer of its points inliers than this is poor: the truth may lie beyond the
# window (a turn in a pause that the filter's model does not allow for)
_POOR = 0.6
# and with fewer than this it is no match at all
_MIN_INLIERS = 0.4


@register_mapper
class LocalGridMapper(Mapper):
    name = "localgrid"
    description = ("locations with local grids, scan-matched tracking, verified loop closures and a pose graph; "
                   "edges only where both grids are clear")
    Params = LocalGridParams

    def __init__(self, params=None, **overrides) -> None:
        super().__init__(params, **overrides)
        p = self.params
        self._n = 2 * int(math.ceil(p.grid_radius / p.resolution))
        self._mark = np.full((self._n, self._n), -1, np.int32)
        self._frame_id = 0
        self.locs: list[_Location] = []
        self.poses = np.zeros((0, 3))
        self.constraints: list[Constraint] = []
        self._links: set[tuple[int, int]] = set()
        self.cur = -1
        self.filter = self._new_filter()
        self._odom: np.ndarray | None = None
        self._t = 0.0
        self._recent: deque = deque(maxlen=max(self.params.carry_frames, 1))
        self._floor_z: float | None = None
        self._clear: tuple[np.ndarray, float] | None = None
        # (parent, child, xy in the parent's frame): vertices round a corner between two locations
        self.bridges: list[tuple[int, int, np.ndarray]] = []
        # the robot's positions in the current location's frame since it came there, and per
        # tracking link (parent, child) the way it drove, in the parent's frame, end to end
        self._trail: list[tuple[float, np.ndarray]] = []
        self.trails: dict[tuple[int, int], np.ndarray] = {}
        self._since_loop = 0
        self._chain_cache: tuple | None = None
        self._cov_cache: tuple | None = None
        # closures that disagreed with the pose graph: (location, target, z), each waiting for a second that agrees
        self._pending: deque = deque(maxlen=16)
        self._graph: TopoGraph | None = None
        self.stats = {"frames": 0, "tracked": 0, "loop_tries": 0, "loops": 0, "loops_dropped": 0, "switches": 0,
                      "bridges": 0, "global_tries": 0, "loops_global": 0, "loops_pending": 0, "loops_paired": 0,
                      # tracking's frames (a grid to match on, 10 points and more) with no usable match;
                      # with a poor fit and a good one all round (and of those fused); its good
                      # matches refused (and of those recovered); refused on a switch
                      "track_unmatched": 0, "track_lost": 0, "track_found": 0, "track_refused": 0,
                      "track_recovered": 0, "switch_refused": 0}

    def _new_filter(self) -> PoseFilter | ModeFilter:
        p = self.params
        biased = PoseFilter(motion_noise=p.motion_noise, turn_noise=p.turn_noise, bias_walk_v=p.bias_walk_v,
                            bias_walk_w=p.bias_walk_w)
        if p.steady_noise <= 0:
            return biased
        k = p.steady_noise
        steady = PoseFilter(motion_noise=p.motion_noise * k, turn_noise=p.turn_noise * k, bias_walk_v=0.0, bias_walk_w=0.0,
                            bias_v0=0.0, bias_w0=0.0, floor_xy=1e-3 * k, floor_yaw=5e-4 * k)
        return ModeFilter(biased, steady, p.mode_stay)

    @property
    def rel(self) -> np.ndarray:
        """(3,) the robot's pose in the current location's frame."""
        return self.filter.pose

    # --- frames --------------------------------------------------------------------------------
    def update(self, frame: MapperFrame) -> None:
        p = self.params
        x, y, yaw, z = frame.planar()
        odom = np.array([x, y, yaw])
        hits, ends, is_hit, is_ray = self._rays(frame)
        pts = thin(hits, p.match_spacing)
        self._graph = None
        self.stats["frames"] += 1
        if self._floor_z is None:
            self._floor_z = z
        if not self.locs:
            self._add_location(odom, frame.timestamp, None, None)
        else:
            self.filter.predict(between(self._odom, odom), frame.timestamp - self._t)
            self._track(self.cur, pts)
        self._odom = odom
        self._t = frame.timestamp
        self._trail.append((frame.timestamp, self.rel[:2].copy()))
        self._integrate(self.cur, self.rel, ends, is_hit, is_ray)
        if p.carry_frames:
            self._recent.append((self.cur, self.rel.copy(), ends, is_hit, is_ray))
        self._place(frame.timestamp, pts)

    def _rays(self, frame: MapperFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Robot-frame 2D obstacle points (K, 2); and ray ends (R, 2), whether each is a return, and
        whether its ray is free.

        A depth camera sees over low obstacles, so a ray to a far floor point says little about
        the band in between. As for a virtual laser scan, only the nearest return of each
        azimuth bin gets a free ray (or, in a bin without returns, the farthest floor point);
        every other return marks its own cell.
        """
        p = self.params
        pts = np.asarray(frame.points, np.float64)
        pts = pts[pts[:, 2] <= p.robot_height]
        hit = pts[:, 2] >= p.floor_clearance
        xy = pts[:, :2]
        r = np.hypot(xy[:, 0], xy[:, 1])
        far = r > p.max_range
        if far.any():
            xy = xy * np.where(far, p.max_range / np.maximum(r, 1e-12), 1.0)[:, None]
            hit &= ~far
            r = np.minimum(r, p.max_range)
        nb = _AZIMUTH_BINS
        b = np.minimum(((np.arctan2(xy[:, 1], xy[:, 0]) + np.pi) * (nb / (2 * np.pi))).astype(np.int64), nb - 1)
        # per bin: the nearest return, else the farthest free end
        key = np.where(hit, r, p.max_range + 1.0 + (p.max_range - r))
        order = np.lexsort((key, b))
        lead = np.ones(len(order), bool)
        lead[1:] = b[order][1:] != b[order][:-1]
        ray = np.zeros(len(xy), bool)
        ray[order[lead]] = True
        keep = hit | ray
        return xy[hit], xy[keep], hit[keep], ray[keep]

    # --- tracking ------------------------------------------------------------------------------
    def _field(self, i: int) -> np.ndarray:
        loc = self.locs[i]
        # the current grid changes every frame: its field is refreshed every few updates
        if loc.field is None or loc.grid.version - loc.field_version >= 3 or loc.grid.version < loc.field_version:
            p = self.params
            loc.field = distance_field(loc.grid.logodds, p.occupied_threshold, p.resolution, 1.0)
            loc.field_version = loc.grid.version
        return loc.field

    def _track(self, i: int, pts: np.ndarray, recover: bool = True) -> bool:
        """Match `pts` on location i's grid from the filter's pose and fuse the match; False when
        there is no usable match (the prediction stands). `recover`: a good match the filter
        refuses may be searched for again (`_recover`)."""
        p = self.params
        if len(pts) < 10 or self.locs[i].grid.version < 2:
            return False
        pred = self.filter.pose
        field = self._field(i)
        local = refine(field, pts, pred, p.resolution, 0.3, 12, _NO_PRIOR)
        pose, rms, cnt = local
        window = self._track_window()
        max_jump = p.track_max_jump
        rivals = []
        if window is not None:
            (pose, rms, cnt), rivals = self._track_search(field, pts, pred, window, (pose, rms, cnt))
            max_jump = max(max_jump, window[0] + 0.1)
        if recover and p.track_recover and cnt < _POOR * len(pts):
            # searched all round in heading (a pause's turn is what the model underestimates); a
            # fit good by a loop closure's inlier share is taken by recovery, with its rival test
            xy = (window or self._reach())[0]
            (found, rms2, cnt2), others = self._track_search(field, pts, pred, (xy, math.pi), (pose, rms, cnt))
            if cnt2 > cnt and self._usable(rms2, cnt2, len(pts), p.loop_min_inliers):
                self.stats["track_lost"] += 1
                cov = self._match_cov(field, pts, found, rms2, others)
                if self._recover(field, pts, pred, found, (found, rms2, cnt2), cov):
                    self.stats["track_found"] += 1
                    self.stats["tracked"] += 1
                    return True
        jump = math.hypot(pose[0] - pred[0], pose[1] - pred[1])
        turn = abs(wrap(pose[2] - pred[2]))
        if not self._usable(rms, cnt, len(pts)):
            self.stats["track_unmatched"] += 1
            return False
        cov = self._match_cov(field, pts, pose, rms, rivals)
        # a good fit beyond the window or the filter's gate: the prediction, or the match, is wrong
        if jump >= max_jump or turn >= 10 * p.track_max_jump or not self.filter.correct(pose, cov):
            if not recover:
                self.stats["switch_refused"] += 1
                return False
            self.stats["track_refused"] += 1
            if not self._recover(field, pts, pred, pose, local, cov):
                return False
            self.stats["track_recovered"] += 1
        self.stats["tracked"] += 1
        return True

    def _usable(self, rms: float, cnt: int, n: int, share: float = _MIN_INLIERS) -> bool:
        """Whether a fit with `cnt` of its `n` points inliers and inlier rms `rms` is a match: at
        least `share` of them inliers and the rms under `track_max_rms`."""
        return cnt >= share * n and rms < self.params.track_max_rms

    def _reach(self) -> tuple[float, float]:
        """The (xy, yaw) window Gauss-Newton reaches from a prediction (about 3 cells, the
        heading's swing at half the laser's range included)."""
        p = self.params
        return 3 * p.resolution, 3 * p.resolution / (0.5 * p.max_range)

    def _match_cov(self, field: np.ndarray, pts: np.ndarray, pose: np.ndarray, rms: float,
                   rivals: list) -> np.ndarray:
        """(3, 3) covariance of a match at `pose` with inlier rms `rms` (and, with `match_cov`,
        what its cost surface and `rivals`' poses show)."""
        p = self.params
        # a loose fit (sparse or noisy returns) is trusted less
        loose = max(1.0, rms / 0.03)
        cov = np.diag([p.match_noise_xy ** 2, p.match_noise_xy ** 2, p.match_noise_yaw ** 2]) * loose ** 2
        if p.match_cov:
            cov = cov + match_covariance(field, pts, pose, p.resolution, 3 * p.resolution, rivals)
        return cov

    def _recover(self, field: np.ndarray, pts: np.ndarray, pred: np.ndarray, pose: np.ndarray,
                 local: tuple, cov: np.ndarray) -> bool:
        """A match good by its own evidence (inliers, rms) that the filter's gate refused: the
        prediction was over-confident (an odometry error beyond its noise model, as a slip in a
        turn). The filter's covariance is widened by the measured innovation, the window that
        spans is searched again (from `local`, Gauss-Newton's fit from the prediction), and the
        fit the widened prediction supports is fused (with the refused match's covariance `cov`),
        unless another fit in that window, apart from it, scores `loop_ambiguity` of it (a
        corridor's or a repeated room's rival) or it is poor; else the filter stays as it was.
        True: fused."""
        p = self.params
        if not p.track_recover or p.track_sigmas <= 0:
            return False
        before = copy.deepcopy(self.filter)
        self.filter.widen(pose, min(p.track_sigmas, _RECOVER_SIGMAS))
        # where the widened prediction is within Gauss-Newton's reach (search_window's about 3
        # cells), a window of that reach: the refused match must lie inside it to be found again
        window = self._track_window() or self._reach()
        (fit, rms, cnt), others = self._track_search(field, pts, pred, window, local)
        apart = [o for o in others
                 if math.hypot(o[0] - fit[0], o[1] - fit[1]) >= _RIVAL_XY or abs(wrap(o[2] - fit[2])) >= _RIVAL_YAW]
        # the correlative search's score (mean likelihood of the points) of the fit and its rivals
        own, *theirs = scores(field, pts, np.array([fit, *apart]), res=p.resolution, sigma=0.1)
        rival = any(sc >= p.loop_ambiguity * own for sc in theirs)
        if rival or not self._usable(rms, cnt, len(pts)) or not self.filter.correct(fit, cov):
            self.filter = before
            return False
        return True

    def _track_window(self) -> tuple[float, float] | None:
        """The (xy, yaw) half-window the prediction's uncertainty spans (track_sigmas standard
        deviations), or None when Gauss-Newton from the prediction alone reaches that far."""
        p = self.params
        if p.track_sigmas <= 0:
            return None
        return search_window(self.filter.pose_cov, p.track_sigmas, p.resolution, 0.5 * p.max_range, p.grid_radius)

    def _track_search(self, field: np.ndarray, pts: np.ndarray, pred: np.ndarray, window: tuple[float, float],
                      local: tuple) -> tuple:
        """Correlative search over the window, Gauss-Newton from its best peaks; of those and of
        the local fit from the prediction, the most probable pose wins (returned with the other
        fits' poses, its rivals). Its log-probability: each
        point's squared distance to the nearest obstacle, one cell's size its standard deviation
        and truncated at three (an outlier costs no more), plus the prediction's Mahalanobis
        distance, so that the odometry decides what the scan leaves open (along a corridor)."""
        p = self.params
        step = 0.05 if window[0] <= 0.5 else 0.1
        yaw_step = max(step / (0.5 * p.max_range), 0.005)
        peaks = search(field, pts, pred, res=p.resolution, xy_window=window[0], yaw_window=window[1], xy_step=step,
                       yaw_step=yaw_step, sigma=max(0.1, step), peaks=3, separation=_RIVAL_XY,
                       yaw_separation=_RIVAL_YAW)
        # the prediction's density: each filter mode's Gaussian, weighed by the mode's probability
        modes = getattr(self.filter, "models", [self.filter])
        weights = getattr(self.filter, "mu", [1.0])
        terms = []
        for w, m in zip(weights, modes):
            cov = m.pose_cov + np.diag([1e-8, 1e-8, 1e-10])
            terms.append((m.pose.copy(), np.linalg.inv(cov), math.log(max(float(w), 1e-300))
                          - 0.5 * math.log(float(np.linalg.det(cov)))))
        sigma = p.resolution

        def cost(pose: np.ndarray) -> float:
            logs = []
            for mean, info, log_w in terms:
                d = pose - mean
                d[2] = wrap(d[2])
                logs.append(log_w - 0.5 * float(d @ info @ d))
            top = max(logs)
            prior = top + math.log(sum(math.exp(v - top) for v in logs))
            return fit_cost(field, pts, pose, p.resolution, 3 * sigma) / sigma ** 2 - 2 * prior

        fits = [local] + [refine(field, pts, start, p.resolution, 0.3, 12, _NO_PRIOR) for start, _ in peaks]
        costs = [cost(f[0]) for f in fits]
        k = int(np.argmin(costs))
        return fits[k], [f[0] for i, f in enumerate(fits) if i != k]

    def _integrate(self, i: int, rel: np.ndarray, ends: np.ndarray, is_hit: np.ndarray, is_ray: np.ndarray) -> None:
        self._frame_id += 1
        self.locs[i].grid.integrate(self._mark, self._frame_id, rel, ends, is_hit, is_ray, self.params.robot_radius)

    # --- locations -----------------------------------------------------------------------------
    def _add_location(self, pose: np.ndarray, t: float, parent: int | None, rel: np.ndarray | None,
                      cov: np.ndarray | None = None) -> int:
        p = self.params
        grid = LocalGrid(self._n, p.resolution)
        if parent is not None and p.carry_scale > 0:
            grid.carry_from(self.locs[parent].grid, rel, p.carry_scale)
        self.locs.append(_Location(grid, t))
        self.poses = np.vstack([self.poses, pose[None]])
        i = len(self.locs) - 1
        # the latest frames, moved into the new frame exactly (resampling a grid would blur it)
        for k, rel_k, ends, is_hit, is_ray in self._recent:
            self._integrate(i, between(pose, compose(self.poses[k], rel_k)), ends, is_hit, is_ray)
        if parent is not None:
            d = float(np.hypot(rel[0], rel[1]))
            sxy, syaw = 0.01 + 0.02 * d, 0.002 + 0.005 * d
            if cov is None:
                full = None
            elif p.match_cov:
                # the tracked pose's own uncertainty in the parent's frame (the filter's), over a floor
                full = cov + np.diag([0.01 ** 2, 0.01 ** 2, 0.002 ** 2])
            else:
                # the fixed share, and what the pose's uncertainty grew by on odometry alone
                full = np.diag([sxy ** 2, sxy ** 2, syaw ** 2]) + cov
            self._constrain(parent, i, rel, sxy, syaw, loop=False, cov=full)
        self.cur = i
        self._clear = None
        return i

    def _constrain(self, i: int, j: int, z: np.ndarray, sxy: float, syaw: float, *, loop: bool,
                   cov: np.ndarray | None = None) -> None:
        self.constraints.append(Constraint(i, j, np.asarray(z, np.float64).copy(), sxy, syaw, loop, cov))
        self._links.add((min(i, j), max(i, j)))

    def _chain(self, source: int) -> np.ndarray:
        """(N,) length of the shortest constraint chain from `source` to each location, m."""
        key = (source, len(self.constraints), len(self.locs))
        if self._chain_cache is None or self._chain_cache[0] != key:
            self._chain_cache = (key, *chain_tree(len(self.locs), self.constraints, source))
        return self._chain_cache[1]

    def _covariance(self, source: int) -> np.ndarray:
        """(N, 3, 3) covariance of each location's pose in `source`'s frame along its shortest chain."""
        key = (source, len(self.constraints), len(self.locs))
        if self._cov_cache is None or self._cov_cache[0] != key:
            self._chain(source)
            _, dist, pred = self._chain_cache
            self._cov_cache = (key, chain_covariance(self.poses, self.constraints, source, dist, pred))
        return self._cov_cache[1]

    def _place(self, t: float, pts: np.ndarray) -> None:
        """Stay, switch to a nearby location, close a loop, or make a new location."""
        p = self.params
        rel = self.rel
        d_cur = math.hypot(rel[0], rel[1])
        clear = d_cur < p.min_spacing or self._clear_to(self.cur, rel)
        if clear:
            self._clear = (rel.copy(), t, self._link_cov())
        self._since_loop += 1
        need_new = d_cur >= p.spacing or not clear
        if d_cur < 0.5 * p.spacing and not need_new:
            return
        robot = compose(self.poses[self.cur], rel)
        dist = np.hypot(self.poses[:, 0] - robot[0], self.poses[:, 1] - robot[1])
        dist[self.cur] = np.inf
        chain = self._chain(self.cur)
        # a location joined by a short chain is switched to when nearer than the current one
        trusted = np.flatnonzero((chain <= p.trust_chain) & (dist < min(d_cur - 0.1 * p.spacing, p.spacing)))
        # nearest first, and only to a location with a clear way to the robot (else a new location
        # made from there would have no edge back)
        for j in trusted[np.argsort(dist[trusted], kind="stable")].tolist():
            if self._clear_to(j, between(self.poses[j], robot)):
                self._switch(j, pts)
                return
        if not need_new and self._since_loop < p.loop_every:
            return
        self._since_loop = 0
        if self._close_loop(robot, chain, dist, need_new):
            return
        if need_new:
            self._new_from(t)

    def _clear_to(self, i: int, rel: np.ndarray) -> bool:
        """Whether the straight way from location i to `rel` keeps the robot's clearance in i's grid."""
        return self._clear_between(i, np.zeros(2), rel[:2])

    def _clear_between(self, i: int, a: np.ndarray, b: np.ndarray) -> bool:
        p = self.params
        g = self.locs[i].grid
        h = g.n / 2.0
        r = 1.0 / p.resolution
        blocked, _ = segment_check(g.logodds, a[0] * r + h, a[1] * r + h, b[0] * r + h, b[1] * r + h,
                                   p.robot_radius * r, p.occupied_threshold, p.free_threshold)
        return not blocked

    def _bridge(self, i: int, rel: np.ndarray) -> np.ndarray | None:
        """A point of location i's grid with a clear straight way both to i and to `rel` (the robot
        went round a corner between two frames: sparse scans), the shortest such detour; or None."""
        p = self.params
        d = math.hypot(rel[0], rel[1])
        step = max(2 * p.resolution, 0.1)
        k = int(math.ceil(d / step))
        # a lattice around the way, laid out with the robot along +x at distance d, then rotated
        u, v = np.meshgrid(np.arange(-k, 2 * k + 1) * step, np.arange(-k, k + 1) * step, indexing="ij")
        u, v = u.ravel(), v.ravel()
        c, s = rel[0] / max(d, 1e-9), rel[1] / max(d, 1e-9)
        pts = np.column_stack([c * u - s * v, s * u + c * v])
        cost = np.hypot(pts[:, 0], pts[:, 1]) + np.hypot(pts[:, 0] - rel[0], pts[:, 1] - rel[1])
        for q in np.argsort(cost, kind="stable")[:400]:
            pt = pts[q]
            if self._clear_between(i, np.zeros(2), pt) and self._clear_between(i, pt, rel[:2]):
                return pt
        return None

    def _trail_to(self, last: np.ndarray, end: np.ndarray, t_end: float) -> np.ndarray:
        """(K, 2) the way from the current location's centre along the robot's trail up to time
        `t_end`, then to `last` and `end` (current frame)."""
        pts = [np.zeros(2)] + [xy for t, xy in self._trail if t <= t_end] + [np.asarray(last), np.asarray(end)]
        keep = [q for k, q in enumerate(pts) if k == 0 or np.hypot(*(q - pts[k - 1])) > 1e-6]
        return np.array(keep, np.float64)

    def _switch(self, j: int, pts: np.ndarray) -> None:
        """Attach to location j (joined by a short chain), refining the pose on j's grid."""
        old = self.rel.copy()
        self.filter.reframe(between(self.poses[self.cur], self.poses[j]))
        # no recovery: here the prediction is the pose graph's, whose errors loop closure corrects
        self._track(j, pts, recover=False)
        key = (min(self.cur, j), max(self.cur, j))
        if key not in self._links:
            z = compose(old, inverse(self.rel))
            d = float(np.hypot(z[0], z[1]))
            self._constrain(self.cur, j, z, 0.02 + 0.02 * d, 0.005 + 0.005 * d, loop=False)
            # on to j's centre: the way from the robot to it was found clear in j's grid
            self.trails[(self.cur, j)] = self._trail_to(old[:2], z[:2], self._t)
        self.cur = j
        self._clear = None
        self._trail = [(self._t, self.rel[:2].copy())]
        self.stats["switches"] += 1

    def _link_cov(self) -> np.ndarray | None:
        """What a new location's link takes beyond its fixed share of the link's length: with
        `match_cov` the tracked pose's covariance (the filter's); else what the filter's covariance
        grew by since its last match (None where nothing), so that a link made from an untracked
        pose (odometry alone, as across a gap in the scans) is not claimed as certain as a tracked
        one. It is wider than the model's uncertainty of the link alone (each link of a run
        without matches takes all the growth again): measured, that suits the logs' pauses better
        (docs/localgrid.md, "When the prediction is wrong")."""
        if self.params.match_cov:
            return self.filter.pose_cov.copy()
        grown = self.filter.grown
        if not grown.any():
            return None
        # the growth's positive part (the prediction also turns the old uncertainty)
        w, v = np.linalg.eigh(0.5 * (grown + grown.T))
        return (v * np.maximum(w, 0.0)) @ v.T

    def _new_from(self, t: float) -> None:
        """A new location at the last pose with a clear way back to the current one."""
        p = self.params
        rel_c, t_c, cov_c = self._clear if self._clear is not None else (self.rel.copy(), t, self._link_cov())
        if math.hypot(rel_c[0], rel_c[1]) < p.min_spacing:
            rel_c, t_c, cov_c = self.rel.copy(), t, self._link_cov()
        parent = self.cur
        bridge = None if self._clear_to(parent, rel_c) else self._bridge(parent, rel_c)
        pose = compose(self.poses[parent], rel_c)
        trail = self._trail
        self.trails[(parent, len(self.locs))] = self._trail_to(rel_c[:2], rel_c[:2], t_c)
        child = self._add_location(pose, t_c, parent, rel_c, cov_c)
        back = inverse(rel_c)
        self._trail = [(t, transform(back, xy[None])[0]) for t, xy in trail if t > t_c]
        if bridge is not None:
            self.bridges.append((parent, child, bridge))
            self.stats["bridges"] += 1
        self.filter.reframe(rel_c)

    # --- loop closure --------------------------------------------------------------------------
    def _descriptor(self, i: int) -> np.ndarray:
        loc = self.locs[i]
        if loc.desc is None or loc.desc_version != loc.grid.version:
            loc.desc = descriptor(loc.grid, np.zeros(3), self.params.occupied_threshold, 0.9 * self.params.grid_radius)
            loc.desc_version = loc.grid.version
        return loc.desc

    def _close_loop(self, robot: np.ndarray, chain: np.ndarray, dist: np.ndarray, need_new: bool) -> bool:
        """Look for a known location the robot is back at: first inside the region the pose graph's
        uncertainty allows, then (before a new location is made) anywhere, by place descriptor."""
        p = self.params
        if p.loop_candidates == 0:
            return False
        cov = self._covariance(self.cur)
        # the robot's position in a candidate's frame is uncertain by the candidate's position, and
        # by its heading times the lever from it to the robot
        with np.errstate(invalid="ignore"):
            sxy = np.sqrt(np.maximum(cov[:, 0, 0], cov[:, 1, 1]) + cov[:, 2, 2] * dist ** 2)
            syaw = np.sqrt(cov[:, 2, 2])
        gate = np.minimum(np.maximum(p.loop_gate + p.loop_gate_rate * chain, p.loop_sigmas * sxy), p.loop_gate_max)
        yaw_gate = np.minimum(np.maximum(0.1 + p.loop_yaw_rate * chain, p.loop_sigmas * syaw), 0.6)
        reach = p.spacing if need_new else 0.5 * p.spacing
        far = (chain > p.trust_chain) & np.isfinite(chain)
        cand = np.flatnonzero(far & (dist <= gate + reach))
        query = descriptor(self.locs[self.cur].grid, self.rel, p.occupied_threshold, 0.9 * p.grid_radius)
        sharp = functools.cache(self._recent_scans)  # built only if a candidate is verified
        if len(cand):
            sim = np.array([similarity(query, self._descriptor(int(j))) for j in cand])
            for j in cand[np.argsort(-sim, kind="stable")][:p.loop_candidates].tolist():
                self.stats["loop_tries"] += 1
                found = verify_near(self.locs[self.cur].grid, self._field(self.cur), self.rel, self.locs[j].grid,
                                    self._field(j), between(self.poses[j], robot), float(gate[j]), float(yaw_gate[j]),
                                    p, sharp())
                if found is not None and self._take_loop(j, found[0], found[1], cov[j], wait=found[2]):
                    return True
        if not need_new or p.loop_global == 0:
            return False
        # global place recognition: every location the search region left out, by descriptor
        rest = np.flatnonzero(far & ~(dist <= gate + reach))
        if len(rest) == 0:
            return False
        scored = [(*best_rotation(query, self._descriptor(int(j))), int(j)) for j in rest]
        scored = sorted((t for t in scored if t[0] >= p.loop_global_similarity), key=lambda t: -t[0])
        window = p.loop_global_window
        for _, yaw, j in scored[:p.loop_global]:
            self.stats["global_tries"] += 1
            found = verify(self.locs[self.cur].grid, self._field(self.cur), self.rel, self.locs[j].grid, self._field(j),
                           np.array([0.0, 0.0, yaw]), window, 2 * 2 * math.pi / 60, p, sharp())
            if found is not None and self._take_loop(j, *found, cov[j], global_=True):
                return True
        return False

    def _recent_scans(self) -> tuple[LocalGrid, np.ndarray] | None:
        """A grid of only the latest frames made at the current location, and its distance field
        (None with `loop_recent_scans` off or no such frame)."""
        p = self.params
        if not p.loop_recent_scans:
            return None
        frames = [(rel, ends, hit, ray) for k, rel, ends, hit, ray in self._recent if k == self.cur]
        if not frames:
            return None
        g = recent_grid(self._n, p.resolution, frames, p.robot_radius)
        return g, distance_field(g.logodds, p.occupied_threshold, p.resolution, 1.0)

    def _take_loop(self, j: int, rel_j: np.ndarray, match_cov: np.ndarray, cov_j: np.ndarray,
                   global_: bool = False, wait: bool = False) -> bool:
        """Use a verified match of the robot in location j's frame (`match_cov` its covariance): at
        once when the pose graph's prediction agrees with it (and not `wait`: a match beyond the
        search window), else only once a second match agrees with it (pairwise consistency), and
        in both cases only if the optimised graph agrees with it."""
        p = self.params
        z = compose(self.rel, inverse(rel_j))
        pred = between(self.poses[self.cur], self.poses[j])
        z_cov = np.diag([0.05 ** 2, 0.05 ** 2, 0.02 ** 2])
        if p.match_cov:
            # the match's own uncertainty, as that of j's pose seen from the robot, in the current frame
            z_cov = z_cov + rotate_covariance(inverse_covariance(rel_j, match_cov), self.rel[2])
        if not wait and self._agrees(between(pred, z), cov_j + z_cov + self.filter.pose_cov):
            added = [(self.cur, j, z, z_cov)]
        else:
            partner = self._partner(self.cur, j, z)
            if partner is None:
                self._pending.append((self.cur, j, z, z_cov))
                self.stats["loops_pending"] += 1
                return False
            added = [partner, (self.cur, j, z, z_cov)]
        if not self._accept_loop(added):
            return False
        if len(added) > 1:
            # by identity: == on the tuples would compare their arrays (two may wait for one pair)
            del self._pending[next(k for k, q in enumerate(self._pending) if q is added[0])]
            self.stats["loops_paired"] += 1
        self.cur = j
        self.filter.reset(rel_j, p.match_noise_xy, p.match_noise_yaw)
        self._clear = None
        self._trail = [(self._t, rel_j[:2].copy())]
        self.stats["loops"] += 1
        self.stats["loops_global"] += int(global_)
        return True

    def _agrees(self, err: np.ndarray, cov: np.ndarray) -> bool:
        """Whether a relative-pose error lies within loop_consistency standard deviations of `cov`."""
        if not np.all(np.isfinite(cov)):
            return False
        e = np.array([err[0], err[1], wrap(err[2])])
        d2 = float(e @ np.linalg.solve(cov + np.eye(3) * 1e-9, e))
        return d2 <= 3 * self.params.loop_consistency ** 2

    def _partner(self, c: int, d: int, z_cd: np.ndarray):
        """A waiting closure (a, b, z_ab) that agrees with the new one c -> d: the cycle a -> b (its
        match), b -> d (the map), d -> c (the new match), c -> a (the map) comes back to where it
        began, within the chains' uncertainty."""
        cov_c = self._covariance(c)
        for q in reversed(self._pending):
            a, b, z_ab, cov_ab = q
            if a == c or b == d:
                continue
            cycle = compose(compose(compose(z_ab, between(self.poses[b], self.poses[d])), inverse(z_cd)),
                            between(self.poses[c], self.poses[a]))
            cov_bd = self._covariance(b)[d]
            self._cov_cache = None  # the cache is kept for the current location
            noise = 2 * np.diag([0.05 ** 2, 0.05 ** 2, 0.02 ** 2])
            # the map's b-d link is old and well closed or short; the recent a-c chain carries the drift
            if self._agrees(cycle, cov_c[a] + cov_bd + noise):
                return q  # the waiting tuple itself: it is removed by identity
        return None

    def _accept_loop(self, closures: list) -> bool:
        """Add the closures (location, target, z), optimise, and keep them only when the optimum
        agrees with each."""
        p = self.params
        before = self.poses.copy()
        n_before = len(self.constraints)
        links_before = set(self._links)
        for i, j, z, cov in closures:
            self._constrain(i, j, z, 0.05, 0.02, loop=True, cov=cov)
        poses, err = optimize(self.poses, self.constraints, iterations=20)
        if err[n_before:].max() > p.loop_max_error:
            del self.constraints[n_before:]
            self._links = links_before
            self.poses = before
            self.stats["loops_dropped"] += 1
            return False
        self.poses = poses
        return True

    # --- graph ---------------------------------------------------------------------------------
    def graph(self) -> TopoGraph:
        if self._graph is None:
            self._graph = self._build_graph()
        return self._graph

    def _build_graph(self) -> TopoGraph:
        meta = {"method": self.name, "stats": dict(self.stats), "constraints": len(self.constraints),
                "loop_closures": sum(c.loop for c in self.constraints)}
        return build_graph(self.poses, [loc.t for loc in self.locs], [loc.grid for loc in self.locs], self._field,
                           self.constraints, self._floor_z or 0.0, self.params, meta, self.bridges,
                           self.trails)
