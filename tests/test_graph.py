import json
import math
from importlib import resources

import jsonschema
import networkx as nx
import numpy as np
import pytest

from topoeval.errors import TopoevalError
from topoeval.graph import TopoGraph
from topoeval.graphio import detect_format, load_graph, save_graph


def small_graph():
    verts = [{"id": 0, "position": [0.0, 0.0, 0.0], "t": 0.5}, {"id": 1, "position": [1.0, 0.0, 0.2], "t": 1.5},
             {"id": "c", "position": [1.0, 2.0], "attributes": {"clearance": 0.4}}]
    return TopoGraph.from_lists(verts, [(0, 1, 2.0), (1, "c")], meta={"method": "test"})


def test_edges_normalised():
    g = TopoGraph.from_lists([(0, (0, 0)), (1, (1, 0))], [(0, 1), (1, 0), (1, 1)])
    assert g.edges.tolist() == [[0, 1]]
    assert g.meta["dropped_self_loops"] == 1 and g.meta["dropped_duplicate_edges"] == 1


@pytest.mark.parametrize("verts, edges, match", [
    ([(0, (0, math.nan))], [], "NaN"),
    ([(0, (0, 0))], [(0, 5)], "unknown vertex 5"),
    ([(0, (0, 0)), (0, (1, 1))], [], "duplicate vertex id 0"),
])
def test_invalid_graphs(verts, edges, match):
    with pytest.raises(TopoevalError, match=match):
        TopoGraph.from_lists(verts, edges)


def test_empty_graph_is_valid():
    g = TopoGraph.from_lists([], [])
    assert g.num_vertices == 0 and g.num_edges == 0


@pytest.mark.parametrize("fmt, name", [("topoeval", "g.json"), ("node-link", "g.nl.json"), ("graphml", "g.graphml")])
def test_round_trip_every_format(tmp_path, fmt, name):
    g = small_graph()
    save_graph(g, tmp_path / name, fmt)
    assert detect_format(tmp_path / name) == fmt
    back = load_graph(tmp_path / name)
    assert back.num_vertices == 3 and back.num_edges == 2
    assert np.allclose(back.positions, g.positions)
    assert np.allclose(back.anchor_times, g.anchor_times, equal_nan=True)
    ids = [str(i) for i in back.ids]
    assert ids == ["0", "1", "c"]
    assert back.weights[0] == 2.0 and math.isnan(back.weights[1])


def test_native_files_validate_against_the_schema(tmp_path):
    save_graph(small_graph(), tmp_path / "g.json")
    schema = json.loads(resources.files("topoeval").joinpath("schemas/graph-v1.schema.json").read_text())
    jsonschema.validate(json.loads((tmp_path / "g.json").read_text()), schema)


def test_node_link_accepts_links_and_edges_keys(tmp_path):
    nodes = [{"id": 1, "x": 0, "y": 0}, {"id": 2, "x": 1, "y": 1, "z": 0.5, "t": 3.0}]
    for key in ("links", "edges"):
        (tmp_path / "g.json").write_text(json.dumps({"nodes": nodes, key: [{"source": 1, "target": 2}]}))
        g = load_graph(tmp_path / "g.json")
        assert g.num_edges == 1 and g.positions[1].tolist() == [1, 1, 0.5] and g.anchor_times[1] == 3.0


def test_detection_by_content_not_name(tmp_path):
    save_graph(small_graph(), tmp_path / "looks_like.graphml", "topoeval")
    assert detect_format(tmp_path / "looks_like.graphml") == "topoeval"


@pytest.mark.parametrize("text, match", [
    ('{"format": "topoeval-graph", "version": 1, "vertices": [', "malformed JSON"),
    ('{"format": "topoeval-graph", "version": 9, "vertices": [], "edges": []}', "version 9"),
    ('{"format": "topoeval-graph", "version": 1, "vertices": [{"id": 0}], "edges": []}', "position"),
    ('{"nodes": [{"id": 0, "x": 0, "y": 0}], "links": [{"source": 0, "target": 7}]}', "unknown vertex 7"),
    ('{"nodes": [{"id": 0}], "links": []}', "no position"),
    ('{"whatever": 1}', "no known graph format"),
    ("hello", "not a graph file"),
])
def test_bad_graph_files(tmp_path, text, match):
    (tmp_path / "g.json").write_text(text)
    with pytest.raises(TopoevalError, match=match):
        load_graph(tmp_path / "g.json")


def test_missing_file(tmp_path):
    with pytest.raises(TopoevalError, match="not found"):
        load_graph(tmp_path / "nope.json")


def test_networkx_round_trip():
    g = small_graph()
    nxg = g.to_networkx()
    assert isinstance(nxg, nx.Graph) and nxg.nodes[0]["t"] == 0.5 and nxg.nodes["c"]["clearance"] == 0.4
    back = TopoGraph.from_networkx(nxg)
    assert back.ids == g.ids and np.allclose(back.positions, g.positions)
    assert back.vertex_attrs[2] == {"clearance": 0.4}


def test_subgraph():
    g = small_graph()
    sub = g.subgraph(np.array([True, True, False]))
    assert sub.ids == (0, 1) and sub.edges.tolist() == [[0, 1]]
