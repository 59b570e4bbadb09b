import datetime
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from topoeval.errors import FormatError, TopoevalError
from topoeval.graphio import detect_format, load_graph
from topoeval.graphio.hydra import read_hydra_trajectory
from topoeval.graphio.readers import ReadWarning, read_trajectory

dsg = pytest.importorskip("spark_dsg")

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
APARTMENT = DATA / "hydra" / "apartment_dsg.json"
needs_apartment = pytest.mark.skipif(not APARTMENT.is_file(), reason="../shared/data/hydra/apartment_dsg.json absent")

# two rooms of places along x: room 0 holds p0..p3 (x = 0..3), room 1 holds p4..p6 (x = 5..7)
PLACES_X = [0.0, 1.0, 2.0, 3.0, 5.0, 6.0, 7.0]
ROOM_OF = [0, 0, 0, 0, 1, 1, 1]
PLACE_EDGES = [(0, 1), (1, 2), (2, 3), (4, 5), (5, 6)]
AGENT_TIMES = [0.5, 1.0, 1.5, 2.0, 2.5]


def build_scene_graph():
    g = dsg.DynamicSceneGraph()
    for i, x in enumerate(PLACES_X):
        a = dsg.PlaceNodeAttributes()
        a.position = np.array([x, 0.0, 1.0 + 0.1 * i])
        a.distance = 0.4 + 0.01 * i
        a.last_update_time_ns = int((i + 1) * 1e9)
        g.add_node(dsg.DsgLayers.PLACES, dsg.NodeSymbol("p", i), a)
    for u, v in PLACE_EDGES:
        e = dsg.EdgeAttributes()
        e.weight, e.weighted = 0.3, True
        g.insert_edge(dsg.NodeSymbol("p", u), dsg.NodeSymbol("p", v), e)
    for r in (0, 1):
        a = dsg.RoomNodeAttributes()
        a.position = np.array([1.5 + 4.5 * r, 0.0, 2.0])
        g.add_node(dsg.DsgLayers.ROOMS, dsg.NodeSymbol("R", r), a)
    g.insert_edge(dsg.NodeSymbol("R", 0), dsg.NodeSymbol("R", 1))
    for i, r in enumerate(ROOM_OF):
        g.insert_edge(dsg.NodeSymbol("R", r), dsg.NodeSymbol("p", i))
    for k, t in enumerate(AGENT_TIMES):
        a = dsg.AgentNodeAttributes()
        a.position = np.array([k * 1.0, 0.1, 0.5])
        a.world_R_body = dsg.Quaternion(1.0, 0.0, 0.0, 0.0)
        a.timestamp = datetime.timedelta(seconds=t)
        g.add_node(2, dsg.NodeSymbol("a", k), a, ord("a"))
        if k:
            g.insert_edge(dsg.NodeSymbol("a", k - 1), dsg.NodeSymbol("a", k))
    return g


@pytest.fixture
def scene_json(tmp_path):
    path = tmp_path / "scene.json"
    build_scene_graph().save(str(path), include_mesh=False)
    return path


@pytest.fixture
def scene_binary(tmp_path):
    path = tmp_path / "scene.sparkdsg"
    build_scene_graph().save(str(path), include_mesh=False)
    return path


def edge_set(g):
    return {tuple(sorted((g.ids[u], g.ids[v]))) for u, v in g.edges.tolist()}


@pytest.mark.parametrize("which", ["scene_json", "scene_binary"])
def test_places_layer_from_files_spark_dsg_wrote(which, request):
    path = request.getfixturevalue(which)
    assert detect_format(path) == "hydra"
    g = load_graph(path)
    assert (g.num_vertices, g.num_edges) == (7, 5)
    assert g.ids == tuple(f"p({i})" for i in range(7))
    np.testing.assert_allclose(g.positions[:, 0], PLACES_X)
    np.testing.assert_allclose(g.anchor_times, np.arange(1, 8))
    assert g.vertex_attrs[2]["distance"] == pytest.approx(0.42)
    assert edge_set(g) == {(f"p({u})", f"p({v})") for u, v in PLACE_EDGES}
    assert g.meta["source_format"] == "hydra" and g.meta["reader"] == "spark_dsg" and g.frame == "estimate"


def test_room_links_join_nearest_places_of_adjacent_rooms(scene_json):
    g = load_graph(scene_json, with_room_links=True)
    assert g.num_edges == 6 and g.meta["room_links"] == 1
    assert ("p(3)", "p(4)") in edge_set(g)
    k = [i for i, (u, v) in enumerate(g.edges.tolist()) if {g.ids[u], g.ids[v]} == {"p(3)", "p(4)"}][0]
    assert g.edge_attrs[k] == {"kind": "room_link"}


