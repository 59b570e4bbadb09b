"""suite-v2: large cluttered homes ("mansion" kind) with exploration routes, and the route statistics."""

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

pytest.importorskip("trimesh")

from topoeval.cli import scenes as scenes_cli  # noqa: E402
from topoeval.errors import TopoevalError  # noqa: E402
from topoeval.scenes import (SUITE_V2, Room, characteristics, generate, get_scene, list_scenes, open_scene,  # noqa: E402
                             scene_map, scene_trajectory)
from topoeval.scenes.planner import footprint_free  # noqa: E402
from topoeval.scenes.routes import count_revisits, revisit_mask, room_returns, route_statistics  # noqa: E402
from topoeval.trajectory import Trajectory  # noqa: E402


def test_suite_v2_names_sizes_and_lookup():
    names = list_scenes(suite="suite-v2")
    assert names == [f"v2-house-{i:02d}" for i in range(1, 16)]
    assert list_scenes() == list_scenes(suite="suite-v1") and "v2-house-01" not in list_scenes()
    assert list_scenes("quick", suite="suite-v2") == names[:3]
    assert open_scene("v2-house-02") is get_scene("v2-house-02")
    s = get_scene("v2-house-02")
    assert s.kind == "mansion" and s.meta["suite"] == "suite-v2" and s.meta["route"] == "exploration"
    with pytest.raises(TopoevalError, match="unknown scene suite 'suite-v9' \\(suite-v1 or suite-v2\\)"):
        list_scenes(suite="suite-v9")
    with pytest.raises(TopoevalError, match="a suite-v2 name \\(v2-house-01 to v2-house-15\\)"):
        get_scene("v2-house-16")


def test_suite_v2_plans_span_matterport_sizes():
    # generation only (no slicing or planning): about 2 s for all 15
    for spec in SUITE_V2:
        s = generate(spec.kind, spec.seed, area_m2=spec.area_m2)
        assert abs(s.area_m2 - spec.area_m2) < 0.05 * spec.area_m2
        assert 5 <= s.meta["n_rooms"] <= 30
        assert s.meta["n_loops"] >= 2
        widths = [w for a, b, w, opened in s.meta["doors"] if not opened]
        assert min(widths) == pytest.approx(0.7) and max(widths) <= 0.9 + 1e-9
        kinds = {o.kind for o in s.objects}
        assert {"sofa", "shelf", "table"} <= kinds and ("bed" in kinds or s.meta["n_rooms"] <= 6)
        if spec.area_m2 >= 650:
            corridors = [r for r in s.rooms if r.kind == "corridor"]
            x0, y0, x1, y1 = np.array([r.bounds for r in corridors]).T
            assert max(np.r_[x1.max() - x0.min(), y1.max() - y0.min()]) > 20  # long hallways
            assert s.meta["n_loops"] >= 8


def test_mansion_is_deterministic_and_tables_overhang():
    a, b = generate("mansion", 5, area_m2=120), generate("mansion", 5, area_m2=120)
    np.testing.assert_array_equal(a.mesh.vertices, b.mesh.vertices)
    assert a.objects == b.objects
    tables = [o for o in a.objects if o.kind in ("table", "desk")]
    assert tables and all(0.65 <= o.underside < 0.88 for o in tables)  # too low for the robot to pass under


def test_exploration_route_of_a_small_scene():
    s = get_scene("v2-house-01")
    t = scene_trajectory(s, seed=0)
    assert t is scene_trajectory(s, seed=0)
    length = t.path_length()
    assert 100 <= length <= 600
    assert footprint_free(scene_map(s), t.positions[:, :2], 0.18).all()
    again = scene_trajectory(s, seed=0, rate_hz=15.000001)
    np.testing.assert_allclose(again.positions, t.positions)
    other = scene_trajectory(s, seed=1)
    assert len(other) != len(t) or not np.allclose(other.positions, t.positions)
    tour = scene_trajectory(s, seed=0, route="tour")
    assert tour.path_length() < length / 2  # the first pass alone
    c = characteristics(s)
    assert c["trajectory_m"] == round(length, 1) and c["revisits"] >= len(s.rooms) and c["revisit_m"] > 20
    short = scene_trajectory(s, seed=0, max_length_m=30.0)
    assert 30 <= short.path_length() < 30.2
    with pytest.raises(TopoevalError, match="unknown route 'zigzag'"):
        scene_trajectory(s, route="zigzag")


