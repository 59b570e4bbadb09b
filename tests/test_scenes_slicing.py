"""Slicing hand-made meshes: exact cells for a box room with a table, thin walls, solids, floors."""

import numpy as np
import pytest
from scipy import ndimage

from topoeval.errors import TopoevalError
from topoeval.maps import FREE, OCCUPIED, UNKNOWN
from topoeval.scenes.geometry import MeshBuilder, boxes_arrays
from topoeval.scenes.slicing import estimate_floor_z, slice_mesh

RES = 0.05


def room_with_table(table_top=(0.72, 0.76), ceiling=False):
    """A 3 x 2 m room (inside), 0.1 m walls, a 0.8 x 0.6 m table with legs set back from the top's edge."""
    b = MeshBuilder()
    b.box((-0.1, -0.1, -0.05), (3.1, 2.1, 0.0), "floor")
    b.box((-0.1, -0.1, 0), (0.0, 2.1, 2.5), "wall")
    b.box((3.0, -0.1, 0), (3.1, 2.1, 2.5), "wall")
    b.box((0.0, -0.1, 0), (3.0, 0.0, 2.5), "wall")
    b.box((0.0, 2.0, 0), (3.0, 2.1, 2.5), "wall")
    z0, z1 = table_top
    b.box((1.0, 1.0, z0), (1.8, 1.6, z1), "wood")
    for x, y in [(1.1, 1.1), (1.65, 1.1), (1.1, 1.45), (1.65, 1.45)]:
        b.box((x, y, 0.0), (x + 0.05, y + 0.05, z0), "wood")
    if ceiling:
        b.box((-0.1, -0.1, 2.5), (3.1, 2.1, 2.55), "ceiling")
    return b.arrays()[:2]


def cells(x0, x1, y0, y1, origin=-0.1):
    """Row/col slices of the cells covering [x0, x1) x [y0, y1) on a grid whose origin is (origin, origin)."""
    c = lambda v: int(round((v - origin) / RES))
    return slice(c(y0), c(y1)), slice(c(x0), c(x1))


def test_box_room_with_table_exact_cells():
    m = slice_mesh(room_with_table(), resolution=RES, floor_z=0.0, padding=0.0)
    assert m.origin == (-0.1, -0.1, 0.0)
    assert m.shape == (44, 64)
    expected = np.full((44, 64), OCCUPIED, np.uint8)
    expected[cells(0.0, 3.0, 0.0, 2.0)] = FREE
    expected[cells(1.0, 1.8, 1.0, 1.6)] = OCCUPIED  # the whole top, not just the legs
    np.testing.assert_array_equal(m.grid, expected)


def test_robot_lower_than_the_table_sees_only_legs():
    m = slice_mesh(room_with_table(), resolution=RES, floor_z=0.0, padding=0.0, robot_height=0.6)
    expected = np.full((44, 64), OCCUPIED, np.uint8)
    expected[cells(0.0, 3.0, 0.0, 2.0)] = FREE
    for x, y in [(1.1, 1.1), (1.65, 1.1), (1.1, 1.45), (1.65, 1.45)]:
        expected[cells(x, x + 0.05, y, y + 0.05)] = OCCUPIED
    np.testing.assert_array_equal(m.grid, expected)


def test_padding_is_unknown_and_ceiling_ignored():
    m = slice_mesh(room_with_table(ceiling=True), resolution=RES, padding=0.1)
    assert m.origin == pytest.approx((-0.2, -0.2, 0.0))
    assert np.all(m.grid[:2] == UNKNOWN) and np.all(m.grid[:, -2:] == UNKNOWN)
    inner = slice_mesh(room_with_table(), resolution=RES, floor_z=0.0, padding=0.0)
    np.testing.assert_array_equal(m.grid[2:-2, 2:-2], inner.grid)


def test_floor_estimate_prefers_floor_over_ceiling_slab():
    assert estimate_floor_z(room_with_table(ceiling=True)) == pytest.approx(0.0)
    v, f = room_with_table(ceiling=True)
    assert estimate_floor_z((v + [0, 0, 1.3], f)) == pytest.approx(1.3)


def test_thick_solid_is_filled_inside():
    b = MeshBuilder()
    b.box((0, 0, -0.05), (2, 2, 0), "floor")
    b.box((0.5, 0.5, 0), (1.5, 1.5, 2.0), "white")  # a 1 m pillar through the band
    m = slice_mesh(b.arrays()[:2], resolution=RES, floor_z=0.0, padding=0.0)
    assert np.all(m.grid[cells(0.5, 1.5, 0.5, 1.5, origin=0.0)] == OCCUPIED)
    assert np.count_nonzero(m.grid == OCCUPIED) == 400


def test_object_above_the_robot_and_rug_below_the_band_are_not_obstacles():
    b = MeshBuilder()
    b.box((0, 0, -0.05), (2, 2, 0), "floor")
    b.box((0.5, 0.5, 0.0), (1.5, 1.5, 0.02), "fabric")  # a rug
    b.box((0.2, 0.2, 1.0), (1.0, 0.5, 1.05), "wood")  # a wall shelf at 1 m
    m = slice_mesh(b.arrays()[:2], resolution=RES, floor_z=0.0, padding=0.0)
    assert np.all(m.grid == FREE)


@pytest.mark.parametrize("angle", [0.0, 17.0, 30.0, 45.0, 63.0])
@pytest.mark.parametrize("thickness", [RES, 0.01, 0.0])
def test_thin_walls_never_leak(angle, thickness):
    """A wall across a room, one cell thick or thinner (down to a single plane), splits the free space."""
    v, f = boxes_arrays(np.array([[-3, -3, -0.05]]), np.array([[3, 3, 0]]))
    if thickness > 0:
        wv, wf = boxes_arrays(np.array([[-5, -thickness / 2, 0]]), np.array([[5, thickness / 2, 2.0]]))
    else:  # one double-sided-less quad: a scanned wall is often just a surface
        wv = np.array([[-5, 0, 0], [5, 0, 0], [5, 0, 2.0], [-5, 0, 2.0]], float)
        wf = np.array([[0, 1, 2], [0, 2, 3]])
    a = np.radians(angle)
    rot = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    wv = (wv + [0.013, 0.021, 0]) @ rot.T
    verts = np.vstack([v, wv])
    faces = np.vstack([f, wf + len(v)])
    m = slice_mesh((verts, faces), resolution=RES, floor_z=0.0, padding=0.0)
    labels, n = ndimage.label(m.grid == FREE, structure=np.ones((3, 3)))  # even 8-connected moves cannot cross
    assert n == 2


def test_bad_inputs():
    with pytest.raises(TopoevalError, match="mesh has no triangles"):
        slice_mesh((np.zeros((0, 3)), np.zeros((0, 3), int)))
    with pytest.raises(TopoevalError, match="resolution must be positive, got 0.0"):
        slice_mesh(room_with_table(), resolution=0.0)
    with pytest.raises(TopoevalError, match="need robot_height > floor_clearance >= 0, got 0.05 and 0.1"):
        slice_mesh(room_with_table(), robot_height=0.05, floor_clearance=0.1)
    with pytest.raises(TopoevalError, match="expected a triangle mesh, got str"):
        slice_mesh("not a mesh")
