"""`localgrid` after a gap in the data: the tracking search window spans what the prediction's
uncertainty asks (up to a full turn), so that a heading a radian off is found again rather than
a wrong fit inside a window cut short."""

from __future__ import annotations

import math

import numpy as np
import pytest

from topoeval.mappers.localgrid.grid import LocalGrid
from topoeval.mappers.localgrid.matching import distance_field, refine, search
from topoeval.mappers.localgrid.pose_graph import inverse, transform, wrap
from topoeval.mappers.localgrid.tracking import PoseFilter, search_window


def test_no_search_where_gauss_newton_reaches():
    # 2 cm and 5 mrad: Gauss-Newton from the prediction reaches (3 cells of 5 cm, 4 m lever)
    cov = np.diag([0.02 ** 2, 0.02 ** 2, 0.005 ** 2])
    assert search_window(cov, 3.0, 0.05, 4.0, 6.0) is None
    # the heading's swing at the lever alone asks for a search: 3 x 0.02 rad x 4 m = 0.24 m > 0.15 m
    cov = np.diag([0.01 ** 2, 0.01 ** 2, 0.02 ** 2])
    assert search_window(cov, 3.0, 0.05, 4.0, 6.0) == pytest.approx((0.03, 0.06))


def test_the_window_is_the_prediction_s_sigmas_up_to_a_full_turn():
    # xy from the largest eigenvalue of the position block (the covariance's long axis)
    cov = np.array([[0.25, 0.15, 0.0], [0.15, 0.25, 0.0], [0.0, 0.0, 0.4 ** 2]])
    xy, yaw = search_window(cov, 3.0, 0.05, 4.0, 6.0)
    assert xy == pytest.approx(3.0 * math.sqrt(0.4)) and yaw == pytest.approx(1.2)
    # far beyond: the grid's extent and every heading, no more
    xy, yaw = search_window(np.diag([100.0, 100.0, 9.0]), 3.0, 0.05, 4.0, 6.0)
    assert xy == 6.0 and yaw == pytest.approx(math.pi)


def test_a_gap_in_the_data_grows_the_heading_uncertainty():
    """Standing still for 60 s (a log whose scans pause): the turn-rate bias the filter is unsure
    of, integrated over the gap, leaves the heading tenths of a radian uncertain, beyond the 0.6
    rad a fixed cap would search."""
    f = PoseFilter(motion_noise=0.01, turn_noise=0.01, bias_walk_v=0.0025, bias_walk_w=0.005)
    f.predict(np.zeros(3), 60.0)
    window = search_window(f.pose_cov, 3.0, 0.05, 4.0, 6.0)
    assert window is not None and window[1] > 0.6


def _room() -> LocalGrid:
    """Log-odds of an L-shaped corner with a stub wall (unique under rotation), free elsewhere."""
    g = LocalGrid(120, 0.05)
    g.logodds[:] = -2.0
    g.logodds[20:100, 20:23] = 3.0      # a wall at x = -2 m
    g.logodds[20:23, 20:100] = 3.0      # and one at y = -2 m
    g.logodds[60:100, 80:83] = 3.0      # a stub at x = +1 m, y from 0 to 2 m
    return g


def _best(field, pts, pred, window):
    """The tracker's search: correlative over the window, Gauss-Newton from each peak; the best fit."""
    step = 0.05 if window[0] <= 0.5 else 0.1
    yaw_step = step / 4.0
    peaks = search(field, pts, pred, res=0.05, xy_window=window[0], yaw_window=window[1], xy_step=step,
                   yaw_step=yaw_step, sigma=max(0.1, step), peaks=3, separation=0.3, yaw_separation=math.radians(5))
    fits = [refine(field, pts, start, 0.05, 0.3, 12, np.zeros(3)) for start, _ in peaks]
    return min(fits, key=lambda f: f[1])   # the lowest rms


def test_a_heading_a_radian_off_is_found_with_the_window_the_uncertainty_asks():
    g = _room()
    field = distance_field(g.logodds, 0.6, 0.05, 1.0)
    truth = np.array([0.0, 0.0, 0.0])
    pts = transform(inverse(truth), g.obstacle_points(0.6, 0.1))
    pts = pts[np.hypot(pts[:, 0], pts[:, 1]) < 2.5]
    pred = np.array([0.2, -0.1, 1.0])                     # after a gap: a radian off
    cov = np.diag([0.15 ** 2, 0.15 ** 2, 0.45 ** 2])       # and the filter knows it
    window = search_window(cov, 3.0, 0.05, 4.0, 6.0)
    pose, rms, _ = _best(field, pts, pred, window)
    assert math.hypot(pose[0], pose[1]) < 0.05 and abs(wrap(pose[2])) < 0.02 and rms < 0.03
    # a window cut at 0.6 rad does not reach the truth: its best fit is a wrong one
    pose, rms, _ = _best(field, pts, pred, (min(window[0], 1.0), 0.6))
    assert abs(wrap(pose[2])) > 0.2


def test_the_tracker_finds_a_heading_a_radian_off():
    """The mapper's tracking, its filter a radian off and knowing it (0.45 rad): the search
    spans the filter's 3 sigmas and the pose is found again."""
    from topoeval.mappers import get_mapper
    from topoeval.mappers.localgrid.mapper import _Location

    m = get_mapper("localgrid", grid_radius=3.0)
    g = _room()
    g.version = 5
    m.locs, m.poses, m.cur = [_Location(g, 0.0)], np.zeros((1, 3)), 0
    pts = g.obstacle_points(0.6, 0.1)
    pts = pts[np.hypot(pts[:, 0], pts[:, 1]) < 2.5]     # seen from the origin, heading 0
    pred = np.array([0.2, -0.1, 1.0])
    for f in m.filter.models:
        f.pose = pred.copy()
        f.cov[:3, :3] = np.diag([0.15 ** 2, 0.15 ** 2, 0.45 ** 2])
    m.filter.pose = pred.copy()
    m._track(0, pts)
    assert math.hypot(*m.rel[:2]) < 0.05 and abs(wrap(m.rel[2])) < 0.02


def test_a_match_beyond_the_window_waits_even_where_the_graph_agrees(monkeypatch):
    """A closure the pose graph's prediction agrees with is used at once; the same match marked
    `wait` (beyond the search window) waits for a second closure, and is used with one."""
    from topoeval.mappers import get_mapper

    mapper = get_mapper("localgrid")
    mapper.poses = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    used = []
    monkeypatch.setattr(mapper, "_agrees", lambda err, cov: True)
    monkeypatch.setattr(mapper, "_accept_loop", lambda closures: used.append(closures) or True)
    monkeypatch.setattr(mapper, "_partner", lambda c, d, z: None)
    cov = np.diag([0.01, 0.01, 0.001])
    rel_j = np.array([3.0, 0.0, 0.0])
    mapper.cur = 1
    assert not mapper._take_loop(0, rel_j, None, cov, wait=True)
    assert len(mapper._pending) == 1 and not used and mapper.cur == 1
    waiting = mapper._pending[0]
    monkeypatch.setattr(mapper, "_partner", lambda c, d, z: waiting)
    assert mapper._take_loop(0, rel_j, None, cov, wait=True)
    assert len(used[0]) == 2 and used[0][0] is waiting and not mapper._pending and mapper.stats["loops_paired"] == 1
    mapper.cur = 1
    assert mapper._take_loop(0, rel_j, None, cov) and len(used[1]) == 1
