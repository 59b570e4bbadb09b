"""`localgrid` on the real ACES3 log (Intel/ACES CARMEN log) with the paper's odometry noise added,
and with its exact poses: one connected graph whose edges keep off the walls. Skips without
../shared/data."""

from __future__ import annotations

from pathlib import Path

import pytest

from topoeval.config import EvalConfig
from topoeval.mappers import run_mapper
from topoeval.metrics import evaluate

ACES = Path(__file__).resolve().parents[2] / "shared" / "data" / "carmen" / "aces-corrected.log.gz"


@pytest.fixture(scope="module")
def aces(tmp_path_factory):
    if not ACES.is_file():
        pytest.skip("../shared/data/carmen/aces-corrected.log.gz is not present")
    from topoeval.recorded import carmen_episode
    from topoeval.sim import open_episode

    return open_episode(carmen_episode(ACES, tmp_path_factory.mktemp("aces") / "aces.episode", noise="paper", seed=0))


@pytest.mark.parametrize("poses", ["odom", "gt"])
def test_aces_connected_and_safe(aces, poses):
    graph = run_mapper(aces, "localgrid", poses=poses)
    est = aces.odom_trajectory() if poses == "odom" else aces.gt_trajectory()
    result = evaluate(graph, aces.gt_map, aces.gt_trajectory(), est, EvalConfig(nav_pairs=200))
    v = result.values
    assert v["components"] == 1
    assert v["p_obstacle"] <= 0.05
    if poses == "gt":
        # exact poses: the tracker follows them, and loops close
        assert graph.meta["stats"]["loops"] >= 1 and v["success"] >= 0.9
