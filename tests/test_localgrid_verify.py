"""`localgrid` loop-closure verification on a grid smeared by tracking drift: the scans made at the
current location (each with its own sharp pose) judge free space where the smeared grid cannot,
and a wrong place is still refused; inside the search region, a match beyond the window waits for
a second closure instead of being refused."""

from __future__ import annotations

import math

import numpy as np

from topoeval.mappers.localgrid.loop_closure import accepted, measure, recent_grid
from topoeval.mappers.localgrid.mapper import LocalGridParams
from topoeval.mappers.localgrid.matching import distance_field

P = LocalGridParams()
N = 2 * int(math.ceil(P.grid_radius / P.resolution))


def _walls(stub: bool = True, partition: bool = False) -> np.ndarray:
    """(N, N) bool truth of a 6 x 5 m room around the origin (cells as the local grids'), a box in
    its south-west and, with `stub`, a wall from its north side down to y = 0.5 m at x = 1.5 m;
    with `partition`, one at x = 2 m from the south side up to y = 1.5 m."""
    res, h = P.resolution, N / 2
    occ = np.zeros((N, N), bool)

    def box(x0, x1, y0, y1):
        occ[int(round(y0 / res + h)):int(round(y1 / res + h)), int(round(x0 / res + h)):int(round(x1 / res + h))] = True

    box(-3.1, 3.1, -2.6, -2.5)
    box(-3.1, 3.1, 2.5, 2.6)
    box(-3.1, -3.0, -2.6, 2.6)
    box(3.0, 3.1, -2.6, 2.6)
    box(-1.7, -1.3, -1.2, -0.8)
    if stub:
        box(1.5, 1.6, 0.5, 2.5)
    if partition:
        box(2.0, 2.1, -2.5, 1.5)
    return occ


def _scan(occ: np.ndarray, pose, fov: float = math.pi, beams: int = 181):
    """A laser scan of `occ` from `pose` (x, y, yaw): (ends (K, 2) in the robot's frame, is_hit,
    is_ray), rays marched in 1 cm steps up to the mapper's range."""
    res, h = P.resolution, N / 2
    ends, hit = [], []
    for a in np.linspace(-fov / 2, fov / 2, beams):
        d, got = 0.0, False
        while d < P.max_range:
            d += 0.01
            x = pose[0] + d * math.cos(pose[2] + a)
            y = pose[1] + d * math.sin(pose[2] + a)
            if occ[int(math.floor(y / res + h)), int(math.floor(x / res + h))]:
                got = True
                break
        ends.append((d * math.cos(a), d * math.sin(a)))
        hit.append(got)
    k = len(ends)
    return np.array(ends), np.array(hit), np.ones(k, bool)


def _grid(frames):
    """A grid of `frames` (truth pose, integrated at pose, fov) and its distance field."""
    g = recent_grid(N, P.resolution, [(np.array(at), *_scan(occ, truth, fov)) for occ, truth, at, fov in frames],
                    P.robot_radius)
    return g, distance_field(g.logodds, P.occupied_threshold, P.resolution, 1.0)


def _smeared():
    """The room as a location's grid holds it after drift: full turns seen from the origin and
    from 1 m west of it, integrated with headings 0.05 rad too far either way (as a tracker
    that drifts while the grid accumulates scans leaves them)."""
    occ = _walls()
    return _grid([(occ, (0.0, 0.0, 0.0), (0.0, 0.0, 0.05), 2 * math.pi),
                  (occ, (-1.0, 0.0, 0.0), (-1.0, 0.0, -0.05), 2 * math.pi)])


def _target(stub: bool = True, partition: bool = False):
    """The target location's grid: the room seen sharply from three places."""
    occ = _walls(stub, partition)
    return _grid([(occ, xy + (0.0,), xy + (0.0,), 2 * math.pi) for xy in ((0.0, 0.0), (-1.5, 1.0), (1.0, -1.0))])


def _measure(target, sharp):
    rel = np.zeros(3)
    return measure(*_smeared(), rel, *target, rel.copy(), 0.5, 0.1, P, sharp)


def test_recent_grid_holds_one_scan_sharp():
    occ = _walls()
    g, _ = _grid([(occ, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), math.pi)])
    h, res = N / 2, P.resolution
    cell = lambda x, y: g.logodds[int(math.floor(y / res + h)), int(math.floor(x / res + h))]
    assert cell(3.02, 0.0) > P.occupied_threshold       # the east wall, straight ahead
    assert -0.5 < cell(1.0, 0.0) < 0                     # the ray to it: one pass
    assert cell(-1.0, 0.0) == 0.0                        # behind the 180-degree laser: unseen
    assert g.version == 1


def test_a_right_match_on_a_smeared_grid_is_accepted_by_the_recent_scan():
    target = _target()
    sharp = _grid([(_walls(), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), math.pi)])
    m = _measure(target, sharp)
    # the smeared grid puts its doubled walls in the target's free space: refused on it alone
    assert m["contradiction"] > P.loop_max_contradiction
    assert not accepted(_measure(target, None), P)
    # the scan made here fits sharply: no contradiction either way, the same pose
    r = m["recent"]
    assert r is not None and not r["moved"]
    assert r["contradiction"] <= P.loop_max_contradiction and r["back"] <= 2 * P.loop_max_contradiction
    assert accepted(m, P)
    assert math.hypot(m["pose"][0], m["pose"][1]) < 0.1 and abs(m["pose"][2]) < 0.05


