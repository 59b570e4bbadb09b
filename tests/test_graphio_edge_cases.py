"""Corners of the graph readers the format suites do not reach: the streaming JSON reader's byte-order
mark, empty object, deep nesting and stray separators; options and formats named by the caller; a
reader's own exception turned into a one-line error; PRISM-TopoMap folders and fields."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from topoeval.errors import FormatError, TopoevalError
from topoeval.graph import TopoGraph
from topoeval.graphio import load_graph, save_graph
from topoeval.graphio._jsonstream import read_array, read_object


def exact(text: str) -> str:
    return "^" + re.escape(text) + "$"


# --- the streaming reader ----------------------------------------------------------------------------
def test_a_byte_order_mark_is_stepped_over(tmp_path):
    (tmp_path / "a.json").write_text("\ufeff[1, 2]", encoding="utf-8")
    (tmp_path / "o.json").write_text('\ufeff{"n": 3}', encoding="utf-8")
    got = []
    read_array(tmp_path / "a.json", got.append)
    assert got == [1, 2]
    assert read_object(tmp_path / "o.json", {}) == {"n": 3, "__keys__": {"n"}}


def test_an_empty_object_has_no_members(tmp_path):
    (tmp_path / "o.json").write_text(" {  } ")
    assert read_object(tmp_path / "o.json", {"items": print}) == {"__keys__": set()}


def test_a_skipped_scalar_member(tmp_path):
    (tmp_path / "o.json").write_text('{"big": 5, "n": 1}')
    assert read_object(tmp_path / "o.json", {}, skip={"big"}) == {"n": 1, "__keys__": {"big", "n"}}


@pytest.mark.parametrize("text, message", [
    # 16 characters, the last a ',' that a member name should follow
    ('{"a": 1, "b": 2,', "truncated JSON (the file ends at character 16 inside the document)"),
    # a number where a member name belongs, at character 9
    ('{"a": 1, 2}', "malformed JSON at character 9: expected a member name"),
    # a skipped member cut inside one of its strings: the file ends at character 13
    ('{"big": ["abc', "truncated JSON (the file ends at character 13 inside the document)"),
])
def test_object_errors(tmp_path, text, message):
    path = tmp_path / "m.json"
    path.write_text(text)
    with pytest.raises(FormatError, match=exact(f"{path}: {message}")):
        read_object(path, {}, skip={"big"})


def test_array_items_need_commas(tmp_path):
    path = tmp_path / "m.json"
    path.write_text("[1; 2]")
    with pytest.raises(FormatError, match=exact(f"{path}: malformed JSON at character 2: expected ',' or ']' in "
                                                f"'document', found ';'")):
        read_array(path, lambda _: None)


def test_nesting_too_deep_for_the_decoder_is_a_format_error(tmp_path):
    path = tmp_path / "deep.json"
    path.write_text('{"a": ' + "[" * 100_000 + "]" * 100_000 + "}")
    # the value of "a" starts at character 6
    with pytest.raises(FormatError, match=exact(f"{path}: malformed JSON at character 6: nested too deeply")):
        read_object(path, {})


# --- load_graph with a named format -----------------------------------------------------------------
def nodelink(tmp_path):
    path = tmp_path / "g.json"
    path.write_text(json.dumps({"nodes": [{"id": 0, "x": 0, "y": 0}, {"id": 1, "x": 1, "y": 0}],
                                "links": [{"source": 0, "target": 1}]}))
    return path


def test_an_option_the_reader_does_not_take(tmp_path):
    with pytest.raises(TopoevalError, match=exact("graph format 'node-link' takes no option 'topic' (options: none)")):
        load_graph(nodelink(tmp_path), "node-link", topic="/graph")


def test_a_json_file_of_another_format_than_named(tmp_path):
    path = nodelink(tmp_path)
    with pytest.raises(FormatError, match=exact(f"{path}: not a topoeval graph (topoeval graph JSON v1 "
                                                                 "({'format': 'topoeval-graph', 'version': 1, ...}))")):
        load_graph(path, "topoeval")


def test_an_integer_too_long_to_convert(tmp_path):
    path = tmp_path / "g.json"
    path.write_text('{"nodes": [{"id": 1' + "0" * 5000 + ', "x": 0, "y": 0}], "links": []}')
    # Python refuses integers of more than 4300 digits (sys.get_int_max_str_digits)
    with pytest.raises(FormatError, match=exact(f"{path}: malformed JSON: a number is too long (Exceeds the limit "
                                                f"(4300 digits) for integer string conversion: value has 5001 "
                                                f"digits)")):
        load_graph(path, "node-link")


def test_a_reader_exception_becomes_a_one_line_format_error(tmp_path):
    path = tmp_path / "g.json"
    path.write_text('{"format": "topoeval-graph", "version": 1, "vertices": [], "edges": [], "meta": 5}')
    with pytest.raises(FormatError, match=exact(f"{path}: malformed topoeval graph (TypeError: 'int' object is "
                                                f"not iterable)")):
        load_graph(path)


# --- PRISM-TopoMap ------------------------------------------------------------------------------------
def test_prism_folder_without_its_graph_file(tmp_path):
    with pytest.raises(TopoevalError, match=exact(f"{tmp_path / 'graph.json'}: PRISM-TopoMap graph file not found")):
        load_graph(tmp_path, "prism")


def test_prism_written_into_a_folder_reads_back(tmp_path):
    g = TopoGraph.from_lists([("a", (0, 0)), ("b", (3, 4))], [("a", "b")])
    save_graph(g.replace(anchor_times=np.array([2.5, 2.5])), tmp_path, "prism")
    back = load_graph(tmp_path)
    assert back.ids == (0, 1) and back.positions.tolist() == [[0, 0, 0], [3, 4, 0]]
    assert back.anchor_times.tolist() == [2.5, 2.5] and back.weights.tolist() == [5.0]


@pytest.mark.parametrize("doc, message", [
    ({"vertices": [{"pose_for_visualization": [0, 0, 0], "timestamp": "soon"}], "edges": []},
     "vertex #0: 'timestamp' must be a number"),
    ({"vertices": [{"pose_for_visualization": [0, 0, 0]}], "edges": [5]},
     "edges[0] must be a list of [j, [dx, dy, dtheta]]"),
    ({"edges": []}, "not a PRISM-TopoMap graph (no 'vertices')"),
])
def test_prism_fields(tmp_path, doc, message):
    path = tmp_path / "graph.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(FormatError, match=exact(f"{path}: {message}")):
        load_graph(path, "prism")
