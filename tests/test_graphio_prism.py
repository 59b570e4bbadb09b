import json
import math

import numpy as np
import pytest

from topoeval.errors import FormatError
from topoeval.graph import TopoGraph
from topoeval.graphio import detect_format, load_graph, save_graph


def prism_doc():
    """A square of 4 vertices with one diagonal, as PRISM-TopoMap writes it (both directions listed)."""
    poses = [[0.0, 0.0, 0.0], [2.0, 0.0, math.pi / 2], [2.0, 2.0, math.pi], [0.0, 2.0, -math.pi / 2]]
    links = [(0, 1), (1, 2), (2, 3), (3, 0), (0, 2)]
    adj = [[] for _ in poses]
    for i, j in links:
        for a, b in ((i, j), (j, i)):
            dx, dy = poses[b][0] - poses[a][0], poses[b][1] - poses[a][1]
            c, s = math.cos(poses[a][2]), math.sin(poses[a][2])
            adj[a].append([b, [c * dx + s * dy, -s * dx + c * dy, poses[b][2] - poses[a][2]]])
    return {"vertices": [{"pose_for_visualization": p, "descriptor": [0.1] * 8} for p in poses], "edges": adj}


@pytest.fixture
def prism_dir(tmp_path):
    d = tmp_path / "map"
    d.mkdir()
    (d / "graph.json").write_text(json.dumps(prism_doc()))
    return d


def test_content(prism_dir):
    path = prism_dir / "graph.json"
    assert detect_format(path) == "prism" and detect_format(prism_dir) == "prism"
    g = load_graph(path)
    assert (g.num_vertices, g.num_edges) == (4, 5)
    assert {tuple(e) for e in g.edges.tolist()} == {(0, 1), (1, 2), (2, 3), (0, 3), (0, 2)}
    np.testing.assert_allclose(g.positions, [[0, 0, 0], [2, 0, 0], [2, 2, 0], [0, 2, 0]])
    k = [tuple(e) for e in g.edges.tolist()].index((0, 2))
    assert g.weights[k] == pytest.approx(math.hypot(2, 2))
    assert g.vertex_attrs[1]["theta"] == pytest.approx(math.pi / 2)
    assert g.meta["source_format"] == "prism" and "dropped_duplicate_edges" not in g.meta
    assert load_graph(prism_dir).num_edges == 5


def test_round_trip(tmp_path, prism_dir):
    g = load_graph(prism_dir)
    save_graph(g, tmp_path / "again.json", "prism")
    back = load_graph(tmp_path / "again.json")
    np.testing.assert_allclose(back.positions, g.positions)
    assert {tuple(e) for e in back.edges.tolist()} == {tuple(e) for e in g.edges.tolist()}
    np.testing.assert_allclose(back.weights, g.weights)
    # a graph from elsewhere (string ids, no headings) writes too
    other = TopoGraph.from_lists([("a", (0, 0)), ("b", (3, 4))], [("a", "b")])
    save_graph(other, tmp_path / "o.json", "prism")
    assert load_graph(tmp_path / "o.json").weights.tolist() == [5.0]


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d["vertices"][1].update(pose_for_visualization=[1.0, 2.0]), "pose_for_visualization"),
    (lambda d: d["edges"][0].append([7, [0, 0, 0]]), "outside"),
    (lambda d: d["edges"][0].append("x"), "not \\[j"),
    (lambda d: d["edges"].append([]), "adjacency lists"),
])
def test_malformed(tmp_path, mutate, message):
    doc = prism_doc()
    mutate(doc)
    (tmp_path / "graph.json").write_text(json.dumps(doc))
    with pytest.raises(FormatError, match=message):
        load_graph(tmp_path / "graph.json", "prism")
