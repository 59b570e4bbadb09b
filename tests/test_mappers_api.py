"""The mapper interface: registry, parameters, user mappers, run_mapper's contract, the CLI.

Runs on a hand-made episode (a robot driving down a 2 m wide corridor, its points computed
exactly), so nothing here needs the ray caster.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
import pytest

from topoeval.errors import TopoevalError
from topoeval.graph import TopoGraph
from topoeval.mappers import (
    Mapper, MapperError, MapperFrame, describe_params, get_mapper, list_mappers, param, register_mapper, run_mapper,
)
from topoeval.mappers import registry as registry_module
from topoeval.maps import FREE, OCCUPIED, OccupancyMap
from topoeval.sim import EpisodeWriter, open_episode

BUILT_IN = ("skeleton", "gvd3d", "waypoint", "appearance")


def corridor_points(x: float, y: float, yaw: float) -> np.ndarray:
    """Robot-frame points of walls at y = +-1 (0 to 2.5 m high) and the floor, seen from (x, y, yaw)."""
    xs = np.arange(x - 6.0, x + 6.0, 0.05)
    zs = np.arange(0.05, 2.5, 0.1)
    wx, wz = np.meshgrid(xs, zs)
    walls = [np.column_stack([wx.ravel(), np.full(wx.size, side), wz.ravel()]) for side in (-1.0, 1.0)]
    fx, fy = np.meshgrid(xs, np.arange(-0.95, 0.96, 0.1))
    floor = np.column_stack([fx.ravel(), fy.ravel(), np.zeros(fx.size)])
    w = np.vstack(walls + [floor])
    w = w[np.hypot(w[:, 0] - x, w[:, 1] - y) < 6.0]
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = w[:, 0] - x, w[:, 1] - y
    return np.column_stack([c * dx + s * dy, -s * dx + c * dy, w[:, 2]]).astype(np.float32)


def corridor_map() -> OccupancyMap:
    res = 0.05
    g = np.full((int(2.4 / res), int(14 / res)), FREE, np.uint8)
    g[:4], g[-4:] = OCCUPIED, OCCUPIED
    return OccupancyMap(g, res, (-1.0, -1.2, 0.0))


@pytest.fixture(scope="module")
def corridor(tmp_path_factory):
    """60 frames along the corridor; the odometry drifts sideways by up to 0.3 m."""
    path = tmp_path_factory.mktemp("corridor") / "corridor.episode"
    with EpisodeWriter(path, meta={"source": "test", "scene": {"name": "corridor"}}, gt_map=corridor_map()) as w:
        for i in range(60):
            x = 0.2 * i
            w.add(i / 15.0, (x, 0.0, 0.0), (x, 0.005 * i, 0.002 * i), corridor_points(x, 0.0, 0.0))
    return open_episode(path)


def test_registry_lists_the_four_with_one_line_each():
    names = dict(list_mappers())
    for n in BUILT_IN:
        assert n in names and names[n] and "\n" not in names[n]


def test_unknown_name_and_parameter_list_the_valid_ones():
    with pytest.raises(TopoevalError, match="skeleton") as err:
        get_mapper("hydra")
    assert "gvd3d" in str(err.value) and "waypoint" in str(err.value)
    with pytest.raises(TopoevalError, match="resolution"):
        get_mapper("skeleton", resolutoin=0.1)
    with pytest.raises(TopoevalError, match="must be positive"):
        get_mapper("skeleton", resolution=-1)


def test_parameters_are_documented_and_read_from_strings():
    for n in BUILT_IN:
        m = get_mapper(n)
        for name, default, doc in describe_params(type(m).Params):
            assert doc, f"{n}.{name} has no documentation"
            assert getattr(m.params, name) == default
    m = get_mapper("skeleton", resolution="0.1", update_every="5")
    assert m.params.resolution == 0.1 and m.params.update_every == 5
    assert get_mapper("waypoint", keep_ghosts="false").params.keep_ghosts is False
    assert get_mapper("gvd3d", sensor_height="none").params.sensor_height is None
    with pytest.raises(TopoevalError, match="cannot read"):
        get_mapper("skeleton", update_every="often")


@dataclass(frozen=True)
class ChainParams:
    spacing: float = param(1.0, "metres between vertices")
    fail_at: int = param(-1, "raise on this frame (-1: never)")


class Chain(Mapper):
    """A user's own mapper: a vertex every `spacing` metres, chained."""

    name = "chain"
    description = "a vertex per metre, chained"
    Params = ChainParams

    def __init__(self, params=None, **kw):
        super().__init__(params, **kw)
        self.v: list[tuple[float, np.ndarray]] = []
        self.frames = 0

    def update(self, frame: MapperFrame) -> None:
        if self.frames == self.params.fail_at:
            raise ValueError("broken sensor")
        self.frames += 1
        p = np.asarray(frame.pose[:3])
        if not self.v or np.linalg.norm(p - self.v[-1][1]) >= self.params.spacing:
            self.v.append((frame.timestamp, p))

    def graph(self) -> TopoGraph:
        n = len(self.v)
        return TopoGraph(tuple(range(n)), np.array([p for _, p in self.v]).reshape(-1, 3), np.array([t for t, _ in self.v]),
                         np.array([(i, i + 1) for i in range(n - 1)]).reshape(-1, 2), np.full(max(n - 1, 0), np.nan))


