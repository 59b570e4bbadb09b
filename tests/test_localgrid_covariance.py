"""The `localgrid` mapper's uncertainties: a scan match's covariance from its cost surface, full
covariances in the pose graph (optimiser and chained covariances), checked on hand-computable
cases and against sampling."""

from __future__ import annotations

import math

import numpy as np
import pytest

from topoeval.mappers.localgrid.matching import distance_field, information, match_covariance
from topoeval.mappers.localgrid.pose_graph import (Constraint, between, chain_covariance, chain_tree, compose,
                                                   inverse, inverse_covariance, optimize)


def _walls(rows) -> tuple[np.ndarray, np.ndarray]:
    """A 6 x 6 m grid (5 cm) with walls along x at the given rows; its distance field, and the
    walls' points (one per 10 cm) in the grid's frame."""
    lo = np.full((120, 120), -2.0, np.float32)
    for r in rows:
        lo[r, :] = 3.0
    field = distance_field(lo, 0.6, 0.05, 1.0)
    xs = np.arange(-2.0, 2.0, 0.1) + 0.025
    pts = np.concatenate([np.column_stack([xs, np.full_like(xs, (r + 0.5 - 60) * 0.05)]) for r in rows])
    return field, pts


def test_information_counts_each_point_s_gradient():
    # one wall along x (row 60, y = 0.025): each point's distance grows by 1 per metre in y only
    field, _ = _walls([60])
    pts = np.array([[0.0, 0.125], [0.5, 0.125], [1.0, 0.125]])   # 2 cells above the wall's centre
    h, sq, cnt = information(field, pts, np.zeros(3), 0.05, 0.3)
    assert cnt == 3
    assert sq == pytest.approx(3 * 0.1 ** 2, rel=1e-5)
    # d/dy = 1; d/dyaw = x (the point swings sideways by its lever arm); nothing in x
    np.testing.assert_allclose(h, [[0, 0, 0], [0, 3, 1.5], [0, 1.5, 1.25]], atol=1e-5)


