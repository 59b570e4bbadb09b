"""Every graph format: write -> detect by content (never by name) -> read back the same graph."""

import numpy as np
import pytest

from topoeval.errors import FormatError, TopoevalError
from topoeval.graph import TopoGraph
from topoeval.graphio import detect_format, formats, load_graph, save_graph
from topoeval.graphio.readers import reader_info, trajectory_formats

WRITABLE = sorted(n for n, f in formats().items() if f.save is not None)
OPTIONAL = {"ros-bag": "rosbags"}


def sample_graph():
    return TopoGraph.from_lists(
        [{"id": i, "position": [0.5 * i, (i % 3) * 1.25, 0.1 * (i % 2)], "t": 1.0 + i} for i in range(7)],
        [(0, 1), (1, 2), (2, 3), (4, 5), (5, 6), (0, 6)])


def edge_pairs(g):
    return {tuple(sorted((g.ids[u], g.ids[v]))) for u, v in g.edges.tolist()}


def test_all_issue_formats_are_registered():
    assert {"topoeval", "node-link", "graphml", "hydra", "prism", "mp3d", "ros-bag", "csv"} <= set(formats())
    assert set(trajectory_formats()) == {"hydra", "ros-bag"}
    assert reader_info("topoeval").options == ()


@pytest.mark.parametrize("name", WRITABLE)
def test_round_trip_detected_by_content(tmp_path, name):
    if name in OPTIONAL:
        pytest.importorskip(OPTIONAL[name])
    g = sample_graph()
    path = tmp_path / "graph.data"  # one suffix for all: detection must use the content
    if name == "csv":
        path = tmp_path / "nodes.data"
    save_graph(g, path, name)
    assert detect_format(path) == name
    back = load_graph(path)
    assert back.num_vertices == 7 and back.num_edges == 6
    planar = name == "prism"  # PRISM-TopoMap poses are (x, y, theta)
    np.testing.assert_allclose(back.positions[:, : 2 if planar else 3], g.positions[:, : 2 if planar else 3], atol=1e-12)
    ids = [str(i) for i in back.ids]
    assert sorted(ids) == sorted(str(i) for i in g.ids)
    assert {tuple(sorted(map(str, e))) for e in edge_pairs(back)} == {tuple(sorted(map(str, e))) for e in edge_pairs(g)}
    if name in ("topoeval", "node-link", "graphml", "csv"):
        np.testing.assert_array_equal(back.anchor_times, g.anchor_times)


def test_unknown_content_and_names(tmp_path):
    (tmp_path / "x.json").write_text('{"something": 1}')
    with pytest.raises(FormatError, match="no known graph format"):
        load_graph(tmp_path / "x.json")
    (tmp_path / "x.bin").write_bytes(b"\x00\x01binary")
    with pytest.raises(FormatError, match="not a graph file"):
        load_graph(tmp_path / "x.bin")
    with pytest.raises(TopoevalError, match="unknown graph format"):
        load_graph(tmp_path / "x.json", "nope")
    with pytest.raises(TopoevalError, match="read-only"):
        save_graph(sample_graph(), tmp_path / "h.json", "hydra")
    (tmp_path / "folder").mkdir()
    with pytest.raises(FormatError, match="folder"):
        detect_format(tmp_path / "folder")
