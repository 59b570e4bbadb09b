"""`localgrid` tracking when the odometry errs beyond its noise model: a good match the filter's
gate refuses widens the prediction by the miss and is searched for again (`track_recover`),
unless a rival fits as well; a poor fit is searched for all round in heading first."""

from __future__ import annotations

import numpy as np
import pytest

from test_mapper_localgrid import _mapper_seeing
from topoeval.mappers import get_mapper
from topoeval.mappers.localgrid.matching import score, search
from topoeval.mappers.localgrid.tracking import PoseFilter


def _corner() -> np.ndarray:
    """(120, 120) log-odds at 5 cm: walls at x = -2 m and y = -2 m, and a stub at x = +1 m."""
    room = np.full((120, 120), -2.0)
    room[20:100, 20:23] = 3.0
    room[20:23, 20:100] = 3.0
    room[60:100, 80:83] = 3.0
    return room


def _comb() -> np.ndarray:
    """A corridor (walls at y = -1 m and +1 m) with a post every 0.4 m along one wall: poses 0.4 m
    apart along it fit the same."""
    room = np.full((120, 120), -2.0)
    room[38:41, :] = 3.0
    room[80:83, :] = 3.0
    for c in range(4, 120, 8):
        room[41:46, c:c + 2] = 3.0
    return room


def _mapper_on(room: np.ndarray, **params):
    """A mapper with one location whose grid is `room`, the robot at its centre, and the scan of
    the walls the robot sees from there (within 2.5 m)."""
    return _mapper_seeing(room, np.zeros(3), **params)


def _wrong_turn(m, turn: float) -> None:
    """The robot stands still; its odometry says it turned by `turn` in one frame. The filter
    was sure of the pose (a few cm and 1 degree) and its noise model allows a few milliradians."""
    for f in m.filter.models:
        f.pose = np.zeros(3)
        f.cov[:3, :3] = np.diag([0.02 ** 2, 0.02 ** 2, 0.017 ** 2])
    m.filter.predict(np.array([0.0, 0.0, turn]), 0.1)


def _state(f) -> dict:
    """Everything a `ModeFilter` holds: mode probabilities, combined pose, each mode's pose, biases,
    covariance and its growth since the last match."""
    out = {"mu": f.mu.copy(), "pose": f.pose.copy()}
    for k, m in enumerate(f.models):
        out.update({f"{k}.pose": m.pose.copy(), f"{k}.bias": m.bias.copy(), f"{k}.cov": m.cov.copy(),
                    f"{k}.grown": m.grown.copy()})
    return out


def test_widen_adds_the_innovation_squared_so_the_match_is_within_one_sigma():
    f = PoseFilter(motion_noise=0.01, turn_noise=0.01, bias_walk_v=0.0, bias_walk_w=0.0)
    f.cov[:3, :3] = np.diag([1e-4, 1e-4, 1e-4])
    z = np.array([0.3, -0.4, 0.5])
    assert not f.correct(z, np.eye(3) * 1e-4)             # 50 and more standard deviations off
    f.widen(z)
    expected = np.diag([1e-4, 1e-4, 1e-4]) + np.outer(z, z)
    assert np.allclose(f.cov[:3, :3], expected)
    y, s = f.innovation(z, np.eye(3) * 1e-4)
    assert float(y @ np.linalg.solve(s, y)) < 1.0
    assert f.correct(z, np.eye(3) * 1e-4)
    assert np.allclose(f.pose, z, atol=1e-3)


@pytest.mark.parametrize("turn", [0.35, 0.5])
def test_a_wrong_turn_of_the_odometry_is_tracked_with_recovery_and_lost_without(turn):
    """The odometry turns 20 or 29 degrees that the robot did not: the match finds the pose but
    lies 20 and more standard deviations from the prediction. With recovery the pose is the
    match's; without, the filter refuses it and keeps the wrong heading."""
    m, pts = _mapper_on(_corner())
    _wrong_turn(m, turn)
    assert m._track(0, pts)
    assert np.hypot(*m.rel[:2]) < 0.02 and abs(m.rel[2]) < 0.01
    assert m.stats["track_refused"] == m.stats["track_recovered"] == 1
    # the filter's own uncertainty stays about the match's, not the miss's
    assert np.sqrt(m.filter.pose_cov[2, 2]) < 0.02

    # a wider search (track_sigmas past the filter's gate) recovers it as well
    m, pts = _mapper_on(_corner(), track_sigmas=6.0)
    _wrong_turn(m, turn)
    assert m._track(0, pts)
    assert np.hypot(*m.rel[:2]) < 0.02 and abs(m.rel[2]) < 0.01
    assert m.stats["track_refused"] == m.stats["track_recovered"] == 1

    m, pts = _mapper_on(_corner(), track_recover=False)
    _wrong_turn(m, turn)
    assert not m._track(0, pts)
    assert abs(m.rel[2] - turn) < 0.01
    assert m.stats["track_refused"] == 1 and m.stats["track_recovered"] == 0


