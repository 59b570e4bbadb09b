"""Consistency across rigid groups: pairs of vertices anchored to one pose are left out of it."""

import numpy as np
import pytest

from topoeval.config import EvalConfig
from topoeval.graph import TopoGraph
from topoeval.metrics import evaluate
from topoeval.metrics.reconstruct import anchor_groups
from topoeval.trajectory import Trajectory
from worlds import corridor

CFG = EvalConfig(nav_pairs=20, run_height_sweep="never", consistency_delta=1.0)


def test_pairs_of_one_anchor_are_left_out_by_hand():
    # the robot goes back to x = 0.9 at t = 1, but its estimate has drifted 2 m ahead
    gt = Trajectory.from_planar([0.0, 1.0], [[0.5, 1.5, 0.0], [0.9, 1.5, 0.0]])
    est = Trajectory.from_planar([0.0, 1.0], [[0.5, 1.5, 0.0], [2.9, 1.5, 0.0]])
    g = TopoGraph.from_lists([{"id": 0, "position": [0.5, 1.5], "t": 0.0},
                              {"id": 1, "position": [1.0, 1.5], "t": 0.0},  # rigid with 0
                              {"id": 2, "position": [2.9, 1.5], "t": 1.0}], [(0, 1), (1, 2)])
    r = evaluate(g, corridor(), gt, est, CFG)
    # true distances 0.5, 0.4, 0.1; in the method's frame 0.5, 2.4, 1.9
    assert r["consistency"] == pytest.approx((1 + 0.4 / 2.4 + 0.1 / 1.9) / 3)
    across = r.diagnostics["consistency"]["across_anchors"]
    assert across["pairs"] == 2 and across["consistency"] == pytest.approx((0.4 / 2.4 + 0.1 / 1.9) / 2)


def test_groups_follow_the_anchor_time_and_pose():
    g = TopoGraph.from_lists([{"id": i, "position": [i, 0], "t": t, "attributes": {"anchor_pose": p}}
                              for i, (t, p) in enumerate([(0.0, [0, 0, 0]), (0.0, [0, 0, 0]), (0.0, [1, 0, 0]),
                                                          (2.0, [0, 0, 0])])], [])
    groups = anchor_groups(g)
    assert groups[0] == groups[1] and len({groups[0], groups[2], groups[3]}) == 3
    assert anchor_groups(g.replace(frame="ground_truth")) is None
    assert anchor_groups(TopoGraph.from_lists([(0, (0, 0))], [])) is None  # no anchor times


def test_a_graph_without_shared_anchors_keeps_every_pair():
    gt = Trajectory.from_planar([0.0, 1.0, 2.0], [[0.5, 1.5, 0.0], [1.0, 1.5, 0.0], [1.5, 1.5, 0.0]])
    g = TopoGraph.from_lists([{"id": i, "position": [0.5 + 0.5 * i, 1.5], "t": float(i)} for i in range(3)], [])
    r = evaluate(g, corridor(), gt, gt, CFG)
    across = r.diagnostics["consistency"]["across_anchors"]
    assert across["pairs"] == r["consistency_pairs"] == 2 and across["consistency"] == r["consistency"] == 1.0
