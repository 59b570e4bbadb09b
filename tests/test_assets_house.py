import numpy as np
import pytest

from topoeval.assets import load_scene_map, scene_kind, scene_levels
from topoeval.assets.house import house_levels, load_house_map, read_house
from topoeval.errors import FormatError, InputError
from topoeval.maps import FREE, OCCUPIED

# level 0: room A 4 x 3 m and room B 1.8 x 3 m, a 0.2 m wall between; level 1 (z = 3): room C 2 x 2 m
REGIONS = [  # (level, zlo, polygon)
    (0, 0.0, [(0, 0), (4, 0), (4, 3), (0, 3)]),
    (0, 0.0, [(4.2, 0), (6, 0), (6, 3), (4.2, 3)]),
    (1, 3.0, [(0, 0), (2, 0), (2, 2), (0, 2)]),
]


HEADER = ("H house1 x 0 0 0 0 0 0 0 3 0 2  0 0 0 0 0  0 0 0 6 3 6  0 0 0 0 0",
          "L 0 2 l  3 1.5 1  0 0 0 6 3 2.9  0 0 0 0 0",
          "L 1 1 l  1 1 4  0 0 3 2 2 5.9  0 0 0 0 0")


def house_text(regions=REGIONS, header=HEADER):
    """The records of a .house file: H and L (`header`), R, S and V per room (its floor polygon), P, C."""
    lines = ["ASCII 1.1", *header]
    v = 0
    for r, (level, zlo, poly) in enumerate(regions):
        xs, ys = [p[0] for p in poly], [p[1] for p in poly]
        lines.append(f"R {r} {level} 0 0 a  1 1 {zlo + 1}  {min(xs)} {min(ys)} {zlo} {max(xs)} {max(ys)} {zlo + 2.5}  2.5  0 0 0 0")
        lines.append(f"S {r} {r} 0 f  1 1 {zlo}  0 0 1  {min(xs)} {min(ys)} {zlo} {max(xs)} {max(ys)} {zlo}  0 0 0 0 0")
        for x, y in poly:
            lines.append(f"V {v} {r} f  {x} {y} {zlo}  0 0 1  0 0 0")
            v += 1
    lines.append("P  f4d03f729dfc49068db327584455e975  0 0 0  1 1 1.5  0 0 0 0 0")  # records the reader skips
    lines.append("C 0 1 chair 3 chair 0 0 0 0 0")
    return "\n".join(lines) + "\n"


@pytest.fixture
def house(tmp_path):
    path = tmp_path / "scan.house"
    path.write_text(house_text())
    return path


def test_records_and_levels(house):
    h = read_house(house)
    assert h.regions == {0: 0, 1: 0, 2: 1} and len(h.polygons[1]) == 4
    levels = house_levels(house)
    assert [(lv.index, lv.floor_z) for lv in levels] == [(0, 0.0), (1, 3.0)]
    assert levels[0].area == pytest.approx(4 * 3 + 1.8 * 3) and levels[1].area == pytest.approx(4.0)
    assert scene_kind(house) == "house" and scene_levels(house) == levels


def test_floor_polygons_are_free_walls_elsewhere(house):
    m = load_house_map(house, level=0, resolution=0.1, margin=0.5)
    assert m.origin[:2] == pytest.approx((-0.5, -0.5))
    assert m.shape == (40, 70)
    assert int(m.free_mask().sum()) == 40 * 30 + 18 * 30
    assert int(m.occupied_mask().sum()) == 40 * 70 - (40 * 30 + 18 * 30)
    rc = m.world_to_cell(np.array([[2.0, 1.5], [5.0, 1.5], [4.1, 1.5], [-0.2, 1.0]]))
    assert [int(m.grid[r, c]) for r, c in rc] == [FREE, FREE, OCCUPIED, OCCUPIED]
    upper = load_scene_map(house, level=1, resolution=0.1)
    assert int(upper.free_mask().sum()) == 400


def test_level_choice_is_required_with_several(house):
    with pytest.raises(InputError, match="2 levels"):
        load_house_map(house)
    with pytest.raises(InputError, match="no level 5"):
        load_house_map(house, level=5)


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace("V 1 0 f  4 0 0", "V 1 0 f  4 zero 0"), "not a number"),
    (lambda t: t.replace("S 1 1 0 f", "S 1 9 0 f"), "region 9"),
    (lambda t: t.replace("R 2 1 0 0 a", "R 2 7 0 0 a"), "level 7"),
    (lambda t: t.replace("V 0 0 f  0 0 0.0  0 0 1  0 0 0", "V 0 0 f 0"), "at least"),
    (lambda t: "something else\n" + t, "not a Matterport3D"),
])
def test_malformed(tmp_path, edit, message):
    path = tmp_path / "bad.house"
    path.write_text(edit(house_text()))
    with pytest.raises(FormatError, match=message):
        load_house_map(path, level=0)
