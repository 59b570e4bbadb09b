"""`localgrid` on the real ACES3 log (Intel/ACES CARMEN log) with the paper's odometry noise added:
one connected graph whose edges keep off the walls. Skips without ../shared/data."""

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


def test_aces_connected_and_safe(aces):
    graph = run_mapper(aces, "localgrid")
    result = evaluate(graph, aces.gt_map, aces.gt_trajectory(), aces.odom_trajectory(), EvalConfig(nav_pairs=200))
    v = result.values
    assert v["components"] == 1
    assert v["p_obstacle"] <= 0.05