def test_a_corridor_leaves_its_length_uncertain():
    field, pts = _walls([40, 80])             # walls at y = -0.975 and +1.025
    cov = match_covariance(field, pts, np.zeros(3), 0.05, 0.15)
    sd = np.sqrt(np.diag(cov))
    assert sd[0] > 1.0                        # along the corridor: unconstrained (bounded at 10 m)
    assert sd[1] < 0.02 and sd[2] < 0.02      # across it and the heading: pinned
    # a corner pins both directions
    lo = np.full((120, 120), -2.0, np.float32)
    lo[40, :] = 3.0
    lo[:, 40] = 3.0
    corner = distance_field(lo, 0.6, 0.05, 1.0)
    ys = np.arange(-0.9, 2.0, 0.1) + 0.025
    pts2 = np.concatenate([pts[: len(pts) // 2], np.column_stack([np.full_like(ys, -0.975), ys])])
    assert np.sqrt(match_covariance(corner, pts2, np.zeros(3), 0.05, 0.15)[0, 0]) < 0.02


def test_a_rival_that_fits_as_well_spreads_the_covariance():
    # the same corridor: a rival 0.5 m along it fits exactly as well (weight 1, so half its
    # spread); one across it fits far worse and adds nothing
    field, pts = _walls([40, 80])
    base = match_covariance(field, pts, np.zeros(3), 0.05, 0.15)
    along = match_covariance(field, pts, np.zeros(3), 0.05, 0.15, [np.array([0.5, 0.0, 0.0])])
    assert along[0, 0] - base[0, 0] == pytest.approx(0.5 * 0.25, rel=1e-6)
    across = match_covariance(field, pts, np.zeros(3), 0.05, 0.15, [np.array([0.0, 0.5, 0.0])])
    np.testing.assert_allclose(across, base, atol=1e-12)


def _sample_cov(fn, mean: np.ndarray, cov: np.ndarray, n: int = 200_000, seed: int = 0) -> np.ndarray:
    x = np.random.default_rng(seed).multivariate_normal(mean, cov, n)
    y = fn(x)
    d = y - fn(mean[None])[0]
    d[:, 2] = (d[:, 2] + math.pi) % (2 * math.pi) - math.pi
    return np.cov(d.T)


def test_inverse_covariance_matches_sampling():
    z = np.array([2.0, -1.0, 0.8])
    cov = np.array([[4e-4, 1e-4, 2e-5], [1e-4, 1e-4, -1e-5], [2e-5, -1e-5, 1e-5]])
    np.testing.assert_allclose(inverse_covariance(z, cov), _sample_cov(inverse, z, cov), rtol=0.03, atol=2e-7)


def test_chain_covariance_with_full_covariances_matches_sampling():
    # two steps, the second stored the other way round; each with an anisotropic covariance
    poses = np.array([[0.0, 0.0, 0.0], [2.0, 0.5, 0.6], [3.0, 2.0, 1.9]])
    z01, z21 = between(poses[0], poses[1]), between(poses[2], poses[1])
    c01 = np.array([[9e-4, 2e-4, 1e-5], [2e-4, 1e-4, 0.0], [1e-5, 0.0, 4e-5]])
    c21 = np.array([[1e-4, 0.0, 0.0], [0.0, 1.6e-3, 3e-5], [0.0, 3e-5, 2e-5]])
    cons = [Constraint(0, 1, z01, 1.0, 1.0, cov=c01), Constraint(2, 1, z21, 1.0, 1.0, cov=c21)]
    dist, pred = chain_tree(3, cons, 0)
    cov = chain_covariance(poses, cons, 0, dist, pred)
    np.testing.assert_allclose(cov[1], c01, atol=1e-12)
    rng = np.random.default_rng(1)
    a = rng.multivariate_normal(z01, c01, 200_000)
    b = inverse(rng.multivariate_normal(z21, c21, 200_000))
    d = compose(a, b) - poses[2]
    d[:, 2] = (d[:, 2] + math.pi) % (2 * math.pi) - math.pi
    np.testing.assert_allclose(cov[2], np.cov(d.T), rtol=0.05, atol=2e-6)


def test_optimize_with_a_diagonal_covariance_is_the_sigma_form():
    side = np.array([2.0, 0.0, math.pi / 2 + 0.05])
    poses = [np.zeros(3)]
    for _ in range(3):
        poses.append(compose(poses[-1], side))
    loop = np.array([2.0, 0.0, math.pi / 2])
    a = [Constraint(i, i + 1, side, 0.05, 0.02) for i in range(3)] + [Constraint(3, 0, loop, 0.01, 0.005, True)]
    b = [Constraint(i, i + 1, side, 9.0, 9.0, cov=np.diag([0.05 ** 2, 0.05 ** 2, 0.02 ** 2])) for i in range(3)]
    b.append(Constraint(3, 0, loop, 9.0, 9.0, True, cov=np.diag([0.01 ** 2, 0.01 ** 2, 0.005 ** 2])))
    out_a, err_a = optimize(np.array(poses), a)
    out_b, err_b = optimize(np.array(poses), b)
    np.testing.assert_allclose(out_a, out_b, atol=1e-9)
    np.testing.assert_allclose(err_a, err_b, atol=1e-9)


def test_optimize_yields_along_the_uncertain_direction():
    # node 1 is 2 m ahead of node 0 by a constraint uncertain only along its own x (a corridor
    # match), and 0.3 m off that by a tight one in y: the optimum keeps both tight directions
    poses = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    corridor = np.diag([1.0, 1e-4, 1e-6])           # x free, y and yaw pinned
    prior = np.diag([1e-4, 1.0, 1.0])               # only x pinned: 2.3 m
    cons = [Constraint(0, 1, np.array([2.0, 0.0, 0.0]), 1, 1, cov=corridor),
            Constraint(0, 1, np.array([2.3, 0.4, 0.0]), 1, 1, cov=prior)]
    out, _ = optimize(poses, cons)
    np.testing.assert_allclose(out[1], [2.3, 0.0, 0.0], atol=2e-3)
