"""`topoeval convert` through the real entry point, and the library function under it."""

import json
from pathlib import Path

import numpy as np
import pytest

from topoeval.cli import main
from topoeval.graphio import load_graph
from topoeval.graphio.convert import convert_graph
from topoeval.maps import load_map
from topoeval.trajectory import read_tum

APARTMENT = Path(__file__).resolve().parents[2] / "shared" / "data" / "hydra" / "apartment_dsg.json"


@pytest.fixture
def csv_graph(tmp_path):
    (tmp_path / "nodes.csv").write_text("id,x,y\n1,0,0\n2,1,0\n3,1,1\n")
    (tmp_path / "edges.csv").write_text("u,v\n1,2\n2,3\n")
    return tmp_path / "nodes.csv"


def test_csv_to_each_writable_format_and_back(csv_graph, tmp_path, capsys):
    for to in ("topoeval", "node-link", "graphml", "prism", "mp3d"):
        out = tmp_path / f"out-{to}"
        assert main(["convert", str(csv_graph), str(out), "--to", to]) == 0
        g = load_graph(out)
        assert (g.num_vertices, g.num_edges) == (3, 2)
    assert "3 vertices, 2 edges" in capsys.readouterr().out


def test_frame_override(csv_graph, tmp_path):
    assert main(["convert", str(csv_graph), str(tmp_path / "g.json"), "--frame", "ground_truth"]) == 0
    assert json.loads((tmp_path / "g.json").read_text())["frame"] == "ground_truth"


def test_errors_are_one_line_and_exit_1(csv_graph, tmp_path, capsys):
    cases = [
        (["convert", str(tmp_path / "missing.json"), str(tmp_path / "o.json")], "missing.json"),
        (["convert", str(csv_graph), str(tmp_path / "o.json"), "--topic", "/graph"], "does not apply"),
        (["convert", str(csv_graph), str(tmp_path / "o.json"), "--from", "nope"], "unknown graph format"),
        (["convert", str(csv_graph), str(tmp_path / "o.json"), "--to", "hydra"], "read-only"),
        (["convert", str(csv_graph), "--trajectory-out", str(tmp_path / "t.tum")], "holds no trajectory"),
        (["convert", str(csv_graph), str(tmp_path / "o.json"), "--agent", "a"], "needs a trajectory file"),
        (["convert", str(csv_graph)], "nothing to write"),
    ]
    for argv, message in cases:
        capsys.readouterr()
        assert main(argv) == 1, argv
        err = capsys.readouterr().err.strip()
        assert err.startswith("error:") and message in err and "\n" not in err, (argv, err)


def test_list_formats(capsys):
    assert main(["convert", "--list-formats"]) == 0
    out = capsys.readouterr().out
    for name in ("hydra", "ros-bag", "prism", "mp3d", "csv", "graphml", "node-link", "topoeval", "house", "mesh"):
        assert name in out


def test_bag_graph_and_odometry(tmp_path, capsys):
    pytest.importorskip("rosbags")
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    from topoeval.graph import TopoGraph
    from topoeval.graphio.rosbag import MARKER_ARRAY, build_message, graph_markers

    ts = get_typestore(Stores.ROS1_NOETIC)
    bag = tmp_path / "run.bag"
    with Writer(bag) as w:
        g_conn = w.add_connection("/topo", MARKER_ARRAY, typestore=ts)
        o_conn = w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=ts)
        for n, t in ((3, 1), (5, 2)):
            g = TopoGraph.from_lists([(i, (float(i), 0.0)) for i in range(n)], [(i, i + 1) for i in range(n - 1)])
            w.write(g_conn, t * 10**9, ts.serialize_ros1(graph_markers(ts, g), MARKER_ARRAY))
        for k in range(4):
            msg = build_message(ts, "nav_msgs/msg/Odometry", header={"stamp": {"sec": 50 + k}, "frame_id": "odom"},
                                pose={"pose": {"position": {"x": float(k)}, "orientation": {"w": 1.0}}})
            w.write(o_conn, (k + 1) * 10**9, ts.serialize_ros1(msg, "nav_msgs/msg/Odometry"))
    out, tum = tmp_path / "g.json", tmp_path / "odom.tum"
    assert main(["convert", str(bag), str(out), "--topic", "/topo", "--time", "1.5",
                 "--trajectory-out", str(tum), "--trajectory-topic", "/odom"]) == 0
    g = load_graph(out)
    assert (g.num_vertices, g.num_edges) == (3, 2) and g.meta["source_format"] == "ros-bag"
    traj = read_tum(tum)
    np.testing.assert_allclose(traj.timestamps, [50, 51, 52, 53])
    assert "4 poses" in capsys.readouterr().out


@pytest.mark.skipif(not APARTMENT.is_file(), reason="../shared/data/hydra/apartment_dsg.json absent")
def test_real_hydra_file(tmp_path, capsys):
    out, tum = tmp_path / "apartment.json", tmp_path / "agent.tum"
    assert main(["convert", str(APARTMENT), str(out), "--trajectory-out", str(tum), "--with-room-links"]) == 0
    captured = capsys.readouterr()
    assert "185 vertices, 396 edges" in captured.out and "outdated encoding" in captured.err
    assert len(read_tum(tum)) == 102
    result = convert_graph(APARTMENT, tmp_path / "a.graphml", to_format="graphml", options={"backend": "json"})
    assert (result.vertices, result.edges, result.from_format) == (185, 396, "hydra")


def test_scene_asset_to_map(tmp_path, capsys):
    trimesh = pytest.importorskip("trimesh")
    room = trimesh.util.concatenate([
        trimesh.creation.box((4, 3, 0.1), transform=trimesh.transformations.translation_matrix([2, 1.5, -0.05])),
        trimesh.creation.box((0.2, 3, 2.5), transform=trimesh.transformations.translation_matrix([4.1, 1.5, 1.25])),
    ])
    room.export(tmp_path / "room.glb")
    assert main(["convert", str(tmp_path / "room.glb"), str(tmp_path / "map.yaml"), "--resolution", "0.1"]) == 0
    m = load_map(tmp_path / "map.yaml")
    assert m.resolution == 0.1 and m.free_mask().sum() > 0 and m.occupied_mask().sum() > 0
    assert "map.yaml" in capsys.readouterr().out
