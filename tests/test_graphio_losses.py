"""Writers that cannot hold everything a graph has say so; node-link ids that are not ids are refused by name."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from topoeval.errors import FormatError
from topoeval.graph import TopoGraph
from topoeval.graphio import load_graph, save_graph
from topoeval.graphio._loss import LossWarning


def _graph(vattrs=({}, {}), eattrs=({},), weights=(np.nan,)) -> TopoGraph:
    return TopoGraph(("a", "b"), np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]), np.full(2, np.nan),
                     np.array([[0, 1]]), np.array(weights, float), "ground_truth", tuple(vattrs), tuple(eattrs), {})


def _losses(graph: TopoGraph, path, fmt: str) -> list[str]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        save_graph(graph, path, fmt)
    return [str(w.message) for w in caught if issubclass(w.category, LossWarning)]


@pytest.mark.parametrize("fmt, kept", [("prism", "theta"), ("mp3d", "height")])
def test_dropped_attributes_and_weights_are_named(tmp_path, fmt, kept):
    g = _graph(vattrs=({kept: 0.5, "label": "door"}, {}), eattrs=({"kind": "traversable"},), weights=(2.0,))
    [message] = _losses(g, tmp_path / "g.json", fmt)
    assert message == (f"{tmp_path / 'g.json'}: {fmt} cannot hold vertex attributes label; edge attributes kind; "
                       f"edge weights: they are dropped (write topoeval, node-link, graphml or csv to keep them)")


@pytest.mark.parametrize("fmt, kept", [("prism", "theta"), ("mp3d", "height")])
def test_nothing_said_when_only_kept_attributes(tmp_path, fmt, kept):
    assert _losses(_graph(vattrs=({kept: 0.25}, {})), tmp_path / "g.json", fmt) == []


@pytest.mark.parametrize("fmt", ["topoeval", "node-link", "graphml", "csv"])
def test_formats_that_keep_attributes_say_nothing(tmp_path, fmt):
    g = _graph(vattrs=({"label": "door"}, {}), eattrs=({"kind": "traversable"},), weights=(2.0,))
    path = tmp_path / ("g.csv" if fmt == "csv" else "g.graphml" if fmt == "graphml" else "g.json")
    assert _losses(g, path, fmt) == []
    back = load_graph(path)
    assert back.vertex_attrs[0]["label"] == "door" and back.edge_attrs[0]["kind"] == "traversable"


def test_ros_bag_names_what_it_drops(tmp_path):
    pytest.importorskip("rosbags")
    g = _graph(vattrs=({"label": "door"}, {}))
    [message] = _losses(g, tmp_path / "g.bag", "ros-bag")
    assert message.endswith("ros-bag cannot hold vertex attributes label: they are dropped "
                            "(write topoeval, node-link, graphml or csv to keep them)")


@pytest.mark.parametrize("doc, message", [
    ({"nodes": [{"id": [1, 2], "x": 0, "y": 0}], "links": []}, "node #0: id must be a string or a number, not a list"),
    ({"nodes": [{"id": {"a": 1}, "x": 0, "y": 0}], "links": []}, "node #0: id must be a string or a number, not an object"),
    ({"nodes": [{"id": None, "x": 0, "y": 0}], "links": []}, "node #0: id must be a string or a number, not null"),
    ({"nodes": [{"id": 1, "x": 0, "y": 0}, {"id": 2, "x": 1, "y": 0}], "links": [{"source": [1], "target": 2}]},
     "link #0: 'source' and 'target' must be vertex ids (strings or numbers), not a list"),
])
def test_node_link_ids_that_are_not_ids(tmp_path, doc, message):
    path = tmp_path / "g.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(FormatError, match=f"^{str(path)}: " + message.replace("(", r"\(").replace(")", r"\)") + "$"):
        load_graph(path)