def test_revisits_of_an_out_and_back_line():
    # 0 -> 15 m -> 0 along x: a sample at travel s >= 24.5 m is within 1 m of one 20 m of travel earlier
    xy = np.array([[0.0, 0.0], [15.0, 0.0], [0.0, 0.0]])
    at, hit = revisit_mask(xy)
    assert len(at) == 61
    np.testing.assert_array_equal(np.flatnonzero(hit), np.arange(49, 61))
    assert count_revisits(at, hit) == 1
    assert count_revisits(np.arange(0, 10, 0.5), np.isin(np.arange(20), [2, 3, 10])) == 2  # 3.5 m apart: two
    assert count_revisits(np.arange(0, 10, 0.5), np.isin(np.arange(20), [2, 3, 5])) == 1  # 1 m apart: one


def test_room_returns_count_entries_after_a_long_detour():
    a, b = Room.from_box("a", "bedroom", (0, -1, 10, 1)), Room.from_box("b", "corridor", (10, -1, 30, 1))
    xy = np.array([[1.0, 0.0], [29.0, 0.0], [1.0, 0.0]])  # leaves a at 9 m, is back at 47 m
    at, _, pts = revisit_mask(xy, samples=True)
    assert room_returns(at, pts, [a, b]) == 1
    short = np.array([[1.0, 0.0], [15.0, 0.0], [1.0, 0.0]])  # back after 10 m only
    at, _, pts = revisit_mask(short, samples=True)
    assert room_returns(at, pts, [a, b]) == 0
    t = Trajectory.from_planar(np.arange(3.0), np.column_stack([xy, np.zeros(3)]))
    # back at x <= 20.5 (travel >= 37.5 m) the route is within 1 m of where it was 20 m earlier
    assert route_statistics(t, [a, b]) == {"route_m": 56.0, "revisits": 1, "revisit_m": 19.0}


def test_scenes_list_suite_v2_quick():
    app = typer.Typer()
    scenes_cli.register(app)

    @app.callback()
    def _root() -> None:
        pass

    r = CliRunner().invoke(app, ["scenes", "list", "--suite", "suite-v2", "--quick", "--no-trajectory", "-q"])
    assert r.exit_code == 0, r.output
    assert "suite-v2" in r.output and "v2-house-03" in r.output and "build s" in r.output
    r = CliRunner().invoke(app, ["scenes", "list", "--quick", "--no-trajectory", "-q"])  # the default suite, as in bench
    assert "suite-v2" in r.output and "v2-house-01" in r.output
    r = CliRunner().invoke(app, ["scenes", "list", "--suite", "suite-v1", "--quick", "--no-trajectory", "-q"])
    assert "suite-v1" in r.output and "apartment-1" in r.output and "build s" not in r.output
    r = CliRunner().invoke(app, ["scenes", "list", "--suite", "v3"])
    assert r.exit_code != 0 and "unknown scene suite 'v3'" in str(r.exception)


def test_every_suite_v2_route_explores():
    # about 5 s of CPU for the whole suite: build, slice, plan
    for name in list_scenes(suite="suite-v2"):
        c = characteristics(get_scene(name))
        assert 100 <= c["trajectory_m"] <= 600.2, name
        assert c["revisits"] >= c["rooms"], name
        assert c["revisit_m"] >= 0.2 * c["trajectory_m"], name


def test_astar_paths_are_as_short_as_dijkstra():
    from scipy.sparse import csgraph

    from topoeval.scenes.planner import _grid_graph
    from topoeval.scenes.routes import _astar

    rng = np.random.default_rng(3)
    for _ in range(5):
        ok = rng.random((30, 40)) > 0.3
        clearance = rng.random(ok.shape)
        graph, cells, _ = _grid_graph(ok, clearance, 0.05)
        rows, cols = (np.asarray(v, dtype=np.int64) for v in np.unravel_index(cells, ok.shape))
        dist = csgraph.dijkstra(graph, indices=0)
        for b in rng.choice(len(cells), 20, replace=False):
            seq = _astar(graph.indptr, graph.indices, graph.data, rows, cols, 0, int(b), 0.05)
            if not np.isfinite(dist[b]):
                assert len(seq) == 0
                continue
            assert seq[0] == 0 and seq[-1] == b
            cost = sum(graph[int(u), int(v)] for u, v in zip(seq, seq[1:]))
            assert cost == pytest.approx(dist[b])