def test_json_reader_agrees_with_spark_dsg(scene_json):
    a = load_graph(scene_json, with_room_links=True)
    b = load_graph(scene_json, with_room_links=True, backend="json")
    assert b.meta["reader"] == "json"
    assert a.ids == b.ids and edge_set(a) == edge_set(b)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.anchor_times, b.anchor_times)
    assert a.vertex_attrs == b.vertex_attrs


def test_agent_layer_is_the_trajectory(scene_json, scene_binary):
    for path in (scene_json, scene_binary):
        traj = read_trajectory(path)
        np.testing.assert_allclose(traj.timestamps, AGENT_TIMES)
        np.testing.assert_allclose(traj.positions[:, 0], np.arange(5.0))
    with pytest.raises(TopoevalError, match="no agent 'b'"):
        read_hydra_trajectory(scene_json, agent="b")


def test_file_spark_dsg_refuses_is_read_from_json_with_a_warning(scene_json, tmp_path):
    doc = json.loads(scene_json.read_text())
    doc["edges"].append(dict(doc["edges"][0]))  # a repeated edge: spark_dsg cannot insert it
    bad = tmp_path / "refused.json"
    bad.write_text(json.dumps(doc))
    with pytest.raises(RuntimeError):
        dsg.DynamicSceneGraph.load(str(bad))
    with pytest.warns(ReadWarning, match="spark_dsg refuses"):
        g = load_graph(bad)
    assert (g.num_vertices, g.num_edges, g.meta["reader"]) == (7, 5, "json")
    with pytest.raises(FormatError, match="spark_dsg cannot load"):
        load_graph(bad, backend="spark_dsg")


def test_without_spark_dsg_the_json_is_read(scene_json, monkeypatch):
    monkeypatch.setitem(sys.modules, "spark_dsg", None)  # import fails as when not installed
    with pytest.warns(ReadWarning, match="not installed"):
        g = load_graph(scene_json)
    assert (g.num_vertices, g.num_edges, g.meta["reader"]) == (7, 5, "json")


def test_suffix_does_not_matter(scene_json, scene_binary, tmp_path):
    for src, name in ((scene_json, "graph.data"), (scene_binary, "graph.json")):
        dst = tmp_path / name
        dst.write_bytes(src.read_bytes())
        assert load_graph(dst).num_vertices == 7


def test_malformed_files(scene_json, scene_binary, tmp_path):
    text = scene_json.read_text()
    (tmp_path / "cut.json").write_text(text[: len(text) // 2])
    with pytest.raises(FormatError, match=r"cut\.json: "):
        load_graph(tmp_path / "cut.json", "hydra")
    doc = json.loads(text)
    place = next(n for n in doc["nodes"] if n["attributes"]["type"] == "PlaceNodeAttributes")
    place["attributes"]["position"] = [1.0, 2.0]
    (tmp_path / "pos.json").write_text(json.dumps(doc))
    with pytest.raises(FormatError, match="position"):
        load_graph(tmp_path / "pos.json", "hydra", backend="json")
    with pytest.raises(TopoevalError, match="binary"):
        load_graph(scene_binary, "hydra", backend="json")


def _components(graph):
    """Components with more than 3 vertices (SPEC 4.1), as the metrics count them."""
    from topoeval.metrics import component_labels, count_components

    return count_components(component_labels(graph)[1], 4)


@needs_apartment
def test_real_hydra_file_matches_spark_dsg_counts():
    with pytest.warns(ReadWarning, match="outdated encoding"):
        g = load_graph(APARTMENT)
    ref = dsg.DynamicSceneGraph.load(str(APARTMENT))
    places = ref.get_layer(dsg.DsgLayers.PLACES)
    assert (g.num_vertices, g.num_edges) == (places.num_nodes(), places.num_edges()) == (185, 396)
    j = load_graph(APARTMENT, backend="json")
    assert j.ids == g.ids and edge_set(j) == edge_set(g)
    # one room: no room-room edges, so no links to add
    assert load_graph(APARTMENT, with_room_links=True, backend="json").num_edges == 396
    traj = read_trajectory(APARTMENT)
    assert len(traj) == 102 and traj.timestamps[0] == pytest.approx(3.64791)


@needs_apartment
def test_metrics_without_a_map_run_on_the_real_file():
    from topoeval.metrics import height_mask

    g = load_graph(APARTMENT, backend="json")
    assert _components(g) == 2  # sizes 181 and 4
    floor = g.positions[:, 2].min()  # the file has no floor height: measure from the lowest place
    sweep = {}
    for h in (0.5, 1.0, 1.5, 2.0, None):
        sub = g.subgraph(height_mask(g.positions, h, floor))
        sweep[h] = (sub.num_vertices, _components(sub))
    assert sweep == {0.5: (29, 2), 1.0: (57, 4), 1.5: (89, 1), 2.0: (118, 1), None: (185, 2)}
