"""`topoeval convert` through the real entry point, and the library function under it."""

import json
import warnings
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
        frame = ["--frame", "ground_truth"] if to == "mp3d" else []
        assert main(["convert", str(csv_graph), str(out), "--to", to, *frame]) == 0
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
    box, move = trimesh.creation.box, trimesh.transformations.translation_matrix
    walls = [box((4.4, 0.2, 2.5), transform=move([2, y, 1.25])) for y in (-0.1, 3.1)]
    walls += [box((0.2, 3, 2.5), transform=move([x, 1.5, 1.25])) for x in (-0.1, 4.1)]
    room = trimesh.util.concatenate([box((4, 3, 0.1), transform=move([2, 1.5, -0.05])), *walls])
    room.export(tmp_path / "room.ply")  # z-up, as PLY files are read by default
    assert main(["convert", str(tmp_path / "room.ply"), str(tmp_path / "map.yaml"), "--resolution", "0.1"]) == 0
    m = load_map(tmp_path / "map.yaml")
    assert m.resolution == 0.1 and m.free_mask().sum() > 0 and m.occupied_mask().sum() > 0
    assert "map.yaml" in capsys.readouterr().out


# --- conversions that would lose data ----------------------------------------------------------

def _timed_graph(frame="estimate"):
    from topoeval.graph import TopoGraph

    return TopoGraph.from_lists([{"id": 1, "position": [0, 0, 0], "t": 1.5}, {"id": 2, "position": [1, 0, 0], "t": 2.5},
                                 {"id": 3, "position": [1, 1, 0]}], [(1, 2), (2, 3)], frame=frame)


def test_prism_keeps_anchor_times_in_an_extension_field(tmp_path, recwarn):
    from topoeval.graphio import save_graph

    save_graph(_timed_graph(), tmp_path / "graph.json", "prism")
    assert json.loads((tmp_path / "graph.json").read_text())["vertices"][0]["timestamp"] == 1.5
    back = load_graph(tmp_path / "graph.json")
    np.testing.assert_array_equal(back.anchor_times, [1.5, 2.5, np.nan])
    assert not [w for w in recwarn if "anchor times" in str(w.message)]


def test_ros_bag_warns_that_anchor_times_are_lost(tmp_path):
    pytest.importorskip("rosbags")
    from topoeval.graphio import save_graph
    from topoeval.graphio._loss import LossWarning

    with pytest.warns(LossWarning, match="ros-bag cannot hold anchor times; the 2 of 3 vertices"):
        save_graph(_timed_graph(), tmp_path / "g.bag", "ros-bag")
    assert load_graph(tmp_path / "g.bag").num_vertices == 3


def test_mp3d_warns_about_the_estimate_frame_and_times(tmp_path):
    from topoeval.graphio import save_graph
    from topoeval.graphio._loss import LossWarning

    with pytest.warns(LossWarning) as caught:
        save_graph(_timed_graph(), tmp_path / "c.json", "mp3d")
    messages = " ".join(str(w.message) for w in caught)
    assert "estimate frame" in messages and "mp3d cannot hold anchor times" in messages
    with warnings.catch_warnings():
        warnings.simplefilter("error", LossWarning)
        save_graph(_timed_graph("ground_truth").replace(anchor_times=np.full(3, np.nan)), tmp_path / "gt.json", "mp3d")


def test_convert_prints_the_loss(csv_graph, tmp_path, capsys):
    (tmp_path / "timed.csv").write_text("id,x,y,t\n1,0,0,1.0\n2,1,0,2.0\n")
    (tmp_path / "timed_edges.csv").write_text("u,v\n1,2\n")
    assert main(["convert", str(tmp_path / "timed.csv"), str(tmp_path / "o.json"), "--to", "mp3d"]) == 0
    err = capsys.readouterr().err
    assert "warning:" in err and "estimate frame" in err and "anchor times" in err


def test_csv_output_names_both_files_after_its_stem(csv_graph, tmp_path, capsys):
    assert main(["convert", str(csv_graph), str(tmp_path / "run.csv"), "--to", "csv"]) == 0
    out = capsys.readouterr().out
    assert (tmp_path / "run.csv").is_file() and (tmp_path / "run_edges.csv").is_file()
    assert "run.csv" in out and "run_edges.csv" in out
    back = load_graph(tmp_path / "run.csv")
    assert (back.num_vertices, back.num_edges) == (3, 2)
    # a nodes table keeps its edges beside it as before
    assert main(["convert", str(csv_graph), str(tmp_path / "sub_nodes.csv"), "--to", "csv"]) == 0
    assert (tmp_path / "sub_edges.csv").is_file() and "sub_edges.csv" in capsys.readouterr().out
