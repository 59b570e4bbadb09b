import numpy as np
import pytest

from topoeval.assets import load_scene_map, scene_kind, scene_levels
from topoeval.assets.mesh import find_levels, load_mesh_map, load_triangles, slice_level
from topoeval.errors import FormatError, InputError
from topoeval.maps import FREE, OCCUPIED, UNKNOWN

trimesh = pytest.importorskip("trimesh")
box, T = trimesh.creation.box, trimesh.transformations.translation_matrix


def two_storey():
    """A 6 x 4 m room (floor top at z = 0, walls 2.5 m) with a table (top at 0.75 m, no legs), a shelf
    above robot height (1.5 m), and a 6 x 4 m upper floor (top at z = 3)."""
    parts = [box((6, 4, 0.1), transform=T([3, 2, -0.05])),
             box((6, 0.2, 2.5), transform=T([3, -0.1, 1.25])), box((6, 0.2, 2.5), transform=T([3, 4.1, 1.25])),
             box((0.2, 4, 2.5), transform=T([-0.1, 2, 1.25])), box((0.2, 4, 2.5), transform=T([6.1, 2, 1.25])),
             box((1, 1, 0.05), transform=T([2, 2, 0.75])),
             box((1, 0.4, 0.05), transform=T([4.5, 3.5, 1.5])),
             box((6, 4, 0.1), transform=T([3, 2, 2.95]))]
    return trimesh.util.concatenate(parts)


def cell(m, x, y):
    r, c = m.world_to_cell(np.array([[x, y]]))[0]
    return int(m.grid[r, c])


@pytest.fixture(params=["glb", "ply", "obj"])
def mesh_file(tmp_path, request):
    path = tmp_path / f"scene.{request.param}"
    two_storey().export(path)
    return path


def test_levels(mesh_file):
    assert scene_kind(mesh_file) == "mesh"
    levels = scene_levels(mesh_file)
    assert [lv.index for lv in levels] == [0, 1]
    assert [lv.floor_z for lv in levels] == pytest.approx([0.0, 3.0])
    assert levels[0].area == pytest.approx(24.0, rel=0.01)


def test_slice_of_the_ground_floor(mesh_file):
    m = load_scene_map(mesh_file, level=0, resolution=0.05)
    assert m.resolution == 0.05
    assert cell(m, 1.0, 1.0) == FREE
    assert cell(m, 2.0, 2.0) == OCCUPIED  # under the table top, inside the band
    assert cell(m, 4.5, 3.5) == FREE  # under the shelf, above robot height
    # the walls, solid boxes whose faces lie on cell borders: their cells are occupied, the room's are not
    assert cell(m, -0.01, 2.0) == OCCUPIED and cell(m, -0.19, 2.0) == OCCUPIED and cell(m, 3.0, 4.01) == OCCUPIED
    assert cell(m, 0.01, 2.0) == FREE and cell(m, 0.1, 2.0) == FREE
    assert cell(m, -0.3, -0.3) == UNKNOWN  # outside: no floor, no wall
    # 120 x 80 floor cells less the table's 20 x 20
    assert int(m.free_mask().sum()) == 120 * 80 - 20 * 20


def test_band_is_configurable(mesh_file):
    low = load_mesh_map(mesh_file, level=0, resolution=0.1, robot_height=0.5)
    assert cell(low, 2.0, 2.0) == FREE  # the table top at 0.75 m is above a 0.5 m robot
    tall = load_mesh_map(mesh_file, level=0, resolution=0.1, robot_height=1.8)
    assert cell(tall, 4.5, 3.5) == OCCUPIED


def test_level_choice(mesh_file):
    with pytest.raises(InputError, match="2 levels"):
        load_scene_map(mesh_file)
    upper = load_scene_map(mesh_file, level=1, resolution=0.1)
    assert cell(upper, 1.0, 1.0) == FREE and int(upper.occupied_mask().sum()) == 0


def test_y_up_file(tmp_path):
    m = two_storey()
    m.apply_transform(trimesh.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0]))  # z up -> y up
    m.export(tmp_path / "yup.glb")
    a = load_mesh_map(tmp_path / "yup.glb", level=0, resolution=0.1, up="y")
    assert cell(a, 1.0, 1.0) == FREE and cell(a, 2.0, 2.0) == OCCUPIED


def test_furniture_tops_are_not_levels():
    tri = load_triangles_from(two_storey())
    assert len(find_levels(tri)) == 2
    # only the gap keeps the table top (1 m^2 at 0.775 m) from counting as a storey
    loose = find_levels(tri, min_level_gap=0.5, min_area=0.5, min_fraction=0.0)
    assert 0.775 in [round(lv.floor_z, 3) for lv in loose]


def load_triangles_from(mesh):
    return np.asarray(mesh.vertices)[np.asarray(mesh.faces)]


def test_big_triangles():
    floor = np.array([[[0, 0, 0], [400, 0, 0], [0, 400, 0]], [[400, 0, 0], [400, 400, 0], [0, 400, 0]]], float)
    wall = np.array([[[0, 10, 0], [400, 10, 0], [0, 10, 3]]], float)
    m = slice_level(np.concatenate([floor, wall]), 0.0, resolution=0.5)
    assert m.shape == (803, 803)
    assert cell(m, 200, 200) == FREE and cell(m, 100, 10) == OCCUPIED


def test_not_a_mesh(tmp_path):
    (tmp_path / "x.glb").write_bytes(b"\x00\x01\x02 nothing")
    with pytest.raises(FormatError, match="not a scene asset"):
        load_scene_map(tmp_path / "x.glb")
    good = tmp_path / "g.glb"
    two_storey().export(good)
    (tmp_path / "cut.glb").write_bytes(good.read_bytes()[:200])
    with pytest.raises(FormatError):
        load_triangles(tmp_path / "cut.glb")


def test_clip_to_slab_keeps_the_band_part_only():
    from topoeval.assets.mesh import _normals_areas, clip_to_slab

    tri = np.array([[[0, 0, 0], [1, 0, 0], [0, 0, 3]], [[0, 0, 5], [1, 0, 5], [0, 1, 5]]], float)
    part = clip_to_slab(tri, 1.0, 2.0)
    assert part[:, :, 2].min() >= 1.0 - 1e-12 and part[:, :, 2].max() <= 2.0 + 1e-12
    assert _normals_areas(part)[1].sum() == pytest.approx(0.5)  # width 1 - z/3 over z in [1, 2]
