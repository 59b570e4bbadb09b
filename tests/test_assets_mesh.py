import numpy as np
import pytest

from topoeval.assets import load_scene_map, scene_kind, scene_levels
from topoeval.assets.mesh import find_levels, load_mesh_map, load_triangles, slice_level
from topoeval.errors import FormatError, InputError, TopoevalError
from topoeval.maps import FREE, OCCUPIED, UNKNOWN

trimesh = pytest.importorskip("trimesh")
box, T = trimesh.creation.box, trimesh.transformations.translation_matrix


def _room(z, top):
    """A 6 x 4 m floor slab (top at z) with 0.2 m walls up to z + top."""
    h = top
    return [box((6, 4, 0.1), transform=T([3, 2, z - 0.05])),
            box((6, 0.2, h), transform=T([3, -0.1, z + h / 2])), box((6, 0.2, h), transform=T([3, 4.1, z + h / 2])),
            box((0.2, 4, h), transform=T([-0.1, 2, z + h / 2])), box((0.2, 4, h), transform=T([6.1, 2, z + h / 2]))]


def two_storey():
    """A 6 x 4 m room (floor top at z = 0, walls 2.5 m) with a table (top at 0.75 m, no legs) and a
    shelf above robot height (1.5 m); above it a second storey (floor top at z = 3, walls 2.5 m, a
    box in one corner) under a roof whose top (z = 5.6) is no storey."""
    return trimesh.util.concatenate(
        _room(0.0, 2.5) + [box((1, 1, 0.05), transform=T([2, 2, 0.75])), box((1, 0.4, 0.05), transform=T([4.5, 3.5, 1.5]))]
        + _room(3.0, 2.5) + [box((0.5, 0.5, 0.5), transform=T([5.0, 1.0, 3.25])),
                             box((6.4, 4.4, 0.1), transform=T([3, 2, 5.55]))])


def one_storey():
    """The ground floor of `two_storey` under a flat ceiling slab (top at 2.6 m, larger than the floor)."""
    return trimesh.util.concatenate(
        _room(0.0, 2.5) + [box((1, 1, 0.05), transform=T([2, 2, 0.75])), box((6.4, 4.4, 0.1), transform=T([3, 2, 2.55]))])


Y_UP = trimesh.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0])  # z up -> y up: (x, y, z) -> (x, z, -y)


def export(mesh, path):
    """Write as a file of that type holds it: glTF y-up, the rest z-up."""
    mesh = mesh.copy()
    if path.suffix == ".glb":
        mesh.apply_transform(Y_UP)
    mesh.export(path)
    return path


def cell(m, x, y):
    r, c = m.world_to_cell(np.array([[x, y]]))[0]
    return int(m.grid[r, c])


@pytest.fixture(params=["glb", "ply", "obj"])
def mesh_file(tmp_path, request):
    return export(two_storey(), tmp_path / f"scene.{request.param}")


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
    assert cell(upper, 1.0, 1.0) == FREE and cell(upper, 5.0, 1.0) == OCCUPIED and cell(upper, -0.1, 2.0) == OCCUPIED
    # the ground floor's table and shelf are not on the upper storey's map
    assert cell(upper, 2.0, 2.0) == FREE


@pytest.mark.parametrize("kind", ["glb", "ply", "obj", "stl"])
def test_a_ceiling_is_not_a_level(tmp_path, kind):
    # the ceiling's top has the most upward area, but no walls above it
    path = export(one_storey(), tmp_path / f"one.{kind}")
    levels = scene_levels(path)
    assert len(levels) == 1 and levels[0].floor_z == pytest.approx(0.0)
    m = load_scene_map(path, resolution=0.1)
    assert cell(m, 1.0, 1.0) == FREE and cell(m, 2.0, 2.0) == OCCUPIED


