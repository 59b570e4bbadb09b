"""Procedural scenes and the bundled suite: determinism, sizes, rooms, doors, furniture."""

import itertools

import numpy as np
import pytest

from topoeval.errors import TopoevalError
from topoeval.scenes import GENERATORS, SUITE, SUITE_NAME, Scene, generate, get_scene, list_scenes


def test_suite_names_and_span():
    names = list_scenes()
    assert len(names) == 15 and len(set(names)) == 15
    assert SUITE_NAME == "suite-v1"
    areas = [get_scene(n).area_m2 for n in names]
    assert min(areas) <= 45 and max(areas) >= 550
    assert all(35 <= a <= 650 for a in areas)
    assert {get_scene(n).kind for n in names} == {"apartment", "house", "office"}
    assert set(list_scenes("quick")) <= set(names)
    assert all(get_scene(n).area_m2 <= 100 for n in list_scenes("quick"))


def test_get_scene_is_cached_and_accepts_seeds():
    assert get_scene("apartment-1") is get_scene("apartment-1")
    s = get_scene("office:7")
    assert isinstance(s, Scene) and s.kind == "office" and s.meta["seed"] == 7
    for bad, message in (("castle:1", "unknown scene 'castle:1'"), ("house:x", "seed after ':' must be an integer"),
                         ("nope", "unknown scene 'nope': use a suite-v1 name")):
        with pytest.raises(TopoevalError, match=message):
            get_scene(bad)


@pytest.mark.parametrize("kind", sorted(GENERATORS))
def test_generation_is_deterministic(kind):
    a, b, c = generate(kind, 11), generate(kind, 11), generate(kind, 12)
    np.testing.assert_array_equal(a.mesh.vertices, b.mesh.vertices)
    np.testing.assert_array_equal(a.mesh.faces, b.mesh.faces)
    assert a.rooms == b.rooms and a.objects == b.objects
    assert len(a.mesh.vertices) != len(c.mesh.vertices) or not np.array_equal(a.mesh.vertices, c.mesh.vertices)


@pytest.mark.parametrize("name", [s.name for s in SUITE])
def test_suite_scene_layout(name):
    s = get_scene(name)
    assert s.floor_z == 0.0
    assert abs(s.area_m2 - next(x.area_m2 for x in SUITE if x.name == name)) < 0.2 * s.area_m2
    # rooms do not overlap and doors join every room into one graph with at least one loop
    for a, b in itertools.combinations(s.rooms, 2):
        ax0, ay0, ax1, ay1 = a.bounds
        bx0, by0, bx1, by1 = b.bounds
        assert ax1 <= bx0 + 1e-6 or bx1 <= ax0 + 1e-6 or ay1 <= by0 + 1e-6 or by1 <= ay0 + 1e-6
    import networkx as nx

    g = nx.MultiGraph()
    g.add_nodes_from(r.name for r in s.rooms)
    g.add_edges_from((a, b) for a, b, _, _ in s.meta["doors"])
    assert nx.is_connected(g)
    assert s.meta["n_loops"] >= 1
    assert all(w >= 0.85 for _, _, w, _ in s.meta["doors"])
    # furniture stands inside its room
    rooms = {r.name: r for r in s.rooms}
    assert len(s.objects) >= len(s.rooms) // 2
    for o in s.objects:
        x0, y0, x1, y1 = rooms[o.room].bounds
        assert x0 - 1e-6 <= o.footprint[0] and o.footprint[2] <= x1 + 1e-6
        assert y0 - 1e-6 <= o.footprint[1] and o.footprint[3] <= y1 + 1e-6


def test_furniture_has_real_shapes():
    kinds = {o.kind for n in list_scenes() for o in get_scene(n).objects}
    assert {"table", "bed", "sofa", "counter", "shelf", "chair"} <= kinds
    tables = [o for n in list_scenes() for o in get_scene(n).objects if o.kind == "table"]
    assert all(0.65 <= t.underside <= 0.76 for t in tables)


def test_mesh_is_closed_and_outward():
    s = get_scene("apartment-1")
    m = s.mesh
    # every box and cylinder is a closed solid wound outward: the signed volume is positive
    tri = m.vertices[m.faces]
    vol = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6
    assert vol > 0
    assert m.visual.vertex_colors.shape == (len(m.vertices), 4)


def test_bad_generation_arguments():
    with pytest.raises(TopoevalError, match="area_m2 must be between 20 and 5000 m², got 5.0"):
        generate("house", 1, area_m2=5.0)
    with pytest.raises(TopoevalError, match=r"unknown scene kind 'igloo' \(known: apartment, house, mansion, office\)"):
        generate("igloo", 1)