def test_a_wrong_place_is_refused_by_the_recent_scan_too():
    """The target has no stub wall: the scan's stub lands in space the target saw free."""
    sharp = _grid([(_walls(), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), math.pi)])
    m = _measure(_target(stub=False), sharp)
    assert m["recent"] is not None and m["recent"]["contradiction"] > P.loop_max_contradiction
    assert not accepted(m, P)


def test_too_few_recent_points_leave_the_grid_to_judge():
    # a scan 20 degrees wide sees only a few cells of the east wall: fewer than 30 points
    sharp = _grid([(_walls(), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), math.radians(20))])
    m = _measure(_target(), sharp)
    assert m["recent"] is None and not accepted(m, P)


def test_accepted_takes_either_view_but_never_a_rival_or_a_moved_refinement():
    good = {"overlap": 0.9, "inliers": 0.9, "contradiction": 0.05, "back": 0.1}
    bad = {"overlap": 0.9, "inliers": 0.9, "contradiction": 0.3, "back": 0.1}
    base = {"outside": False, "rival": 0.5}
    assert accepted({**base, **good, "recent": None}, P)
    assert not accepted({**base, **bad, "recent": None}, P)
    assert accepted({**base, **bad, "recent": {**good, "moved": False}}, P)
    assert not accepted({**base, **bad, "recent": {**good, "moved": True}}, P)
    assert not accepted({**base, **bad, "recent": {**bad, "moved": False}}, P)
    assert not accepted({**base, **good, "rival": 0.95, "recent": {**good, "moved": False}}, P)
    assert not accepted({**base, **good, "outside": True, "recent": None}, P)
    assert not accepted(None, P)


def test_a_wall_where_the_recent_scan_saw_through_is_refused():
    """The target has a partition the robot's scan passes through (it is not there): the
    target's obstacles land where one of the scan's rays crossed, which counts as seen free."""
    sharp = _grid([(_walls(), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), math.pi)])
    m = _measure(_target(partition=True), sharp)
    assert m["recent"] is not None and m["recent"]["back"] > 2 * P.loop_max_contradiction
    assert not accepted(m, P)


def test_verify_keeps_the_grid_s_pose():
    """Accepted on the recent scan's evidence, the pose is still the grid's match (many more
    points, and the context a few scans lack)."""
    from topoeval.mappers.localgrid.loop_closure import verify

    rel = np.zeros(3)
    target = _target()
    sharp = _grid([(_walls(), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), math.pi)])
    m = _measure(target, sharp)
    found = verify(*_smeared(), rel, *target, rel.copy(), 0.5, 0.1, P, sharp)
    assert found is not None and np.allclose(found[0], m["pose"]) and found[1] is None
    assert verify(*_smeared(), rel, *target, rel.copy(), 0.5, 0.1, P, None) is None


def test_verify_near_hands_back_a_match_beyond_the_window_to_wait(monkeypatch):
    """A match that passes every check but lies beyond the window is not refused inside the search
    region: it comes back marked to wait for a second closure. Place recognition (`verify`) still
    refuses it, and a match beyond the window that fails another check is refused either way."""
    from topoeval.mappers.localgrid import loop_closure
    from topoeval.mappers.localgrid.loop_closure import verify, verify_near

    good = {"pose": np.array([1.0, 2.0, 0.1]), "cov": None, "overlap": 0.9, "inliers": 0.9, "contradiction": 0.05,
            "back": 0.1, "rival": 0.5, "outside": False, "recent": None}
    args = (None, None, np.zeros(3), None, None, np.zeros(3), 0.5, 0.1, P)
    for m, near, anywhere in [(good, False, True), ({**good, "outside": True}, True, None),
                              ({**good, "outside": True, "rival": 0.95}, None, None),
                              ({**good, "outside": True, "contradiction": 0.3}, None, None), (None, None, None)]:
        monkeypatch.setattr(loop_closure, "measure", lambda *a, m=m: m)
        found = verify_near(*args)
        assert (found is None) if near is None else (found[2] is near and found[0] is m["pose"])
        found = verify(*args)
        assert (found is None) if anywhere is None else found[0] is m["pose"]


def test_verify_near_on_a_real_grid_waits_for_a_match_that_slid_out_of_the_window():
    """The same room as the current grid and the target's, the map putting the robot 0.8 m off
    the truth and the window 0.5 m (and its 0.2 m margin): the match slides back to the truth,
    beyond the window, and passes every other check. Inside the search region it waits for a
    second closure; place recognition refuses it. 0.6 m off, it lies inside and is used at once."""
    from test_localgrid_loops import _room
    from topoeval.mappers.localgrid.loop_closure import verify, verify_near

    p = LocalGridParams(grid_radius=3.0)
    g = _room()
    field = distance_field(g.logodds, p.occupied_threshold, p.resolution, 1.0)
    found = verify_near(g, field, np.zeros(3), g, field, np.array([0.8, 0.0, 0.0]), 0.5, 0.1, p)
    assert found is not None and found[2] is True and np.allclose(found[0], 0.0, atol=1e-3)
    assert verify(g, field, np.zeros(3), g, field, np.array([0.8, 0.0, 0.0]), 0.5, 0.1, p) is None
    found = verify_near(g, field, np.zeros(3), g, field, np.array([0.6, 0.0, 0.0]), 0.5, 0.1, p)
    assert found is not None and found[2] is False and np.allclose(found[0], 0.0, atol=1e-3)
