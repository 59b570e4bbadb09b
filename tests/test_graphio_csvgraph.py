import numpy as np
import pytest

from topoeval.errors import FormatError, TopoevalError
from topoeval.graph import TopoGraph
from topoeval.graphio import detect_format, load_graph, save_graph
from topoeval.graphio.csvgraph import edges_path


def write(tmp_path, nodes, edges, prefix=""):
    (tmp_path / f"{prefix}nodes.csv").write_text(nodes)
    (tmp_path / f"{prefix}edges.csv").write_text(edges)
    return tmp_path / f"{prefix}nodes.csv"


def test_content_with_optional_columns(tmp_path):
    path = write(tmp_path, "id,x,y,z,t,label\n1,0,0,0.5,10.0,door\n2,1,0,0.5,,\n3,1,1,0.5,12.5,hall\n\n",
                 "u,v,weight\n1,2,1.0\n2,3,\n")
    assert detect_format(path) == "csv"
    g = load_graph(path)
    assert g.ids == (1, 2, 3) and (g.num_vertices, g.num_edges) == (3, 2)
    np.testing.assert_allclose(g.positions[:, 2], 0.5)
    assert g.anchor_times[0] == 10.0 and np.isnan(g.anchor_times[1])
    assert g.vertex_attrs[0] == {"label": "door"} and g.vertex_attrs[1] == {}
    assert g.weights[0] == 1.0 and np.isnan(g.weights[1])
    assert g.meta["source_format"] == "csv"


def test_two_d_string_ids_and_prefixed_names(tmp_path):
    path = write(tmp_path, "id,x,y\na,0,0\nb,2,0\nc,2,2\n", "u,v\na,b\nb,c\nc,a\n", prefix="run3_")
    assert edges_path(path).name == "run3_edges.csv"
    g = load_graph(path)
    assert g.ids == ("a", "b", "c") and g.num_edges == 3
    assert np.all(g.positions[:, 2] == 0)


def test_round_trip(tmp_path):
    g = TopoGraph.from_lists(
        [{"id": 7, "position": [0.5, 1.5, 0.25], "t": 3.0, "attributes": {"kind": "x"}},
         {"id": 8, "position": [1.5, 1.5, 0.25]}, {"id": 9, "position": [2.5, 0.0, 0.0], "t": 4.5}],
        [(7, 8, 2.0), (8, 9)])
    save_graph(g, tmp_path / "nodes.csv", "csv")
    assert (tmp_path / "edges.csv").is_file()
    back = load_graph(tmp_path / "nodes.csv")
    assert back.ids == g.ids
    np.testing.assert_array_equal(back.positions, g.positions)
    np.testing.assert_array_equal(back.anchor_times, g.anchor_times)
    np.testing.assert_array_equal(back.weights, g.weights)
    assert back.vertex_attrs[0] == {"kind": "x"}


@pytest.mark.parametrize("nodes, edges, message", [
    ("id,x,y\n1,0,0\n1,1,1\n", "u,v\n", "twice"),
    ("id,x,y\n1,0\n", "u,v\n", "columns"),
    ("id,x,y\n1,0,abc\n", "u,v\n", "not a number"),
    ("id,x,y\n1,0,0\n", "u,v\n1,5\n", "unknown vertex"),
    ("id,x,y\n1,0,0\n", "a,b\n", "header u,v"),
    ("id,x,y\n1,nan,0\n", "u,v\n", "not finite"),
])
def test_malformed(tmp_path, nodes, edges, message):
    with pytest.raises(FormatError, match=message):
        load_graph(write(tmp_path, nodes, edges), "csv")


def test_edges_table_alone_or_missing(tmp_path):
    path = write(tmp_path, "id,x,y\n1,0,0\n", "u,v\n")
    assert detect_format(tmp_path / "edges.csv") == "csv"
    with pytest.raises(TopoevalError, match="edges table"):
        load_graph(tmp_path / "edges.csv")
    (tmp_path / "edges.csv").unlink()
    with pytest.raises(TopoevalError, match="not found"):
        load_graph(path)
    (tmp_path / "links.csv").write_text("u,v\n")
    assert load_graph(path, edges=tmp_path / "links.csv").num_edges == 0