def test_user_mapper_by_dotted_path(corridor):
    m = get_mapper("test_mappers_api:Chain", spacing=2.0)
    assert isinstance(m, Chain) and m.params.spacing == 2.0
    g = run_mapper(corridor, "test_mappers_api:Chain", params={"spacing": 2.0})
    assert g.num_vertices == 6 and g.meta["method"] == "chain" and g.meta["params"] == {"spacing": 2.0, "fail_at": -1}
    with pytest.raises(TopoevalError, match="not a topoeval.mappers.Mapper"):
        get_mapper("test_mappers_api:corridor_map")
    with pytest.raises(TopoevalError, match="cannot import"):
        get_mapper("no_such_module:Thing")


def test_user_mapper_by_entry_point(monkeypatch):
    class EP:
        name, value = "chain-ep", "test_mappers_api:Chain"

        def load(self):
            return Chain

    monkeypatch.setattr(registry_module, "entry_points", lambda group: [EP()] if group == "topoeval.mappers" else [])
    assert isinstance(get_mapper("chain-ep"), Chain)
    assert ("chain-ep", Chain.description) in list_mappers()


def test_register_mapper_decorator():
    @register_mapper
    class Once(Chain):
        name = "test-once"

    assert isinstance(get_mapper("test-once"), Once)
    with pytest.raises(TopoevalError, match="registered twice"):
        register_mapper(type("Again", (Chain,), {"name": "test-once"}))


def test_run_mapper_feeds_odometry_unless_told_gt(corridor):
    odom = run_mapper(corridor, Chain(spacing=0.5))
    gt = run_mapper(corridor, Chain(spacing=0.5), poses="gt")
    assert odom.frame == "estimate" and gt.frame == "ground_truth"
    assert odom.meta["poses"] == "odom" and gt.meta["poses"] == "gt"
    assert odom.meta["episode"]["path"].endswith("corridor.episode")
    assert np.abs(gt.positions[:, 1]).max() < 1e-9  # the ground truth runs along y = 0
    assert np.abs(odom.positions[:, 1]).max() > 0.2  # the odometry drifts sideways
    assert odom.has_anchor_times() and np.all(np.diff(odom.anchor_times) > 0)
    with pytest.raises(TopoevalError, match="poses"):
        run_mapper(corridor, Chain(), poses="slam")
    with pytest.raises(TopoevalError, match="ready mapper"):
        run_mapper(corridor, Chain(), params={"spacing": 1.0})


class SelfPosed(Chain):
    """A mapper that estimates its own poses: here in a frame turned by 0.3 rad and shifted by
    0.5 m, stated per vertex as `anchor_pose` together with the position."""

    name = "self-posed"

    def graph(self) -> TopoGraph:
        g = super().graph()
        yaw = 0.3
        c, s = math.cos(yaw), math.sin(yaw)
        rot = np.array([[c, -s], [s, c]])
        xy = g.positions[:, :2] @ rot.T + [0.0, 0.5]
        attrs = tuple({"anchor_pose": [float(x), float(y), yaw]} for x, y in xy)
        return g.replace(positions=np.column_stack([xy, g.positions[:, 2]]), vertex_attrs=attrs)