def test_y_up_is_the_default_for_gltf_only(tmp_path):
    glb = export(one_storey(), tmp_path / "yup.glb")
    assert load_triangles(glb)[:, :, 2].max() == pytest.approx(2.6)
    a = load_mesh_map(glb, resolution=0.1)
    assert a.shape == (46, 66) and cell(a, 1.0, 1.0) == FREE and cell(a, 2.0, 2.0) == OCCUPIED
    # a y-up PLY needs saying so
    m = one_storey()
    m.apply_transform(Y_UP)
    m.export(tmp_path / "yup.ply")
    assert load_triangles(tmp_path / "yup.ply")[:, :, 2].max() == pytest.approx(0.2)  # read z-up: lying on its side
    assert load_mesh_map(tmp_path / "yup.ply", resolution=0.1, up="y").shape == (46, 66)


def test_x_up_file(tmp_path):
    m = one_storey()
    # z up -> x up: (x, y, z) -> (z, x, y), the inverse of the reader's turn
    m.vertices = np.asarray(m.vertices)[:, [2, 0, 1]]
    m.export(tmp_path / "xup.obj")
    tri = load_triangles(tmp_path / "xup.obj", up="x")
    np.testing.assert_allclose(tri.reshape(-1, 3), np.asarray(one_storey().vertices)[np.asarray(one_storey().faces)].reshape(-1, 3), atol=1e-6)
    assert cell(load_mesh_map(tmp_path / "xup.obj", resolution=0.1, up="x"), 1.0, 1.0) == FREE
    with pytest.raises(TopoevalError, match="up must be x, y or z"):
        load_triangles(tmp_path / "xup.obj", up="w")


def test_furniture_tops_are_not_levels():
    tri = load_triangles_from(two_storey())
    assert len(find_levels(tri)) == 2
    # without the gap, the table top (1 m^2 at 0.775 m) is still no storey: no walls around it
    loose = find_levels(tri, min_level_gap=0.5, min_area=0.5, min_fraction=0.0)
    assert [round(lv.floor_z, 3) for lv in loose] == [0.0, 3.0]


def test_storey_check():
    from topoeval.assets.mesh import is_storey

    tri = load_triangles_from(two_storey())
    assert is_storey(tri, 0.0) and is_storey(tri, 3.0)
    assert not is_storey(tri, 5.6)  # the roof: free, but no walls
    assert not is_storey(tri, 0.775)  # the table top: walls around it, but only 1 m^2
    assert is_storey(tri, 0.775, min_area=0.5, wall_share=0.0)


def load_triangles_from(mesh):
    return np.asarray(mesh.vertices)[np.asarray(mesh.faces)]


def test_big_triangles():
    floor = np.array([[[0, 0, 0], [400, 0, 0], [0, 400, 0]], [[400, 0, 0], [400, 400, 0], [0, 400, 0]]], float)
    wall = np.array([[[0, 10, 0], [400, 10, 0], [0, 10, 3]]], float)
    m = slice_level(np.concatenate([floor, wall]), 0.0, resolution=0.5)
    assert m.shape == (802, 802)  # 400 m at 0.5 m, 0.1 m padding a side (one cell)
    assert cell(m, 200, 200) == FREE and cell(m, 100, 10) == OCCUPIED


def test_not_a_mesh(tmp_path):
    (tmp_path / "x.glb").write_bytes(b"\x00\x01\x02 nothing")
    with pytest.raises(FormatError, match="not a scene asset"):
        load_scene_map(tmp_path / "x.glb")
    good = export(two_storey(), tmp_path / "g.glb")
    (tmp_path / "cut.glb").write_bytes(good.read_bytes()[:200])
    with pytest.raises(FormatError, match=r"cut\.glb: "):
        load_triangles(tmp_path / "cut.glb")


def test_clip_to_slab_keeps_the_band_part_only():
    from topoeval.assets.mesh import _normals_areas, clip_to_slab

    tri = np.array([[[0, 0, 0], [1, 0, 0], [0, 0, 3]], [[0, 0, 5], [1, 0, 5], [0, 1, 5]]], float)
    part = clip_to_slab(tri, 1.0, 2.0)
    assert part[:, :, 2].min() >= 1.0 - 1e-12 and part[:, :, 2].max() <= 2.0 + 1e-12
    assert _normals_areas(part)[1].sum() == pytest.approx(0.5)  # width 1 - z/3 over z in [1, 2]
