"""Every mapper end to end: on a short run through a suite scene and on the real ACES3 log.

Counts are checked against sane ranges (not exact values, which depend on every parameter), and
the same episode gives the same graph.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from topoeval.config import EvalConfig
from topoeval.mappers import run_mapper
from topoeval.metrics import component_labels, count_components, evaluate
from topoeval.sim import open_episode

ACES = Path(__file__).resolve().parents[2] / "shared" / "data" / "carmen" / "aces-corrected.log.gz"

# (vertices, edges) ranges on 10 m of apartment-1
RANGES = {"skeleton": ((6, 80), (5, 120)), "gvd3d": ((40, 600), (40, 4000)),
          "waypoint": ((20, 250), (20, 800)), "appearance": ((4, 80), (3, 150))}


def same(a, b) -> bool:
    return (a.ids == b.ids and np.array_equal(a.positions, b.positions) and np.array_equal(a.edges, b.edges)
            and np.array_equal(a.anchor_times, b.anchor_times))


@pytest.fixture(scope="module")
def apartment(tmp_path_factory):
    pytest.importorskip("trimesh")
    from topoeval.sim import simulate

    return open_episode(simulate("apartment-1", out=tmp_path_factory.mktemp("apt") / "apt.episode", noise="paper",
                                 seed=0, max_length_m=10.0))


@pytest.mark.parametrize("method", list(RANGES))
def test_suite_scene(apartment, method):
    ep = apartment
    (v0, v1), (e0, e1) = RANGES[method]
    for poses in ("gt", "odom"):
        g = run_mapper(ep, method, poses=poses)
        assert v0 <= g.num_vertices <= v1 and e0 <= g.num_edges <= e1, (poses, g.num_vertices, g.num_edges)
        assert g.has_anchor_times()
        assert g.anchor_times.min() >= ep.timestamps[0] and g.anchor_times.max() <= ep.timestamps[-1]
        est = ep.gt_trajectory() if poses == "gt" else ep.odom_trajectory()
        r = evaluate(g, ep.gt_map, ep.gt_trajectory(), est, EvalConfig(nav_pairs=50, outside_vertices="allow"))
        assert r.values["coverage"] > 0.5 and r.values["components"] >= 1
    if method != "gvd3d":  # (the slowest; the seed test below covers it)
        assert same(run_mapper(ep, method), run_mapper(ep, method))


def test_a_seed_gives_the_same_graph(tmp_path):
    pytest.importorskip("trimesh")
    from topoeval.sim import simulate

    a, b = (open_episode(simulate("apartment-1", out=tmp_path / f"{k}.episode", noise="paper", seed=3, max_length_m=4.0))
            for k in "ab")
    for method in RANGES:
        assert same(run_mapper(a, method), run_mapper(b, method))


@pytest.fixture(scope="module")
def aces(tmp_path_factory):
    if not ACES.exists():
        pytest.skip("../shared/data is not present")
    from topoeval.recorded import carmen_episode

    return open_episode(carmen_episode(ACES, tmp_path_factory.mktemp("aces") / "aces.episode", noise="paper", seed=0))


# (vertices, edges) ranges on the 440 scans (323 m) of the ACES3 building
ACES_RANGES = {"skeleton": ((100, 1500), (100, 1500)), "gvd3d": ((300, 4000), (300, 6000)),
               "waypoint": ((300, 3000), (300, 4000)), "appearance": ((40, 600), (40, 900))}


def components(graph) -> int:
    return count_components(component_labels(graph)[1], EvalConfig().min_component_size)


@pytest.mark.parametrize("method", list(ACES_RANGES))
def test_aces3_real_log(aces, method):
    (v0, v1), (e0, e1) = ACES_RANGES[method]
    # (the full metrics on this 60 x 60 m map take seconds each: the cheap ones suffice here)
    out = {}
    for poses in ("odom",) if method == "gvd3d" else ("gt", "odom"):
        g = run_mapper(aces, method, poses=poses)
        assert v0 <= g.num_vertices <= v1 and e0 <= g.num_edges <= e1, (poses, g.num_vertices, g.num_edges)
        assert g.has_anchor_times()
        out[poses] = components(g)
    if method in ("skeleton", "waypoint"):
        # without pose correction, the drift of a 323 m run breaks the graph apart
        assert out["odom"] > out["gt"]
    if method == "appearance":
        assert out["gt"] == out["odom"] == 1
