"""External meshes and maps: export round trips, map extrusion, clear errors on bad files."""

import numpy as np
import pytest

from topoeval.errors import FormatError, TopoevalError
from topoeval.maps import OccupancyMap, load_map, save_map
from topoeval.scenes import export_scene, get_scene, load_mesh_scene, map_to_scene, open_scene, scene_map


@pytest.mark.parametrize("suffix", [".glb", ".ply", ".obj"])
def test_export_round_trip(tmp_path, suffix):
    s = get_scene("apartment-1")
    path = export_scene(s, tmp_path / f"scene{suffix}")
    back = load_mesh_scene(path)
    assert back.name == "scene" and back.floor_z == pytest.approx(0.0, abs=1e-6)
    assert back.mesh.bounds == pytest.approx(s.mesh.bounds, abs=1e-5)  # glTF is y-up on disk, z-up here
    np.testing.assert_array_equal(scene_map(back).grid, scene_map(s).grid)
    assert scene_map(back).origin == pytest.approx(scene_map(s).origin)


def test_glb_is_y_up_on_disk(tmp_path):
    import trimesh

    s = get_scene("apartment-1")
    raw = trimesh.load(str(export_scene(s, tmp_path / "a.glb")), force="mesh")
    assert raw.bounds[1, 1] == pytest.approx(s.mesh.bounds[1, 2], abs=1e-5)  # height along +y


def test_map_to_scene_gives_the_map_back(tmp_path):
    rng = np.random.default_rng(0)
    grid = rng.choice([0, 1, 2], size=(40, 70), p=[0.6, 0.3, 0.1]).astype(np.uint8)
    m = OccupancyMap(grid, 0.05, (-3.275, 1.1, 0.0))
    s = map_to_scene(m, wall_height=2.0)
    back = scene_map(s)
    np.testing.assert_array_equal(back.grid, m.grid)
    assert back.origin == pytest.approx(m.origin)
    assert s.mesh.bounds[1, 2] == pytest.approx(2.0)
    # a map_server file opens as a scene too
    yaml_path = save_map(m, tmp_path / "m.yaml")
    np.testing.assert_array_equal(scene_map(open_scene(yaml_path)).grid, load_map(yaml_path).grid)


def test_rotated_map_origin():
    grid = np.zeros((20, 30), np.uint8)
    grid[0, :] = 1
    m = OccupancyMap(grid, 0.1, (1.0, 2.0, np.pi / 2))
    s = map_to_scene(m)
    lo, hi = s.mesh.bounds
    assert lo[:2] == pytest.approx([1.0 - 2.0, 2.0]) and hi[:2] == pytest.approx([1.0, 2.0 + 3.0])


def test_bad_mesh_files(tmp_path):
    cases = {"bad.glb": b"garbage" * 10, "bad.ply": b"ply but not really", "empty.obj": b"# nothing\n", "x.txt": b"1 2 3"}
    for fname, data in cases.items():
        p = tmp_path / fname
        p.write_bytes(data)
        with pytest.raises(TopoevalError) as info:
            load_mesh_scene(p)
        msg = str(info.value)
        assert fname in msg and "\n" not in msg
    with pytest.raises(FormatError, match="no triangles"):
        load_mesh_scene(tmp_path / "empty.obj")
    with pytest.raises(TopoevalError, match="not found"):
        load_mesh_scene(tmp_path / "missing.glb")
    with pytest.raises(TopoevalError, match="export as"):
        export_scene(get_scene("apartment-1"), tmp_path / "out.stl")
