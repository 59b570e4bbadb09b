import json

import numpy as np
import pytest

from topoeval.errors import FormatError
from topoeval.graphio import detect_format, load_graph, save_graph

# 5 viewpoints; "v3" is not included; edges v0-v1, v1-v2, v2-v4, v1-v3 (dropped with v3), v0-v4 listed from v4 only
LINKS = {(0, 1), (1, 2), (2, 4), (1, 3)}


def pose(x, y, z, yaw=0.0):
    c, s = np.cos(yaw), np.sin(yaw)
    m = np.eye(4)
    m[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    m[:3, 3] = [x, y, z]
    return m.reshape(-1).tolist()


def connectivity():
    n = 5
    out = []
    for i in range(n):
        row = [(min(i, j), max(i, j)) in LINKS for j in range(n)]
        if i == 4:
            row[0] = True
        out.append({"image_id": f"v{i}", "pose": pose(i * 1.5, 0.5 * i, 1.6, yaw=0.3 * i), "included": i != 3,
                    "visible": row, "unobstructed": row, "height": 1.5})
    return out


@pytest.fixture
def conn_file(tmp_path):
    path = tmp_path / "scan_connectivity.json"
    path.write_text(json.dumps(connectivity()))
    return path


def test_content(conn_file):
    assert detect_format(conn_file) == "mp3d"
    g = load_graph(conn_file)
    assert g.ids == ("v0", "v1", "v2", "v4")
    assert (g.num_vertices, g.num_edges) == (4, 4)
    pairs = {tuple(sorted((g.ids[u], g.ids[v]))) for u, v in g.edges.tolist()}
    assert pairs == {("v0", "v1"), ("v1", "v2"), ("v2", "v4"), ("v0", "v4")}
    np.testing.assert_allclose(g.positions[1], [1.5, 0.5, 0.1])  # on the floor: camera z 1.6 minus height 1.5
    assert g.frame == "ground_truth" and g.meta["excluded_viewpoints"] == 1
    cam = load_graph(conn_file, position="camera")
    assert cam.positions[1, 2] == pytest.approx(1.6)


def test_round_trip(conn_file, tmp_path):
    g = load_graph(conn_file)
    save_graph(g, tmp_path / "out.json", "mp3d")
    back = load_graph(tmp_path / "out.json")
    assert back.ids == g.ids
    np.testing.assert_allclose(back.positions, g.positions)
    assert {tuple(e) for e in back.edges.tolist()} == {tuple(e) for e in g.edges.tolist()}


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d[1].update(pose=[1.0] * 16), "not a rigid transform"),
    (lambda d: d[1].update(pose=pose(0, 0, 0)[:12]), "16 numbers"),
    (lambda d: d[2].update(pose=(np.array(pose(0, 0, 0)) * 2).tolist()), "not a rigid transform"),
    (lambda d: d[0].update(unobstructed=[True, False]), "one per viewpoint"),
    (lambda d: d[0].pop("image_id"), "image_id"),
    (lambda d: d[3].update(image_id="v1"), "twice"),
])
def test_malformed(tmp_path, mutate, message):
    doc = connectivity()
    mutate(doc)
    (tmp_path / "c.json").write_text(json.dumps(doc))
    with pytest.raises(FormatError, match=message):
        load_graph(tmp_path / "c.json", "mp3d")


def test_reflection_is_not_rigid(tmp_path):
    doc = connectivity()
    m = np.array(doc[0]["pose"]).reshape(4, 4)
    m[:3, 0] *= -1  # orthonormal, but det = -1
    doc[0]["pose"] = m.reshape(-1).tolist()
    (tmp_path / "c.json").write_text(json.dumps(doc))
    with pytest.raises(FormatError, match="rigid"):
        load_graph(tmp_path / "c.json")
