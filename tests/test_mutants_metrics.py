"""Metric cases whose expected values are worked out by hand (or by tests/reference.py), chosen so
that each catches a mutation of the metric code that the broader suites let through."""

from __future__ import annotations

import math

import numpy as np
import pytest

from topoeval.graph import TopoGraph
from topoeval.metrics.reconstruct import reconstruct_positions
from topoeval.trajectory import Trajectory

H = math.sqrt(0.5)


def test_se3_reconstruction_with_seven_number_anchor_poses():
    # ground truth: at t=1 the robot is at (1, 2, 3) turned 90 degrees about x; at t=2 at (5, 0, 0), unrotated
    gt = Trajectory(np.array([1.0, 2.0]), np.array([[1.0, 2.0, 3.0], [5.0, 0.0, 0.0]]),
                    np.array([[H, 0, 0, H], [0, 0, 0, 1.0]]))
    verts = [
        # the method believed it stood at (0, 0, 1), unrotated: the vertex is 1 m to its left (robot y)
        {"id": "a", "position": [0.0, 1.0, 1.0], "t": 1.0, "attributes": {"anchor_pose": [0, 0, 1, 0, 0, 0, 1]}},
        # the method believed it was turned 90 degrees about x: world z above it is its robot y
        {"id": "b", "position": [0.0, 0.0, 1.0], "t": 2.0, "attributes": {"anchor_pose": [0, 0, 0, H, 0, 0, H]}},
    ]
    g = TopoGraph.from_lists(verts, [("a", "b")])
    pos, mode = reconstruct_positions(g, gt, None)
    assert mode == "se3+anchor_poses"
    # a: robot y (0, 1, 0) turned about x is world z: (1, 2, 3) + (0, 0, 1); b: robot y at (5, 0, 0)
    np.testing.assert_allclose(pos, [[1.0, 2.0, 4.0], [5.0, 1.0, 0.0]], atol=1e-12)
