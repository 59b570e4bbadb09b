"""Loop-closure candidates and their geometric verification for the `localgrid` mapper.

A candidate location is ranked by a polar place descriptor of the grids (Scan Context style:
occupied polar bins, compared under every rotation), then verified: the obstacles the current
grid holds around the robot are searched for in the candidate's grid (a correlative search over
the window the drift allows, then Gauss-Newton from each peak and from the pose the map
predicts), and the best pose is accepted only when it covers enough of the points, puts almost
none in space the candidate saw free, has no rival pose in the window that fits as well, and
puts almost none of the candidate's obstacles in space the current grid saw free.

The current grid holds scans integrated over many metres of tracking, so its walls are smeared
by the tracker's drift; judged by it, a right match puts smeared wall in the target's free
space. So a match is also judged on sharper evidence where there is enough of it: the scans the
robot made at the current location (`recent_grid`), each with the pose its own match against
this location's grid gave, so their errors do not add up. Their points are refined from the
match found on the whole grid (the search, and the test for rivals, stay on the grid: more
points, more context), and the match is consistent when the grid or these scans show no
contradiction either way (the grid may be smeared; a few scans may see a door the target saw
closed). The pose stays the grid's match: a few scans, refined without the grid's context, may
turn it (by 0.05-0.09 rad on the real logs).

Inside the pose graph's search region (`verify_near`), a match that passes every check but lies
beyond the window (capped at `loop_gate_max` where the graph's uncertainty is larger) is not
refused: it is handed back to wait for a second closure that agrees with it (pairwise
consistency in the mapper), as a match found by place recognition far from the prediction is.
"""

from __future__ import annotations

import math

import numpy as np

from .grid import MISS, LocalGrid, polar_descriptor
from .matching import match_covariance, refine, search, stats
from .pose_graph import compose, inverse, transform, wrap

RINGS, SECTORS = 10, 60
_NO_PRIOR = np.zeros(3)
_MIN_POINTS = 30          # fewer obstacle points than this are too little to match or judge


def recent_grid(n: int, resolution: float, frames, foot_radius: float) -> LocalGrid:
    """An n x n grid of only `frames`: (rel, ends, is_hit, is_ray) each, the robot's pose in the
    grid's frame and its rays (robot frame), integrated as the mapper integrates a frame;
    `foot_radius` metres around each pose are free."""
    g = LocalGrid(n, resolution)
    mark = np.full((n, n), -1, np.int32)
    for k, (rel, ends, is_hit, is_ray) in enumerate(frames):
        g.integrate(mark, k, rel, ends, is_hit, is_ray, foot_radius)
    return g


def descriptor(grid: LocalGrid, pose: np.ndarray, occupied: float, radius: float) -> np.ndarray:
    """(RINGS, SECTORS) occupancy of polar bins around `pose` (in the grid's frame), sectors from its heading."""
    c = grid.to_cells(pose[None, :2])[0]
    return polar_descriptor(grid.logodds, occupied, float(c[0]), float(c[1]), float(pose[2]), RINGS, SECTORS,
                            radius / grid.resolution)


def similarity(a: np.ndarray, b: np.ndarray) -> float:
    """Best cosine similarity of two polar descriptors over sector shifts (rotations)."""
    return best_rotation(a, b)[0]


