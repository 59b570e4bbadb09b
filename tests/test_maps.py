import numpy as np
import pytest
from PIL import Image

from topoeval.errors import TopoevalError
from topoeval.maps import FREE, OCCUPIED, UNKNOWN, OccupancyMap, grid_from_image, load_map, save_map


def write_map(tmp_path, pixels, **meta):
    Image.fromarray(np.asarray(pixels, np.uint8)).save(tmp_path / "m.pgm")
    y = {"image": "m.pgm", "resolution": 0.5, "origin": [1.0, 2.0, 0.0], "negate": 0,
         "occupied_thresh": 0.65, "free_thresh": 0.196, **meta}
    (tmp_path / "m.yaml").write_text("\n".join(f"{k}: {v}" for k, v in y.items()))
    return tmp_path / "m.yaml"


def test_trinary_thresholds_and_row_order(tmp_path):
    # top image row is the map's last row
    px = [[0, 254, 205], [254, 254, 100]]
    m = load_map(write_map(tmp_path, px))
    assert m.shape == (2, 3)
    assert m.grid[1].tolist() == [OCCUPIED, FREE, UNKNOWN]
    assert m.grid[0].tolist() == [FREE, FREE, UNKNOWN]  # 100: p = 0.61, between the thresholds
    assert m.resolution == 0.5 and m.origin == (1.0, 2.0, 0.0)


def test_grey_cells_choice(tmp_path):
    px = [[205, 150]]
    assert load_map(write_map(tmp_path, px)).grid.tolist() == [[UNKNOWN, UNKNOWN]]
    assert load_map(write_map(tmp_path, px), unknown_as="occupied").grid.tolist() == [[OCCUPIED, OCCUPIED]]
    assert load_map(write_map(tmp_path, px), unknown_as="free").grid.tolist() == [[FREE, FREE]]
    # thresholds overridden: 205 (p = 0.196) becomes occupied, 254 (p = 0.004) stays free
    m = load_map(write_map(tmp_path, [[205, 254]]), free_thresh=0.01, occupied_thresh=0.15)
    assert m.grid.tolist() == [[OCCUPIED, FREE]]


def test_negate_and_raw_modes():
    assert grid_from_image(np.array([[0, 255]]), negate=True).tolist() == [[FREE, OCCUPIED]]
    raw = grid_from_image(np.array([[0, 100, 50, 255]]), mode="raw")
    assert raw.tolist() == [[FREE, OCCUPIED, UNKNOWN, UNKNOWN]]


def test_values_of_the_rule_are_exact():
    # p = (255 - v) / 255; p > 0.65 occupied, p < 0.196 free
    v = np.arange(256)[None, :]
    g = grid_from_image(v)[0]
    p = (255 - np.arange(256)) / 255
    assert np.array_equal(g == OCCUPIED, p > 0.65)
    assert np.array_equal(g == FREE, p < 0.196)


def test_round_trip(tmp_path):
    g = np.array([[FREE, OCCUPIED], [UNKNOWN, FREE]], np.uint8)
    m = OccupancyMap(g, 0.05, (-3.0, 4.5, 0.0))
    path = save_map(m, tmp_path / "out.yaml")
    back = load_map(path)
    assert np.array_equal(back.grid, g) and back.resolution == 0.05 and back.origin == (-3.0, 4.5, 0.0)


def test_plain_image_needs_resolution(tmp_path):
    Image.fromarray(np.full((3, 4), 254, np.uint8)).save(tmp_path / "a.png")
    with pytest.raises(TopoevalError, match="resolution"):
        load_map(tmp_path / "a.png")
    m = load_map(tmp_path / "a.png", resolution=0.1, origin=(1, 1, 0))
    assert m.shape == (3, 4) and np.all(m.grid == FREE)


def test_bad_inputs(tmp_path):
    with pytest.raises(TopoevalError, match="not found"):
        load_map(tmp_path / "none.yaml")
    (tmp_path / "x.yaml").write_text("image: missing.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n")
    with pytest.raises(TopoevalError, match="missing.pgm"):
        load_map(tmp_path / "x.yaml")
    (tmp_path / "y.yaml").write_text("image: [unclosed\n")
    with pytest.raises(TopoevalError, match="y.yaml"):
        load_map(tmp_path / "y.yaml")
    (tmp_path / "z.yaml").write_text("resolution: 0.1\n")
    with pytest.raises(TopoevalError, match="image"):
        load_map(tmp_path / "z.yaml")
    (tmp_path / "bad.pgm").write_bytes(b"P5\n3 3\n255\n\x00")
    (tmp_path / "w.yaml").write_text("image: bad.pgm\nresolution: 0.1\n")
    with pytest.raises(TopoevalError, match="bad.pgm"):
        load_map(tmp_path / "w.yaml")


def test_world_cell_conversions():
    m = OccupancyMap(np.zeros((10, 20), np.uint8), 0.5, (1.0, 2.0, 0.0))
    rc = m.world_to_cell(np.array([[1.0, 2.0], [1.49, 2.51], [10.9, 6.9]]))
    assert rc.tolist() == [[0, 0], [1, 0], [9, 19]]
    assert np.allclose(m.cell_centers(np.array([0]), np.array([0])), [[1.25, 2.25]])
    assert m.contains(np.array([[0.99, 2.0], [1.0, 2.0], [11.0, 3.0]])).tolist() == [False, True, False]
    # a rotated origin: cell (0, 1) centre lies along the rotated x axis
    r = OccupancyMap(np.zeros((2, 2), np.uint8), 1.0, (0.0, 0.0, np.pi / 2))
    assert np.allclose(r.cell_centers(np.array([0]), np.array([1])), [[-0.5, 1.5]])
    assert r.world_to_cell(np.array([[-0.5, 1.5]])).tolist() == [[0, 1]]


def test_real_willow_map(shared_data):
    m = load_map(shared_data / "rosmap" / "willow-2010-02-18-0.10.yaml")
    assert m.shape == (608, 566) and m.resolution == 0.1
    counts = np.bincount(m.grid.ravel(), minlength=3)
    assert counts.sum() == 608 * 566 and counts[FREE] > 0 and counts[OCCUPIED] > 0
    strict = load_map(shared_data / "rosmap" / "willow-2010-02-18-0.10.yaml", unknown_as="occupied")
    assert np.sum(strict.grid == FREE) == counts[FREE]