def test_recovery_refuses_a_match_with_a_rival_and_leaves_the_filter_as_it_was():
    """Along a corridor with a post every 0.4 m the widened window holds poses 0.4 m apart that fit
    the same: the match is refused and the filter is not widened."""
    m, pts = _mapper_on(_comb())
    _wrong_turn(m, 0.4)
    # the robot 5 cm along the corridor, between two posts' poses: no fit is the prediction's own
    m.filter.models[0].pose[0] = m.filter.models[1].pose[0] = 0.05
    m.filter._combine()
    state = _state(m.filter)
    assert not m._track(0, pts)
    assert m.stats["track_refused"] == 1 and m.stats["track_recovered"] == 0
    after = _state(m.filter)
    assert after.keys() == state.keys() and all(np.array_equal(after[k], state[k]) for k in state)
    # without the rival test the recovery would take a post 0.4 m off
    m, pts = _mapper_on(_comb(), loop_ambiguity=1.5)
    _wrong_turn(m, 0.4)
    m.filter.models[0].pose[0] = m.filter.models[1].pose[0] = 0.05
    m.filter._combine()
    assert m._track(0, pts) and abs(m.rel[0] - 0.4) < 0.05


def test_a_link_made_on_odometry_alone_carries_what_the_filter_grew_by():
    """Frames without a match add the filter's growth to a new location's link; a fused match
    clears it, so that a link from a tracked pose keeps its fixed share of the link's length."""
    f = PoseFilter(motion_noise=0.01, turn_noise=0.01, bias_walk_v=0.0, bias_walk_w=0.0)
    start = f.cov[:3, :3].copy()
    for _ in range(3):
        f.predict(np.array([0.5, 0.0, 0.1]), 0.5)
    assert np.allclose(f.grown, f.cov[:3, :3] - start)
    assert f.grown[2, 2] > 0
    # another location's frame, turned by 90 degrees: x and y swap
    grown = f.grown.copy()
    f.reframe(np.array([0.0, 0.0, np.pi / 2]))
    assert np.isclose(f.grown[0, 0], grown[1, 1]) and np.isclose(f.grown[1, 1], grown[0, 0])
    assert f.correct(f.pose, np.eye(3) * 1e-4)
    assert not f.grown.any()

    m, pts = _mapper_on(_corner())
    assert m._link_cov() is None
    m.filter.predict(np.array([0.3, 0.0, 0.2]), 0.5)
    assert m._link_cov() is not None and m._link_cov()[2, 2] > 0
    assert m._track(0, pts) and m._link_cov() is None


def test_score_is_search_s_score_of_one_pose():
    """`score` of a pose is what `search` ranks it by (mean likelihood of the points)."""
    m, pts = _mapper_on(_corner())
    field = m._field(0)
    rng = np.random.default_rng(0)
    for pose in rng.uniform([-0.5, -0.5, -0.5], [0.5, 0.5, 0.5], (5, 3)):
        ref = search(field, pts, pose, res=0.05, xy_window=0.0, yaw_window=0.0, xy_step=0.1, yaw_step=0.01,
                     sigma=0.1, peaks=1, separation=0.3, yaw_separation=0.1)[0][1]
        assert score(field, pts, pose, res=0.05, sigma=0.1) == ref
    assert score(field, pts, np.zeros(3), res=0.05, sigma=0.1) > 0.9
    assert score(field, pts[:0], np.zeros(3), res=0.05, sigma=0.1) == 0.0


def _lost_turn(m, turn: float, sd_yaw: float) -> None:
    """As `_wrong_turn`, but the filter claims `sd_yaw` of heading after it (a pause in the scans):
    the scan's pose is searched over that window, which leaves the truth out."""
    for f in m.filter.models:
        f.pose = np.array([0.0, 0.0, turn])
        f.cov[:3, :3] = np.diag([0.03 ** 2, 0.03 ** 2, sd_yaw ** 2])
    m.filter._combine()


def test_a_poor_fit_after_a_pause_is_searched_for_all_round():
    """The odometry turned 69 degrees that the robot did not, and the filter claims 9: the best fit
    inside the window leaves most points off the walls. Searched all round, the scan's own heading
    fits all of them, and recovery takes it (its rival test as for any recovered match)."""
    m, pts = _mapper_on(_corner())
    _lost_turn(m, 1.2, 0.15)
    assert m._track(0, pts)
    assert np.hypot(*m.rel[:2]) < 0.02 and abs(m.rel[2]) < 0.01
    assert m.stats["track_lost"] == m.stats["track_found"] == 1

    # without recovery the window's best fit is all there is: not the truth
    m, pts = _mapper_on(_corner(), track_recover=False)
    _lost_turn(m, 1.2, 0.15)
    m._track(0, pts)
    assert abs(m.rel[2]) > 0.3
    assert m.stats["track_lost"] == 0