def best_rotation(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """(similarity, yaw): the best cosine similarity of descriptors `a` (the query) and `b` over
    sector shifts, and the heading of a's pose in b's frame that the best shift implies."""
    na, nb = float(a.sum()), float(b.sum())
    if na == 0 or nb == 0:
        return 0.0, 0.0
    fa, fb = np.fft.rfft(a, axis=1), np.fft.rfft(b, axis=1)
    corr = np.fft.irfft((fa * np.conj(fb)).sum(axis=0), n=a.shape[1])
    k = int(np.argmax(corr))
    # a[n + k] = b[n]: a's sectors start k sectors after b's, turned the other way
    return float(corr[k] / math.sqrt(na * nb)), float(wrap(-k * 2 * math.pi / a.shape[1]))


def _points(grid: LocalGrid, rel: np.ndarray, p) -> np.ndarray:
    """(K, 2) the grid's obstacle points within 0.8 of its radius of the robot, in the robot's frame."""
    src = transform(inverse(rel), grid.obstacle_points(p.occupied_threshold, p.match_spacing))
    return src[np.hypot(src[:, 0], src[:, 1]) < p.grid_radius * 0.8]


def _back(cur: LocalGrid, cur_field: np.ndarray, rel: np.ndarray, tgt: LocalGrid, pose: np.ndarray, p,
          free: float) -> float:
    """The share of the target's obstacles near the robot (moved by `pose`, the robot in the
    target's frame) that land in space the current grid saw free (log-odds below `free`)."""
    back = transform(compose(rel, inverse(pose)), tgt.obstacle_points(p.occupied_threshold, p.match_spacing))
    back = back[np.hypot(back[:, 0] - rel[0], back[:, 1] - rel[1]) < p.grid_radius * 0.8]
    if not len(back):
        return 0.0
    seen_b, _, bad_b = stats(cur.logodds, cur_field, back, np.zeros(3), p.resolution, 0.1, p.occupied_threshold, free)
    return bad_b / seen_b if seen_b else 0.0


def measure(cur: LocalGrid, cur_field: np.ndarray, rel: np.ndarray, tgt: LocalGrid, tgt_field: np.ndarray,
            center: np.ndarray, gate: float, yaw_gate: float, p, sharp: tuple | None = None) -> dict | None:
    """The best pose of the robot in the target grid's frame, and what verification judges it by;
    None when the current grid holds too little to match.

    rel: the robot's pose in the current grid's frame; center: where the map puts the robot in the
    target's frame; gate, yaw_gate: the search window (m, rad); p: the mapper's parameters;
    sharp: (grid, field) of the scans made at the current location (`recent_grid`, same frame
    as `cur`), or None.
    Returns {pose, cov, overlap, inliers, contradiction, back, rival, outside, recent}: the
    pose and its covariance from the match's cost surface (`match_covariance`, the other fits its
    rivals; None unless `match_cov`);
    shares of the points on observed cells, of those on obstacles, in space seen free; the share
    of the target's obstacles in space the current grid saw free; the best rival pose's fit
    relative to the best (0 when none is far enough to be a rival); whether the pose left the window.
    recent: None, or where `sharp` holds at least 30 points, the same judged on them, refined
    from the pose to where they fit best: {overlap, inliers} (the lesser of the grid's and
    theirs), {contradiction, back} (theirs; a cell one of their rays crossed counts as seen
    free: they are few), and `moved`, whether the refinement went as far as a rival would be
    (then the two do not agree).
    """
    radius = p.grid_radius * 0.8
    # what the current grid holds around the robot, in the robot's frame
    src = _points(cur, rel, p)
    if len(src) < _MIN_POINTS:
        return None
    if len(src) > 800:
        src = src[np.linspace(0, len(src) - 1, 800).astype(int)]
    # coarser steps (and a smoother likelihood) for wider windows; the refinement recovers the detail
    step = 0.05 if gate <= 0.6 else 0.1 if gate <= 2.0 else 0.2
    coarse = src if len(src) <= 400 else src[np.linspace(0, len(src) - 1, 400).astype(int)]
    peaks = search(tgt_field, coarse, center, res=p.resolution, xy_window=gate, yaw_window=yaw_gate, xy_step=step,
                   yaw_step=math.radians(1.5 if step < 0.2 else 2.5), sigma=max(0.1, step), peaks=5,
                   separation=0.5, yaw_separation=math.radians(10))
    scored = []
    # the pose the map predicts is always a hypothesis: in a repeated structure it is the rival
    # that tells a unique match from a periodic one
    for start in [center] + [pk for pk, _ in peaks]:
        pose, _, _ = refine(tgt_field, src, start, p.resolution, 0.25, 15, _NO_PRIOR)
        seen, inl, bad = stats(tgt.logodds, tgt_field, src, pose, p.resolution, 0.1, p.occupied_threshold,
                               p.free_threshold)
        scored.append((inl, seen, bad, pose))
    scored.sort(key=lambda s: -s[0])
    inl, seen, bad, pose = scored[0]
    n = len(src)
    rival = 0.0
    for inl2, seen2, _, pose2 in scored[1:]:
        if math.hypot(pose2[0] - pose[0], pose2[1] - pose[1]) > 0.4 or abs(wrap(pose2[2] - pose[2])) > math.radians(8):
            # as many matching points, or a part that overlaps less but matches as well
            share = inl2 / max(inl, 1)
            if seen2 >= p.loop_min_overlap * n:
                share = max(share, (inl2 / seen2) / max(inl / max(seen, 1), 1e-9))
            rival = max(rival, share)
    overlap, inliers = seen / n, inl / max(seen, 1)
    recent = None
    pts = _points(sharp[0], rel, p) if sharp is not None else src[:0]
    if len(pts) >= _MIN_POINTS:
        # the recent scans where they fit best near the grid's match (which the smear may have
        # pulled a little), judged there
        judged, _, _ = refine(tgt_field, pts, pose, p.resolution, 0.25, 15, _NO_PRIOR)
        seen_s, inl_s, bad_s = stats(tgt.logodds, tgt_field, pts, judged, p.resolution, 0.1, p.occupied_threshold,
                                     p.free_threshold)
        recent = {"overlap": min(overlap, seen_s / len(pts)), "inliers": min(inliers, inl_s / max(seen_s, 1)),
                  "contradiction": bad_s / max(seen_s, 1), "back": _back(*sharp, rel, tgt, judged, p, 0.5 * MISS),
                  "moved": bool(math.hypot(judged[0] - pose[0], judged[1] - pose[1]) > 0.4
                                or abs(wrap(judged[2] - pose[2])) > math.radians(8))}
    # the other way round: the target's obstacles must not fall where the current grid saw free space
    back_bad = _back(cur, cur_field, rel, tgt, pose, p, p.free_threshold)
    pose = pose.copy()
    pose[2] = wrap(pose[2])
    cov = (match_covariance(tgt_field, src, pose, p.resolution, 3 * p.resolution, [s[3] for s in scored[1:]])
           if p.match_cov else None)
    outside = bool(math.hypot(pose[0] - center[0], pose[1] - center[1]) > gate + 0.2
                   or abs(wrap(pose[2] - center[2])) > yaw_gate + 0.05)
    return {"pose": pose, "cov": cov, "overlap": overlap, "inliers": inliers, "contradiction": bad / max(seen, 1),
            "back": back_bad, "rival": rival, "outside": outside, "recent": recent}


def _consistent(m: dict, p) -> bool:
    """Enough overlap and inliers, almost no contradiction either way. The other way round is
    allowed twice the contradiction: furniture seen from another place often looks different (a
    table's legs from afar, its top from near)."""
    return bool(m["overlap"] >= p.loop_min_overlap and m["inliers"] >= p.loop_min_inliers
                and m["contradiction"] <= p.loop_max_contradiction and m["back"] <= 2 * p.loop_max_contradiction)


def accepted(m: dict | None, p) -> bool:
    """Whether a measured match passes verification (see `measure`): inside the window, no rival,
    and consistent as the grid sees it or as the recent scans see it (where the refinement on
    them stayed as near the pose as a rival may come)."""
    if m is None or m["outside"] or m["rival"] >= p.loop_ambiguity:
        return False
    recent = m.get("recent")
    return _consistent(m, p) or (recent is not None and not recent["moved"] and _consistent(recent, p))


def verify(cur: LocalGrid, cur_field: np.ndarray, rel: np.ndarray, tgt: LocalGrid, tgt_field: np.ndarray,
           center: np.ndarray, gate: float, yaw_gate: float, p,
           sharp: tuple | None = None) -> tuple[np.ndarray, np.ndarray] | None:
    """The robot's pose in the target grid's frame and its covariance when the current grid
    matches it uniquely, else None (`sharp` as in `measure`)."""
    m = measure(cur, cur_field, rel, tgt, tgt_field, center, gate, yaw_gate, p, sharp)
    return (m["pose"], m["cov"]) if accepted(m, p) else None


def verify_near(cur: LocalGrid, cur_field: np.ndarray, rel: np.ndarray, tgt: LocalGrid, tgt_field: np.ndarray,
                center: np.ndarray, gate: float, yaw_gate: float, p,
                sharp: tuple | None = None) -> tuple[np.ndarray, np.ndarray, bool] | None:
    """`verify` for a candidate inside the pose graph's search region: (pose, covariance, wait),
    else None. wait is True for a match that passes every check but lies beyond the window: the
    window is where the prediction puts the robot (capped), so such a match is not used on its own
    but only once a second closure agrees with it."""
    m = measure(cur, cur_field, rel, tgt, tgt_field, center, gate, yaw_gate, p, sharp)
    if accepted(m, p):
        return m["pose"], m["cov"], False
    if m is not None and m["outside"] and accepted({**m, "outside": False}, p):
        return m["pose"], m["cov"], True
    return None
