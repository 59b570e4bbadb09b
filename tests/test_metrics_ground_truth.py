"""The ground truth built once and reused; which free region is scored; maps with nothing to score."""

import math
import warnings

import numpy as np
import pytest

from topoeval.assets.regions import RegionWarning
from topoeval.config import EvalConfig, load_config
from topoeval.errors import InputError, TopoevalError
from topoeval.graph import TopoGraph
from topoeval.maps import OccupancyMap
from topoeval.metrics import build_ground_truth, evaluate
from topoeval.metrics.ground_truth import GroundTruth
from topoeval.trajectory import Trajectory
from worlds import two_rooms

CFG = EvalConfig(nav_pairs=40, run_height_sweep="never")


def split_rooms() -> OccupancyMap:
    """5 x 12 cells of 1 m: room 1 x in [0, 6] (30 cells), a wall at x in [6, 7], room 2 x in [7, 12] (25)."""
    g = np.zeros((5, 12), np.uint8)
    g[:, 6] = 1
    return OccupancyMap(g, 1.0)


def chain(points):
    return TopoGraph.from_lists(list(enumerate(points)), [(i, i + 1) for i in range(len(points) - 1)],
                                frame="ground_truth")


def quiet_evaluate(*args, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RegionWarning)
        return evaluate(*args, **kw)


# --- build once, reuse ----------------------------------------------------------------------------
def test_a_shared_ground_truth_gives_the_same_results():
    m = two_rooms()
    truth = build_ground_truth(m, CFG)
    for g in (chain([(0.5, 0.5), (4.5, 2.5), (5.5, 2.5), (9.5, 2.5)]), chain([(1.5, 1.5), (2.5, 3.5)])):
        alone = evaluate(g, m, config=CFG)
        shared = evaluate(g, m, config=CFG, ground_truth=truth)
        assert alone.values == shared.values
        assert alone.diagnostics["navigation"] == shared.diagnostics["navigation"]
        assert shared.details["pairs"] is truth.pairs


def test_a_ground_truth_for_other_settings_or_maps_is_refused():
    m = two_rooms()
    truth = build_ground_truth(m, CFG)
    g = chain([(0.5, 0.5), (1.5, 0.5)])
    with pytest.raises(TopoevalError, match="nav_pairs=40 \\(now 41\\)"):
        evaluate(g, m, config=CFG.replace(nav_pairs=41), ground_truth=truth)
    other = OccupancyMap(np.zeros((5, 11), np.uint8), 1.0)
    with pytest.raises(TopoevalError, match="another map"):
        evaluate(g, other, config=CFG, ground_truth=truth)
    gt = Trajectory(np.array([0.0, 1.0]), np.array([[0.5, 0.5, 0], [1.5, 0.5, 0]]), np.tile([0, 0, 0, 1.0], (2, 1)))
    with pytest.raises(TopoevalError, match="trajectory"):
        evaluate(g, m, gt, config=CFG, ground_truth=truth)
    # settings that do not change the ground truth are fine
    evaluate(g, m, config=CFG.replace(coverage_radius=2.0), ground_truth=truth)


def test_a_stored_ground_truth_reads_back(tmp_path):
    m = two_rooms()
    truth = build_ground_truth(m, CFG)
    truth.save(tmp_path / "t.npz")
    back = GroundTruth.load(tmp_path / "t.npz", m)
    assert np.array_equal(back.pairs.starts, truth.pairs.starts) and np.array_equal(back.pairs.gt_lengths,
                                                                                    truth.pairs.gt_lengths)
    assert back.summary == truth.summary and back.settings == truth.settings
    g = chain([(0.5, 0.5), (4.5, 2.5), (5.5, 2.5), (9.5, 2.5)])
    assert evaluate(g, m, config=CFG, ground_truth=back).values == evaluate(g, m, config=CFG).values
    with pytest.raises(TopoevalError, match="another map"):
        GroundTruth.load(tmp_path / "t.npz", split_rooms())
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(TopoevalError, match="not a stored ground truth"):
        GroundTruth.load(tmp_path / "bad.npz", m)


# --- which free region ------------------------------------------------------------------------------
def test_without_a_trajectory_a_split_map_warns_and_scores_the_largest():
    m = split_rooms()
    g = chain([(0.5, 0.5), (0.5, 1.5), (0.5, 2.5), (0.5, 3.5)])
    with pytest.warns(RegionWarning, match=r"split into 2 regions .*region 1, 55% of the free space"):
        r = evaluate(g, m, config=CFG)
    assert r.diagnostics["coverage"]["region_cells"] == 30
    assert r.diagnostics["region"]["scored"] == [1] and r.diagnostics["region"]["regions"] == 2
    assert r.diagnostics["navigation"]["region_cells"] == 30
    assert all(s[0] < 6 and t[0] < 6 for s, t in zip(r.details["pairs"].starts, r.details["pairs"].goals))


@pytest.mark.parametrize("region, cells, side", [(2, 25, 1), ("9.5,1.5", 25, 1), ("1,1", 30, 0), ("largest", 30, 0)])
def test_a_chosen_region_is_scored_without_warning(region, cells, side):
    m = split_rooms()
    cfg = CFG.replace(region=load_config(None, [f"region={region}"]).region)
    g = chain([(7.5, 0.5), (7.5, 1.5)])
    with warnings.catch_warnings():
        warnings.simplefilter("error", RegionWarning)
        r = evaluate(g, m, config=cfg)
    assert r.diagnostics["coverage"]["region_cells"] == cells
    starts = r.details["pairs"].starts
    assert np.all((starts[:, 0] > 7) == bool(side))


