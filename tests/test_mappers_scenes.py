"""Every mapper end to end: on a short run through a suite scene and on the real ACES3 log.

Vertex and edge counts are exact for a seeded episode: every step after the sensor (odometry noise,
the mappers) is seeded NumPy/SciPy arithmetic, so a change of any count is a change of behaviour.
The same episode gives the same graph.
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

# (vertices, edges) per pose source on 10 m of apartment-1 (seed 0, paper noise), with the sensor rays
# cast by Embree (embreex, a dev dependency wherever it has wheels). Embree intersects in single
# precision, trimesh's own intersector (used without embreex) in double, which can move hit points
# across a voxel boundary: there the counts are held to within 25% of these instead.
COUNTS = {"skeleton": {"gt": (20, 21), "odom": (31, 32)}, "gvd3d": {"gt": (310, 1626), "odom": (299, 1602)},
          "waypoint": {"gt": (58, 157), "odom": (59, 166)}, "appearance": {"gt": (18, 27), "odom": (18, 27)}}


def counts_match(got: tuple[int, int], want: tuple[int, int], exact: bool) -> bool:
    if exact:
        return got == want
    return all(abs(g - w) <= 0.25 * w for g, w in zip(got, want))


def same(a, b) -> bool:
    return (a.ids == b.ids and np.array_equal(a.positions, b.positions) and np.array_equal(a.edges, b.edges)
            and np.array_equal(a.anchor_times, b.anchor_times))


@pytest.fixture(scope="module")
def apartment(tmp_path_factory):
    pytest.importorskip("trimesh")
    from topoeval.sim import simulate

    return open_episode(simulate("apartment-1", out=tmp_path_factory.mktemp("apt") / "apt.episode", noise="paper",
                                 seed=0, max_length_m=10.0))


@pytest.mark.parametrize("method", list(COUNTS))
def test_suite_scene(apartment, method):
    ep = apartment
    embree = ep.meta["raycast_backend"] == "embreex"
    for poses in ("gt", "odom"):
        g = run_mapper(ep, method, poses=poses)
        assert counts_match((g.num_vertices, g.num_edges), COUNTS[method][poses], embree), (poses, g.num_vertices,
                                                                                             g.num_edges)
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
    for method in COUNTS:
        assert same(run_mapper(a, method), run_mapper(b, method))


@pytest.fixture(scope="module")
def aces(tmp_path_factory):
    if not ACES.exists():
        pytest.skip("../shared/data is not present")
    from topoeval.recorded import carmen_episode

    return open_episode(carmen_episode(ACES, tmp_path_factory.mktemp("aces") / "aces.episode", noise="paper", seed=0))


# (vertices, edges) per pose source on the 440 scans (323 m) of the ACES3 building (seed 0, paper noise):
# recorded laser scans, no ray casting, so the counts are exact everywhere
ACES_COUNTS = {"skeleton": {"gt": (252, 254), "odom": (526, 519)}, "gvd3d": {"odom": (1807, 2238)},
               "waypoint": {"gt": (924, 1470), "odom": (1172, 1544)},
               "appearance": {"gt": (145, 222), "odom": (145, 222)}}


def components(graph) -> int:
    return count_components(component_labels(graph)[1], EvalConfig().min_component_size)


@pytest.mark.parametrize("method", list(ACES_COUNTS))
def test_aces3_real_log(aces, method):
    # (the full metrics on this 60 x 60 m map take seconds each: the cheap ones suffice here)
    out = {}
    for poses in ("odom",) if method == "gvd3d" else ("gt", "odom"):
        g = run_mapper(aces, method, poses=poses)
        assert (g.num_vertices, g.num_edges) == ACES_COUNTS[method][poses], poses
        assert g.has_anchor_times()
        out[poses] = components(g)
    if method in ("skeleton", "waypoint"):
        # without pose correction, the drift of a 323 m run breaks the graph apart
        assert out["odom"] > out["gt"]
    if method == "appearance":
        assert out["gt"] == out["odom"] == 1