def test_own_poses_are_reconstructed_even_from_ground_truth(corridor):
    from topoeval.metrics import reconstruct_positions

    ep = corridor
    g = run_mapper(ep, SelfPosed(spacing=0.5), poses="gt")
    # the positions are the method's estimate, not the ground truth it was given
    assert g.frame == "estimate" and np.abs(g.positions[:, 1]).max() > 0.4
    pos, mode = reconstruct_positions(g, ep.gt_trajectory(), ep.gt_trajectory())
    assert mode == "se2+anchor_poses"
    np.testing.assert_allclose(pos[:, 1], 0.0, atol=1e-6)
    assert run_mapper(ep, Chain(spacing=0.5), poses="gt").frame == "ground_truth"


def test_a_failing_frame_is_reported_with_its_index(corridor):
    with pytest.raises(MapperError, match=r"failed on frame 7 .*ValueError: broken sensor"):
        run_mapper(corridor, Chain(fail_at=7))


def test_appearance_vertices_get_ground_truth_positions(corridor):
    g = run_mapper(corridor, "appearance")
    assert g.frame == "ground_truth" and g.num_vertices >= 1
    pos, _ = corridor.gt_trajectory().poses_at(g.anchor_times)
    np.testing.assert_allclose(g.positions, pos)


@pytest.mark.parametrize("method", BUILT_IN)
def test_each_mapper_on_the_corridor(corridor, method):
    m = get_mapper(method)
    sizes = []
    from topoeval.mappers import frames_for

    for i, f in enumerate(frames_for(corridor)):
        m.update(f)
        if i % 20 == 19:
            g = m.graph()  # a graph at any time, every vertex with its anchor time
            assert g.num_vertices == 0 or g.has_anchor_times()
            sizes.append(g.num_vertices)
    # (a uniform corridor looks the same everywhere: appearance may see a single place)
    assert sizes[-1] >= 1
    if method != "gvd3d":  # gvd3d rebuilds the places of its window, so its count may dip
        assert sizes == sorted(sizes)
    g = run_mapper(corridor, method, poses="gt")
    pos = g.positions
    # everything lies between the corridor's walls, within the 6 m the robot saw
    assert np.all(np.abs(pos[:, 1]) < 1.0) and np.all(pos[:, 0] > -6.5) and np.all(pos[:, 0] < 18.0)


def test_cli_map_and_methods(corridor, tmp_path, capsys):
    from topoeval.cli import main
    from topoeval.graphio import load_graph

    assert main(["methods"]) == 0
    out = capsys.readouterr().out
    for n in BUILT_IN:
        assert n in out
    assert main(["methods", "--params"]) == 0
    assert "resolution" in capsys.readouterr().out
    dest = tmp_path / "graph.json"
    assert main(["map", "--episode", str(corridor.path), "--method", "waypoint", "--poses", "gt", "--out", str(dest), "-q"]) == 0
    g = load_graph(dest)
    assert g.num_vertices > 5 and g.frame == "ground_truth" and g.has_anchor_times()
    assert json.loads(dest.read_text())
    assert main(["map", "-e", str(corridor.path), "-m", "skeleton", "-o", str(dest), "-P", "resolution=0.1", "-q"]) == 0
    assert load_graph(dest).meta["params"]["resolution"] == 0.1
    assert main(["map", "-e", str(corridor.path), "-m", "nope", "-o", str(dest), "-q"]) == 1
    assert "unknown mapper" in capsys.readouterr().err
    assert main(["map", "-e", str(corridor.path), "-m", "skeleton", "-o", str(dest), "-P", "nope=1", "-q"]) == 1


def test_frame_world_points_rotate_by_yaw_and_lift_by_the_floor():
    # pose (1, 2, floor 0.5), yaw 90 degrees: robot x is world y, robot y is world -x
    h = math.sqrt(0.5)
    frame = MapperFrame(0.0, np.array([1.0, 2.0, 0.5, 0.0, 0.0, h, h]),
                        np.array([[1.0, 0.0, 0.3], [0.0, 2.0, 0.0]], np.float32))
    np.testing.assert_allclose(frame.world_points(), [[1.0, 3.0, 0.8], [-1.0, 2.0, 0.5]], atol=1e-6)
    assert frame.world_points().dtype == np.float64
    # yaw 0: a plain shift
    still = MapperFrame(0.0, np.array([-3.0, 4.0, 0.0, 0.0, 0.0, 0.0, 1.0]), np.array([[0.5, -0.25, 1.0]], np.float32))
    np.testing.assert_array_equal(still.world_points(), [[-2.5, 3.75, 1.0]])