def test_all_regions_draw_each_pair_within_one_region():
    m = split_rooms()
    r = evaluate(chain([(0.5, 0.5), (1.5, 0.5)]), m, config=CFG.replace(region="all", nav_pairs=200))
    assert r.diagnostics["coverage"]["region_cells"] == 55 and r.diagnostics["region"]["share"] == 1.0
    p = r.details["pairs"]
    assert np.array_equal(p.starts[:, 0] > 6, p.goals[:, 0] > 6)  # never across the wall
    assert np.all(np.isfinite(p.gt_lengths)) and np.all(np.any(p.starts != p.goals, axis=1))
    assert {bool(x) for x in p.starts[:, 0] > 6} == {True, False}  # both rooms drawn


@pytest.mark.parametrize("region, message", [(3, "region 3 does not exist; the map has 2 free regions"),
                                             ("6.5,2.5", "region point \\(6.5, 2.5\\) is not on a free cell")])
def test_a_region_that_is_not_there_is_refused(region, message):
    with pytest.raises(InputError, match=message) as err:
        evaluate(chain([(0.5, 0.5)]), split_rooms(), config=CFG.replace(region=region))
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("value", ["0", "-2", "none", "1,2,3", "nan,1", "true"])
def test_bad_region_settings_are_refused(value):
    with pytest.raises(TopoevalError, match="region must be auto, largest, all"):
        load_config(None, [f"region={value}"])


def test_a_trajectory_chooses_its_region():
    gt = Trajectory(np.array([0.0, 1.0]), np.array([[9.5, 0.5, 0], [9.5, 3.5, 0]]), np.tile([0, 0, 0, 1.0], (2, 1)))
    with warnings.catch_warnings():
        warnings.simplefilter("error", RegionWarning)
        r = evaluate(chain([(8.5, 0.5), (8.5, 1.5)]), split_rooms(), gt, config=CFG)
    assert r.diagnostics["coverage"]["region_cells"] == 25 and r.diagnostics["region"]["scored"] == [2]


def test_vertices_in_several_regions_warn():
    g = chain([(0.5, 0.5), (1.5, 0.5), (8.5, 0.5)])
    with pytest.warns(RegionWarning, match=r"vertices lie in 2 separate free regions of the map \(2 in region 1, "
                                           r"1 in region 2\)"):
        evaluate(g, split_rooms(), config=CFG.replace(region="largest"))


# --- nothing to score, and graphs in the wrong frame ------------------------------------------------
def test_a_robot_radius_that_fills_the_free_space_is_refused():
    cfg = CFG.replace(inflate=True, robot_radius=5.0)
    with pytest.raises(InputError, match="robot_radius=5 m leaves fewer than 2 free cells") as err:
        evaluate(chain([(0.5, 0.5), (1.5, 0.5)]), two_rooms(), config=cfg)
    assert "\n" not in str(err.value)
    r = evaluate(chain([(0.5, 0.5), (1.5, 0.5)]), two_rooms(), config=cfg.replace(nav_pairs=0))
    assert r.diagnostics["navigation"]["pairs"] == 0


def test_a_map_without_free_cells_warns():
    m = OccupancyMap(np.ones((3, 3), np.uint8), 1.0)
    with pytest.warns(RegionWarning, match="no free cell"):
        r = evaluate(TopoGraph.from_lists([], []), m, config=CFG.replace(nav_pairs=0))
    assert r["coverage"] == 0
    with pytest.raises(InputError, match="fewer than 2 free cells"):
        quiet_evaluate(TopoGraph.from_lists([], []), m, config=CFG)


def test_an_estimate_frame_graph_outside_the_map_asks_for_trajectories():
    g = TopoGraph.from_lists([("a", (40.0, 3.0)), ("b", (41.0, 3.0))], [("a", "b")], frame="estimate")
    with pytest.raises(InputError, match="estimate frame: give --gt-traj and --est-traj") as err:
        evaluate(g, two_rooms(), config=CFG)
    assert "\n" not in str(err.value) and "outside_vertices=allow" not in str(err.value)
    g = TopoGraph.from_lists([("a", (40.0, 3.0)), ("b", (41.0, 3.0))], [("a", "b")], frame="ground_truth")
    with pytest.raises(InputError, match="outside_vertices=allow"):
        evaluate(g, two_rooms(), config=CFG)


def test_pair_lengths_are_exact_in_every_region():
    r = evaluate(chain([(0.5, 0.5), (1.5, 0.5)]), split_rooms(), config=CFG.replace(region="all"))
    p = r.details["pairs"]
    assert np.allclose(p.gt_lengths, [math.dist(s, t) for s, t in zip(p.starts, p.goals)])  # convex rooms


def test_a_stored_ground_truth_keeps_its_unknown_cell_policy(tmp_path):
    # 1 m cells: a corridor whose middle cell is unknown; with unknown_as=free it is one region of 10 cells
    grid = np.ones((3, 10), np.uint8)
    grid[1] = 0
    grid[1, 5] = 2
    m = OccupancyMap(grid, 1.0)
    cfg = CFG.replace(unknown_as="free")
    truth = build_ground_truth(m, cfg)
    truth.save(tmp_path / "t.npz")
    back = GroundTruth.load(tmp_path / "t.npz", m)
    assert back.world.unknown_as == "free" and back.world.blocked[1].tolist() == [0] * 10
    assert back.pairs.region_cells == truth.pairs.region_cells == 10
