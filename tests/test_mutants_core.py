"""Exact cases for the graph, maps, trajectories and graph readers, each with its expected value
worked out by hand; chosen so that the mutation run (benchmarks/mutation.py) finds every mutant
of these modules caught (docs/testing.md)."""

from __future__ import annotations

import io
import json
import math
import re

import networkx as nx
import numpy as np
import pytest
from PIL import Image

from topoeval import maps
from topoeval.errors import FormatError, InputError, TopoevalError
from topoeval.graph import TopoGraph
from topoeval.graphio import detect_format, load_graph, save_graph
from topoeval.graphio.csvgraph import edges_path
from topoeval.maps import FREE, OCCUPIED, UNKNOWN, OccupancyMap, grid_from_image, load_map, save_map
from topoeval.trajectory import Trajectory, quat_to_yaw, read_tum, write_tum, yaw_to_quat

H = math.sqrt(0.5)


def exact(message: str) -> str:
    """A pattern that matches `message` and nothing longer."""
    return "^" + re.escape(message) + "$"


# --- maps ---------------------------------------------------------------------------------------
def write_yaml(tmp_path, pixels, lines, name="m"):
    Image.fromarray(np.asarray(pixels, np.uint8)).save(tmp_path / f"{name}.pgm")
    (tmp_path / f"{name}.yaml").write_text(f"image: {name}.pgm\n" + "".join(f"{line}\n" for line in lines))
    return tmp_path / f"{name}.yaml"


def test_yaml_defaults_origin_thresholds_negate_and_mode(tmp_path):
    # no origin, thresholds, negate or mode: (0, 0, 0), 0.65 / 0.196, not negated, trinary
    px = [[0, 50, 205, 254]]  # p = 1, 0.804, 0.196, 0.004
    m = load_map(write_yaml(tmp_path, px, ["resolution: 0.25"]))
    assert m.origin == (0.0, 0.0, 0.0) and m.resolution == 0.25
    assert m.grid.tolist() == [[OCCUPIED, OCCUPIED, UNKNOWN, FREE]]
    # the file's own thresholds: occupied above 0.9, free below 0.5
    m = load_map(write_yaml(tmp_path, px, ["resolution: 1", "occupied_thresh: 0.9", "free_thresh: 0.5"]))
    assert m.grid.tolist() == [[OCCUPIED, UNKNOWN, FREE, FREE]]
    # negate: p = v / 255
    m = load_map(write_yaml(tmp_path, px, ["resolution: 1", "negate: 1"]))
    assert m.grid.tolist() == [[FREE, UNKNOWN, OCCUPIED, OCCUPIED]]  # 50 / 255 = 0.19608: not below 0.196
    assert load_map(write_yaml(tmp_path, px, ["resolution: 1", "negate: 1"]), negate=False).grid.tolist() == \
        [[OCCUPIED, OCCUPIED, UNKNOWN, FREE]]
    # raw: v is the percentage; 101 and up unknown
    raw = load_map(write_yaml(tmp_path, [[0, 19, 20, 64, 65, 100, 101]], ["resolution: 1", "mode: raw"]))
    assert raw.grid.tolist() == [[FREE, FREE, UNKNOWN, UNKNOWN, OCCUPIED, OCCUPIED, UNKNOWN]]
    assert load_map(write_yaml(tmp_path, px, ["resolution: 1", "mode: raw"]), mode="trinary").grid.tolist() == \
        [[OCCUPIED, OCCUPIED, UNKNOWN, FREE]]
    scale = load_map(write_yaml(tmp_path, px, ["resolution: 1", "mode: scale"]))
    assert scale.grid.tolist() == [[OCCUPIED, OCCUPIED, UNKNOWN, FREE]]
    # a two-number origin gets yaw 0; keyword arguments override the file
    m = load_map(write_yaml(tmp_path, px, ["resolution: 1", "origin: [2.5, -1]"]))
    assert m.origin == (2.5, -1.0, 0.0)
    m = load_map(write_yaml(tmp_path, px, ["resolution: 1", "origin: [2.5, -1, 0]"]), resolution=0.5,
                 origin=(1.0, 2.0, 0.5))
    assert m.resolution == 0.5 and m.origin == (1.0, 2.0, 0.5)


def test_raw_and_trinary_boundaries_are_inclusive_where_documented():
    # raw: >= occupied_thresh*100 occupied, <= free_thresh*100 free
    assert grid_from_image(np.array([[50, 30]]), mode="raw", occupied_thresh=0.5, free_thresh=0.3).tolist() == \
        [[OCCUPIED, FREE]]
    # trinary: strictly above / below (p = 0.2 and 0.6 exactly from v = 204 and 102)
    assert grid_from_image(np.array([[204, 102]]), occupied_thresh=0.6, free_thresh=0.2).tolist() == \
        [[UNKNOWN, UNKNOWN]]
    assert grid_from_image(np.array([[51]]), negate=True, occupied_thresh=0.6, free_thresh=0.2).tolist() == [[UNKNOWN]]
    assert grid_from_image(np.array([[52]]), negate=True, occupied_thresh=0.6, free_thresh=0.21).tolist() == [[FREE]]
    assert grid_from_image(np.array([[205]]), mode="scale").tolist() == [[UNKNOWN]]
    g = grid_from_image(np.array([[205, 0]], np.uint8))
    assert g.dtype == np.uint8 and g.tolist() == [[UNKNOWN, OCCUPIED]]
    with pytest.raises(TopoevalError, match=exact("unknown map mode 'grey' (trinary, scale or raw)")):
        grid_from_image(np.array([[0]]), mode="grey")  # type: ignore[arg-type]
    with pytest.raises(TopoevalError, match=exact("unknown_as must be unknown, occupied or free, got 'maybe'")):
        grid_from_image(np.array([[0]]), unknown_as="maybe")  # type: ignore[arg-type]


def test_plain_images_of_every_kind(tmp_path):
    grey = np.array([[0, 254], [205, 254]], np.uint8)
    for name, fmt in (("a.pgm", "PPM"), ("a.png", "PNG")):
        Image.fromarray(grey).save(tmp_path / name, format=fmt)
        m = load_map(tmp_path / name, resolution=0.5)
        assert m.origin == (0.0, 0.0, 0.0) and m.grid.tolist() == [[UNKNOWN, FREE], [OCCUPIED, FREE]]
    # an ASCII PGM (P2) is an image too
    (tmp_path / "b.pgm").write_text("P2\n2 1\n255\n0 254\n")
    assert load_map(tmp_path / "b.pgm", resolution=1.0).grid.tolist() == [[OCCUPIED, FREE]]
    # a JPEG of a flat grey: still an image, read as grey levels
    Image.fromarray(np.full((8, 8), 254, np.uint8)).save(tmp_path / "c.jpg", format="JPEG", quality=100)
    assert np.all(load_map(tmp_path / "c.jpg", resolution=1.0, origin=(1, 2, 0)).grid == FREE)
    with pytest.raises(TopoevalError, match=exact(f"{tmp_path / 'c.jpg'}: a plain image map needs a resolution "
                                                  "(--resolution)")):
        load_map(tmp_path / "c.jpg")


def test_image_modes_are_read_as_grey_levels(tmp_path):
    # 16 bits: scaled by 255 / 65535; 65535 is white, 0 black, 32896 rounds to 128 (p = 0.498: unknown)
    Image.fromarray(np.array([[0, 65535, 32896]], np.uint16)).save(tmp_path / "w.png")
    assert maps._read_image(tmp_path / "w.png").tolist() == [[0, 255, 128]]
    assert maps._read_image(tmp_path / "w.png").dtype == np.uint8
    # 32-bit integer images beyond 16 bits are refused
    Image.fromarray(np.array([[0, 70000]], np.int32), mode="I").save(tmp_path / "i.tiff")
    with pytest.raises(FormatError, match=exact(f"{tmp_path / 'i.tiff'}: grey levels outside 0..65535; a map image "
                                                "has 8 or 16 bits per pixel")):
        maps._read_image(tmp_path / "i.tiff")
    # colour: the mean of the channels, alpha ignored: (30 + 60 + 91) / 3 = 60.33 -> 60
    Image.fromarray(np.array([[[30, 60, 91, 0], [255, 255, 255, 255]]], np.uint8), "RGBA").save(tmp_path / "c.png")
    assert maps._read_image(tmp_path / "c.png").tolist() == [[60, 255]]
    Image.fromarray(np.array([[[0, 0, 3], [9, 9, 9]]], np.uint8), "RGB").save(tmp_path / "rgb.png")
    out = maps._read_image(tmp_path / "rgb.png")
    assert out.tolist() == [[1, 9]] and out.dtype == np.uint8
    # palette and 1-bit images through their grey conversion
    p = Image.fromarray(np.array([[0, 1]], np.uint8), "P")
    p.putpalette([0, 0, 0, 255, 255, 255] + [0] * 762)
    p.save(tmp_path / "p.png")
    assert maps._read_image(tmp_path / "p.png").tolist() == [[0, 255]]
    Image.fromarray(np.array([[0, 255]], np.uint8)).convert("1").save(tmp_path / "one.png")
    assert maps._read_image(tmp_path / "one.png").tolist() == [[0, 255]]
    # floating point: refused
    Image.fromarray(np.array([[0.5]], np.float32), mode="F").save(tmp_path / "f.tiff")
    with pytest.raises(FormatError, match=exact(f"{tmp_path / 'f.tiff'}: floating-point image; a map image has 8 or "
                                                "16 bits per pixel")):
        maps._read_image(tmp_path / "f.tiff")
    # one pixel wide is a map
    Image.fromarray(np.array([[7], [9]], np.uint8)).save(tmp_path / "thin.png")
    assert maps._read_image(tmp_path / "thin.png").tolist() == [[7], [9]]


def test_image_size_limit_counts_cells(tmp_path, monkeypatch):
    monkeypatch.setattr(maps, "MAX_MAP_CELLS", 12)
    Image.fromarray(np.zeros((3, 4), np.uint8)).save(tmp_path / "ok.png")
    assert maps._read_image(tmp_path / "ok.png").shape == (3, 4)  # 12 cells: at the limit
    Image.fromarray(np.zeros((1, 13), np.uint8)).save(tmp_path / "big.png")
    with pytest.raises(FormatError, match=exact(f"{tmp_path / 'big.png'}: image of 13 x 1 pixels is larger than the "
                                                "12 cells a map may have")):
        maps._read_image(tmp_path / "big.png")
    assert Image.MAX_IMAGE_PIXELS is not None  # Pillow's own limit is back after reading
    import PIL.Image
    saved = PIL.Image.MAX_IMAGE_PIXELS
    with maps._no_pillow_limit(PIL.Image):
        assert PIL.Image.MAX_IMAGE_PIXELS is None
    assert PIL.Image.MAX_IMAGE_PIXELS == saved


def test_map_error_messages_are_exact(tmp_path):
    (tmp_path / "bad.pgm").write_bytes(b"P5\n3 3\n255\n\x00")
    with pytest.raises(FormatError, match=rf"^{re.escape(str(tmp_path / 'bad.pgm'))}: not a readable image \(\S.*\S\)$"):
        load_map(tmp_path / "bad.pgm", resolution=1.0)
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(FormatError, match=exact(f"{tmp_path / 'list.yaml'}: not a map_server YAML (expected a mapping "
                                                "with image, resolution, origin)")):
        load_map(tmp_path / "list.yaml")
    (tmp_path / "y.yaml").write_text("image: [unclosed\n")
    with pytest.raises(FormatError, match=rf"^{re.escape(str(tmp_path / 'y.yaml'))}: malformed YAML \(while parsing"):
        load_map(tmp_path / "y.yaml")
    (tmp_path / "z.yaml").write_text("image: m.pgm\n")
    with pytest.raises(FormatError, match=exact(f"{tmp_path / 'z.yaml'}: map YAML lacks 'resolution'")):
        load_map(tmp_path / "z.yaml")
    (tmp_path / "x.yaml").write_text("image: missing.pgm\nresolution: 0.1\n")
    with pytest.raises(TopoevalError, match=exact(f"{tmp_path / 'x.yaml'}: map image 'missing.pgm' not found "
                                                  f"(looked at {tmp_path / 'missing.pgm'})")):
        load_map(tmp_path / "x.yaml")
    px = [[0]]
    cases = [
        (["resolution: fine"], "bad value in map YAML (could not convert string to float: 'fine')"),
        (["resolution: -1"], "resolution must be positive, got -1"),
        (["resolution: 1", "origin: [1, 2, 3, 4]"],
         "origin must be [x, y, yaw] of finite numbers (metres, radians), got [1, 2, 3, 4]"),
        (["resolution: 1", "origin: [1, .nan, 0]"],
         "origin must be [x, y, yaw] of finite numbers (metres, radians), got [1, nan, 0]"),
        (["resolution: 1", "origin: [1.0e+8, 0, 0]"],
         "origin must be [x, y, yaw] of finite numbers (metres, radians), got [100000000.0, 0, 0]"),
        (["resolution: 0.00001"], "resolution 1e-05 m per cell is outside 0.0001..1000"),
        (["resolution: 2000"], "resolution 2000.0 m per cell is outside 0.0001..1000"),
        (["resolution: 1", "free_thresh: 0.7"], "need 0 <= free_thresh <= occupied_thresh <= 1, got 0.7, 0.65"),
        (["resolution: 1", "mode: grey"], "unknown mode 'grey' (trinary, scale or raw)"),
    ]
    for lines, message in cases:
        path = write_yaml(tmp_path, px, lines)
        with pytest.raises(FormatError, match=exact(f"{path}: {message}")):
            load_map(path)
    # the limits themselves are allowed
    assert load_map(write_yaml(tmp_path, px, ["resolution: 0.0001", "origin: [1e7, -1e7, 0]"])).resolution == 1e-4
    assert load_map(write_yaml(tmp_path, px, ["resolution: 1000", "free_thresh: 0.65"])).resolution == 1000.0


def test_save_map_writes_map_server_files(tmp_path):
    m = OccupancyMap(np.array([[FREE, OCCUPIED, UNKNOWN]], np.uint8), 0.05, (-3.0, 4.5, 0.25))
    path = save_map(m, tmp_path / "out.txt")
    assert path == tmp_path / "out.yaml"
    assert path.read_text() == ("image: out.pgm\nmode: trinary\nresolution: 0.05\norigin:\n- -3.0\n- 4.5\n- 0.25\n"
                                "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    assert np.asarray(Image.open(tmp_path / "out.pgm")).tolist() == [[254, 0, 205]]
    assert (tmp_path / "out.pgm").read_bytes().startswith(b"P5")
    assert save_map(m, tmp_path / "b.yml") == tmp_path / "b.yml"
    assert save_map(m, tmp_path / "c.YAML") == tmp_path / "c.YAML"


def test_occupancy_map_checks_and_queries():
    with pytest.raises(TopoevalError, match=exact("map grid must be a non-empty 2D array, got shape (3,)")):
        OccupancyMap(np.zeros(3, np.uint8), 1.0)
    with pytest.raises(TopoevalError, match=exact("map grid must be a non-empty 2D array, got shape (0, 2)")):
        OccupancyMap(np.zeros((0, 2), np.uint8), 1.0)
    with pytest.raises(TopoevalError, match=exact("map grid values must be FREE (0), OCCUPIED (1) or UNKNOWN (2)")):
        OccupancyMap(np.array([[3]]), 1.0)
    for res in (0.0, math.inf):
        with pytest.raises(TopoevalError, match=exact(f"map resolution must be a positive number, got {res}")):
            OccupancyMap(np.zeros((1, 1)), res)
    with pytest.raises(TopoevalError, match=exact("map origin must be (x, y, yaw), got (1, 2, 3, 4)")):
        OccupancyMap(np.zeros((1, 1)), 1.0, (1, 2, 3, 4))  # type: ignore[arg-type]
    with pytest.raises(TopoevalError, match=exact("map origin must be (x, y, yaw), got (1, nan, 0)")):
        OccupancyMap(np.zeros((1, 1)), 1.0, (1, math.nan, 0))
    one = OccupancyMap(np.array([[UNKNOWN]]), 2)
    assert one.grid.dtype == np.uint8 and one.resolution == 2.0 and isinstance(one.resolution, float)
    assert OccupancyMap(np.zeros((1, 1)), 1.0, (1, 2)).origin == (1.0, 2.0, 0.0)  # type: ignore[arg-type]
    g = np.array([[FREE, OCCUPIED, UNKNOWN], [OCCUPIED, FREE, FREE]], np.uint8)
    m = OccupancyMap(g, 0.5, (1.0, 2.0, 0.0), source="m.yaml")
    assert not m.grid.flags.writeable and m.shape == (2, 3) and m.height == 2 and m.width == 3
    assert m.cell_area == 0.25 and m.extent() == (1.0, 2.5, 2.0, 3.0)
    assert m.free_mask().tolist() == [[True, False, False], [False, True, True]]
    assert m.occupied_mask().tolist() == [[False, True, False], [True, False, False]]
    assert m.unknown_mask().tolist() == [[False, False, True], [False, False, False]]
    assert m.blocked_mask().tolist() == [[False, True, True], [True, False, False]]
    assert m.blocked_mask("occupied").tolist() == [[False, True, True], [True, False, False]]
    assert m.blocked_mask("free").tolist() == [[False, True, False], [True, False, False]]
    w = m.with_grid(np.zeros((1, 2), np.uint8))
    assert (w.shape, w.resolution, w.origin, w.source) == ((1, 2), 0.5, (1.0, 2.0, 0.0), "m.yaml")
    # the upper edges: row height-1 / col width-1 are on the grid, height / width are not
    pts = np.array([[2.49, 2.99], [2.5, 2.0], [1.0, 3.0], [0.99, 2.0], [1.0, 1.99]])
    assert m.contains(pts).tolist() == [True, False, False, False, False]
    assert m.world_to_cell(np.array([[2.49, 2.99, 7.0]])).dtype == np.int64
    np.testing.assert_array_equal(m.cell_centers(np.array([1, 0]), np.array([2, 0])), [[2.25, 2.75], [1.25, 2.25]])


def test_rotated_origin_round_trips_exactly():
    # yaw 90 degrees about the origin (1, 2): cell axis u is world +y, v is world -x
    m = OccupancyMap(np.zeros((4, 4), np.uint8), 0.5, (1.0, 2.0, math.pi / 2))
    world = m.cell_to_world_continuous(np.array([[2.0, 0.0], [0.0, 2.0], [1.0, 3.0]]))
    np.testing.assert_allclose(world, [[1.0, 3.0], [0.0, 2.0], [-0.5, 2.5]], atol=1e-12)
    back = m.world_to_cell_continuous(np.array([[1.0, 3.0, 9.0], [0.0, 2.0, 9.0], [-0.5, 2.5, 9.0]]))
    np.testing.assert_allclose(back, [[2.0, 0.0], [0.0, 2.0], [1.0, 3.0]], atol=1e-12)
    # yaw 0 with a non-unit origin: a plain shift and scale
    s = OccupancyMap(np.zeros((2, 2), np.uint8), 0.5, (1.0, 1.0, 0.0))
    np.testing.assert_array_equal(s.world_to_cell_continuous(np.array([[2.0, 1.5]])), [[2.0, 1.0]])
    np.testing.assert_array_equal(s.cell_to_world_continuous(np.array([[2, 1]])), [[2.0, 1.5]])


# --- trajectories --------------------------------------------------------------------------------
def three_poses(source=""):
    # t = 0, 1, 3 at (0,0,0), (2,0,0), (2,4,2); yaw 0, 90, 90 degrees
    return Trajectory.from_planar([0.0, 1.0, 3.0], [[0, 0, 0], [2, 0, math.pi / 2], [2, 4, math.pi / 2]],
                                  source=source).__class__(
        np.array([0.0, 1.0, 3.0]), np.array([[0, 0, 0], [2, 0, 0], [2, 4, 2.0]]),
        yaw_to_quat(np.array([0.0, math.pi / 2, math.pi / 2])), source)


def test_poses_at_interpolates_exactly():
    t = three_poses()
    pos, q = t.poses_at([0.0, 0.25, 1.0, 2.0, 3.0])
    np.testing.assert_allclose(pos, [[0, 0, 0], [0.5, 0, 0], [2, 0, 0], [2, 2, 1], [2, 4, 2]], atol=1e-12)
    np.testing.assert_allclose(quat_to_yaw(q), [0, math.pi / 8, math.pi / 2, math.pi / 2, math.pi / 2], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    # slerp, not a normalised linear blend: a quarter of the way from 0 to 90 degrees is 22.5 degrees
    np.testing.assert_allclose(q[1], [0, 0, math.sin(math.pi / 16), math.cos(math.pi / 16)], atol=1e-12)
    # scalar and list inputs alike
    assert t.poses_at(0.25)[0].shape == (1, 3)


def test_slerp_takes_the_short_way_round():
    # the second quaternion stored with the opposite sign: the same rotation
    t = Trajectory(np.array([0.0, 1.0]), np.zeros((2, 3)), np.array([[0, 0, 0, 1.0], [0, 0, -H, -H]]))
    _, q = t.poses_at([0.5])
    assert abs(float(np.dot(q[0], [0, 0, math.sin(math.pi / 8), math.cos(math.pi / 8)]))) == pytest.approx(1, abs=1e-12)
    # nearly equal rotations (angle below 1e-8): a linear blend
    e = 1e-9
    t = Trajectory(np.array([0.0, 1.0]), np.zeros((2, 3)), np.array([[0, 0, 0, 1.0], [0, 0, e, 1.0]]))
    _, q = t.poses_at([0.5])
    np.testing.assert_allclose(q[0], [0, 0, e / 2, 1.0], atol=1e-15)
    # half way between 0 and 180 degrees about z: 90 degrees
    t = Trajectory(np.array([0.0, 2.0]), np.zeros((2, 3)), np.array([[0, 0, 0, 1.0], [0, 0, 1.0, 0]]))
    _, q = t.poses_at([1.0, 0.5])
    np.testing.assert_allclose(q, [[0, 0, H, H], [0, 0, math.sin(math.pi / 8), math.cos(math.pi / 8)]], atol=1e-12)


def test_poses_at_tolerance_edges():
    t = three_poses()
    pos, _ = t.poses_at([3.25, -0.25], tolerance=0.25)  # exactly at the tolerance: the end poses
    np.testing.assert_array_equal(pos, [[2, 4, 2], [0, 0, 0]])
    for bad in (3.2500001, -0.2500001):
        with pytest.raises(InputError, match=exact(f"trajectory: no pose within 0.25 s of 1 timestamp(s), first "
                                                   f"{bad:.6f} (trajectory spans 0.000000 .. 3.000000)")):
            t.poses_at([0.0, bad], tolerance=0.25)
    named = three_poses("run.tum")
    with pytest.raises(InputError, match=exact("run.tum: no pose within 0.05 s of 2 timestamp(s), first 5.000000 "
                                               "(trajectory spans 0.000000 .. 3.000000)")):
        named.poses_at([5.0, 6.0])
    # the default tolerance is 0.05 s
    named.poses_at([3.05 - 1e-9])
    with pytest.raises(InputError, match="no pose within 0.05 s"):
        named.poses_at([3.0625])
    empty = Trajectory(np.zeros(0), np.zeros((0, 3)), np.zeros((0, 4)))
    with pytest.raises(InputError, match=exact("trajectory: is empty, cannot look up poses")):
        empty.poses_at([0.0])
    with pytest.raises(InputError, match=exact("e.tum: is empty, cannot look up poses")):
        Trajectory(np.zeros(0), np.zeros((0, 3)), np.zeros((0, 4)), "e.tum").poses_at([0.0])


def test_poses_at_without_interpolation_takes_the_nearest():
    t = three_poses()
    pos, q = t.poses_at([0.5, 0.5000001, 2.0, 2.25, 3.0, 0.0], tolerance=1.0, interpolate=False)
    # a tie goes to the earlier pose
    np.testing.assert_array_equal(pos, [[0, 0, 0], [2, 0, 0], [2, 0, 0], [2, 4, 2], [2, 4, 2], [0, 0, 0]])
    np.testing.assert_allclose(quat_to_yaw(q), [0, math.pi / 2, math.pi / 2, math.pi / 2, math.pi / 2, 0], atol=1e-12)
    pos[0, 0] = 9.0  # a copy, not a view of the trajectory
    assert t.positions[0, 0] == 0.0
    with pytest.raises(InputError, match="no pose within 0.4 s of 1 timestamp"):
        t.poses_at([2.0], tolerance=0.4, interpolate=False)


def test_matrices_path_length_planar():
    t = three_poses()
    m = t.matrices_at([1.0, 2.0])
    np.testing.assert_allclose(m[0], [[0, -1, 0, 2], [1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], atol=1e-12)
    np.testing.assert_allclose(m[1, :3, 3], [2, 2, 1], atol=1e-12)
    with pytest.raises(InputError, match="no pose within 0.01 s"):
        t.matrices_at([5.0], tolerance=0.01)
    np.testing.assert_array_equal(t.matrices_at([3.25], tolerance=0.25)[0, :3, 3], [2, 4, 2])
    assert t.path_length() == pytest.approx(2.0 + math.sqrt(20.0), abs=1e-12)
    np.testing.assert_allclose(t.planar(), [[0, 0, 0], [2, 0, math.pi / 2], [2, 4, math.pi / 2]], atol=1e-12)
    assert t.is_planar()
    tilted = Trajectory(np.array([0.0]), np.zeros((1, 3)), np.array([[1.5e-6, 0, 0, 1.0]]))
    assert not tilted.is_planar() and tilted.is_planar(tol=2e-6)
    assert not tilted.is_planar(tol=float(tilted.quaternions[0, 0]))  # strictly below the tolerance
    pitched = Trajectory(np.array([0.0]), np.zeros((1, 3)), np.array([[0, 1.5e-6, 0, 1.0]]))
    assert not pitched.is_planar() and not pitched.is_planar(tol=float(pitched.quaternions[0, 1]))


def test_trajectory_construction():
    p = Trajectory.from_planar([0, 1], [[1, 2, math.pi / 2], [3, 4, 0]], z=0.5, source="p.tum")
    assert p.source == "p.tum" and p.timestamps.dtype == np.float64
    np.testing.assert_allclose(p.positions, [[1, 2, 0.5], [3, 4, 0.5]])
    np.testing.assert_allclose(p.quaternions, [[0, 0, H, H], [0, 0, 0, 1]], atol=1e-12)
    assert Trajectory.from_planar([0], [1, 2, 0]).positions.tolist() == [[1.0, 2.0, 0.0]]
    # quaternions are normalised; the arrays are frozen
    t = Trajectory(np.array([0.0]), np.zeros((1, 3)), np.array([[0, 0, 0, 2.0]]))
    assert t.quaternions.tolist() == [[0, 0, 0, 1.0]]
    assert not (t.timestamps.flags.writeable or t.positions.flags.writeable or t.quaternions.flags.writeable)
    with pytest.raises(InputError, match=exact("a.tum: timestamps must increase strictly (row 3: 1.0 after 2.0)")):
        Trajectory(np.array([0.0, 2.0, 1.0]), np.zeros((3, 3)), np.tile([0, 0, 0, 1.0], (3, 1)), "a.tum")
    with pytest.raises(InputError, match=exact("trajectory arrays differ in length")):
        Trajectory(np.array([0.0, 1.0]), np.zeros((1, 3)), np.zeros((1, 4)))
    with pytest.raises(InputError, match=exact("x: trajectory has NaN or infinite values")):
        Trajectory(np.array([0.0]), np.zeros((1, 3)), np.array([[0, 0, math.inf, 1.0]]), "x")
    with pytest.raises(InputError, match=exact("trajectory has a zero quaternion")):
        Trajectory(np.array([0.0]), np.zeros((1, 3)), np.array([[0, 0, 1e-10, 0.0]]))
    assert quat_to_yaw(np.array([0, 0, H, H])) == pytest.approx(math.pi / 2)
    assert quat_to_yaw(np.array([[1.0, 0, 0, 0]])).tolist() == [0.0]  # 180 degrees about x: no yaw
    assert quat_to_yaw([0.5, 0.5, 0.5, 0.5]) == pytest.approx(math.pi / 2)  # x, y, z mixed: 2(wz + xy) = 1
    np.testing.assert_allclose(yaw_to_quat([math.pi]), [[0, 0, 1, 0]], atol=1e-15)


def test_tum_files_exactly(tmp_path):
    (tmp_path / "a.tum").write_text("0 1 2 3 0 0 0 1 # a # b\n#\n1 1 2 3 0 0 0 1\nx\n")
    with pytest.raises(FormatError, match=exact(f"{tmp_path / 'a.tum'}:4: expected 8 numbers 'timestamp tx ty tz qx "
                                                "qy qz qw', got 1")):
        read_tum(tmp_path / "a.tum")
    (tmp_path / "b.tum").write_text("0 1 2 3 0 0 0 1\n1 1 2 3 0 0 0 1 # comment # more\n")
    t = read_tum(tmp_path / "b.tum")
    assert t.source == str(tmp_path / "b.tum") and len(t) == 2 and t.quaternions[1].tolist() == [0, 0, 0, 1]
    (tmp_path / "c.tum").write_text("0 1 2 3 0 0 0 1\n1 1 2 3 0 0 0 y\n")
    with pytest.raises(FormatError, match=exact(f"{tmp_path / 'c.tum'}:2: not a number in '1 1 2 3 0 0 0 y'")):
        read_tum(tmp_path / "c.tum")
    (tmp_path / "d.tum").write_text("1 0 0 0 0 0 0 1\n0 0 0 0 0 0 0 1\n")
    with pytest.raises(FormatError, match=exact(f"{tmp_path / 'd.tum'}: timestamps must increase strictly (row 2: 0.0 "
                                                "after 1.0)")):
        read_tum(tmp_path / "d.tum")
    traj = Trajectory(np.array([0.5, 1.25]), np.array([[1, 2, 3], [4, 5, 6.0]]), np.array([[0.0, 0.6, 0, 0.8],
                                                                                       [0, 0, 0, 1.0]]))
    write_tum(traj, tmp_path / "w.tum")
    assert (tmp_path / "w.tum").read_text() == ("# timestamp tx ty tz qx qy qz qw\n"
                                                "0.500000000 1 2 3 0 0.6 0 0.8\n1.250000000 4 5 6 0 0 0 1\n")


# --- graphs --------------------------------------------------------------------------------------
def attr_graph():
    verts = [{"id": "a", "position": [0, 0, 0], "t": 1.0, "attributes": {"k": 1}},
             {"id": "b", "position": [1, 0, 0], "t": 2.0, "attributes": {"k": 2}},
             {"id": "c", "position": [1, 1, 0], "t": 3.0, "attributes": {"k": 3}},
             {"id": "d", "position": [0, 1, 0.5], "t": 4.0, "attributes": {"k": 4}}]
    edges = [("a", "b", 1.5), ("b", "c", None), ("c", "d", 2.5), ("d", "a", 0.5)]
    g = TopoGraph.from_lists(verts, edges, meta={"method": "m", "source": "g.json"})
    return g.replace(edge_attrs=({"kind": "ab"}, {"kind": "bc"}, {"kind": "cd"}, {"kind": "da"}),
                     meta={**g.meta, "dropped_self_loops": 1})


def test_subgraph_keeps_everything_of_what_it_keeps():
    g = attr_graph()
    sub = g.subgraph(np.array([False, True, True, True]))
    assert sub.ids == ("b", "c", "d")
    assert sub.edges.tolist() == [[0, 1], [1, 2]]
    assert np.array_equal(sub.weights, [math.nan, 2.5], equal_nan=True)
    assert sub.positions.tolist() == [[1, 0, 0], [1, 1, 0], [0, 1, 0.5]]
    assert sub.anchor_times.tolist() == [2.0, 3.0, 4.0]
    assert sub.vertex_attrs == ({"k": 2}, {"k": 3}, {"k": 4})
    assert sub.edge_attrs == ({"kind": "bc"}, {"kind": "cd"})
    assert sub.meta == {"method": "m", "source": "g.json"} and sub.frame == "estimate"
    gt = g.replace(frame="ground_truth").subgraph([1, 0, 1, 0])
    assert gt.frame == "ground_truth" and gt.ids == ("a", "c") and gt.num_edges == 0
    none = TopoGraph.from_lists([(0, (0, 0))]).subgraph(np.array([True]))
    assert none.num_vertices == 1 and none.num_edges == 0


def test_graph_queries_and_checks():
    g = attr_graph()
    assert g.has_anchor_times() and g.index_of("c") == 2
    assert not g.replace(anchor_times=np.array([1.0, math.nan, 3.0, 4.0])).has_anchor_times()
    assert not TopoGraph.from_lists([]).has_anchor_times()
    with pytest.raises(InputError, match=exact("no vertex with id 'z'")):
        g.index_of("z")
    cases = [
        (dict(positions=np.zeros((3, 3))), "g.json: 4 vertex ids but 3 positions"),
        (dict(anchor_times=np.zeros(3)), "g.json: 4 vertices but 3 anchor times"),
        (dict(weights=np.zeros(3)), "g.json: 4 edges but 3 weights"),
        (dict(edges=np.array([[0, 4]]), weights=np.zeros(1), edge_attrs=({},)), "g.json: edge refers to a vertex index outside 0..3"),
        (dict(edges=np.array([[-1, 0]]), weights=np.zeros(1), edge_attrs=({},)), "g.json: edge refers to a vertex index outside 0..3"),
        (dict(frame="map"), "g.json: frame must be 'estimate' or 'ground_truth', got 'map'"),
        (dict(vertex_attrs=({},)), "g.json: attribute lists do not match vertex / edge counts"),
        (dict(edge_attrs=({},)), "g.json: attribute lists do not match vertex / edge counts"),
        (dict(ids=("a", "b", "a", "c")), "g.json: duplicate vertex id 'a'"),
        (dict(positions=np.array([[0, 0, 0], [1, 0, 0], [0, math.inf, 0], [0, 0, 0]])),
         "g.json: vertex 'c' has a NaN or infinite position"),
        (dict(positions=np.array([[0, 0, 0], [2e7, 0, 0], [0, 0, 0], [0, 0, -3e7]])),
         "g.json: vertex 'd' lies 3e+07 m from the origin (positions beyond 1e+07 m are refused: a unit or parsing "
         "error)"),
    ]
    for change, message in cases:
        with pytest.raises(InputError, match=exact(message)):
            g.replace(**change)
    assert g.replace(positions=np.array([[1e7, 0, 0]] * 4)).positions[0, 0] == 1e7
    with pytest.raises(InputError, match=exact("2 vertex ids but 1 positions")):
        TopoGraph(("a", "b"), np.zeros((1, 3)), np.zeros(2), np.zeros((0, 2)), np.zeros(0))
    with pytest.raises(InputError, match=exact("x.csv: edge (0, 'q') refers to unknown vertex 'q'")):
        TopoGraph.from_lists([(0, (0, 0))], [(0, "q")], meta={"source": "x.csv"})
    with pytest.raises(InputError, match=exact("edge ('q', 0) refers to unknown vertex 'q'")):
        TopoGraph.from_lists([(0, (0, 0))], [("q", 0)])
    # no anchor times given: all NaN; 2D positions get z = 0
    plain = TopoGraph(("a",), np.array([[1.0, 2.0, 3.0]]), np.zeros(0), np.zeros((0, 2)), np.zeros(0))
    assert np.isnan(plain.anchor_times).tolist() == [True]
    assert TopoGraph.from_lists([("p", (1, 2))]).positions.tolist() == [[1, 2, 0]]


def test_duplicate_and_self_loop_edges_are_counted_and_the_first_kept():
    g = TopoGraph(tuple("abc"), np.zeros((3, 3)), np.zeros(3), np.array([[1, 0], [2, 2], [0, 1], [1, 2], [2, 1]]),
                  np.array([5.0, 6.0, 7.0, 8.0, 9.0]), edge_attrs=({"i": 0}, {"i": 1}, {"i": 2}, {"i": 3}, {"i": 4}),
                  meta={"source": "s"})
    assert g.edges.tolist() == [[0, 1], [1, 2]] and g.weights.tolist() == [5.0, 8.0]
    assert g.edge_attrs == ({"i": 0}, {"i": 3})
    assert g.meta == {"source": "s", "dropped_self_loops": 1, "dropped_duplicate_edges": 2}
    assert not (g.positions.flags.writeable or g.edges.flags.writeable or g.weights.flags.writeable
                or g.anchor_times.flags.writeable)
    clean = TopoGraph.from_lists([(0, (0, 0)), (1, (1, 0))], [(0, 1)])
    assert clean.meta == {} and clean.edges.dtype == np.int64


def test_networkx_conversion_both_ways():
    g = attr_graph()
    n = g.to_networkx()
    assert n.graph == {"method": "m", "source": "g.json", "dropped_self_loops": 1, "frame": "estimate"}
    assert n.nodes["d"] == {"k": 4, "x": 0.0, "y": 1.0, "z": 0.5, "t": 4.0}
    assert n.edges["a", "b"] == {"kind": "ab", "weight": 1.5} and n.edges["b", "c"] == {"kind": "bc"}
    h = nx.Graph(frame="ground_truth", name="h")
    h.add_node(1, x=1, y=2)
    h.add_node(2, pos=(3, 4))
    h.add_node(3, position=[5, 6, 7], t="2.5", colour="red")
    h.add_edge(1, 2, weight="1.25", kind="door")
    h.add_edge(2, 3)
    back = TopoGraph.from_networkx(h, source="h.graphml")
    assert back.frame == "ground_truth" and back.meta == {"name": "h", "source": "h.graphml"}
    assert back.positions.tolist() == [[1, 2, 0], [3, 4, 0], [5, 6, 7]]
    assert np.array_equal(back.anchor_times, [math.nan, math.nan, 2.5], equal_nan=True)
    assert back.vertex_attrs == ({}, {}, {"colour": "red"})
    assert back.edges.tolist() == [[0, 1], [1, 2]]
    assert np.array_equal(back.weights, [1.25, math.nan], equal_nan=True)
    assert back.edge_attrs == ({"kind": "door"}, {})
    assert TopoGraph.from_networkx(h, frame="estimate").frame == "estimate"
    assert TopoGraph.from_networkx(nx.Graph()).frame == "estimate" and "source" not in TopoGraph.from_networkx(h).meta
    bad = [({"y": 1}, "h.graphml: vertex 9 has no position (attributes x, y[, z])"),
           ({"x": "a", "y": 1}, "h.graphml: vertex 9 has a non-numeric position ['a', 1, 0.0]"),
           ({"x": 0, "y": 1, "t": "soon"}, "h.graphml: vertex 9 has a non-numeric anchor time 'soon'")]
    for data, message in bad:
        b = nx.Graph()
        b.add_node(9, **data)
        with pytest.raises(InputError, match=exact(message)):
            TopoGraph.from_networkx(b, source="h.graphml")
    b = nx.Graph()
    b.add_node(9, y=1)
    with pytest.raises(InputError, match=exact("vertex 9 has no position (attributes x, y[, z])")):
        TopoGraph.from_networkx(b)


# --- graph files ---------------------------------------------------------------------------------
ROUND_TRIP_EDGE_ATTRS = {"topoeval": True, "node-link": True, "graphml": True, "csv": True,
                         "prism": False, "mp3d": False, "ros-bag": False}


@pytest.mark.parametrize("fmt", sorted(ROUND_TRIP_EDGE_ATTRS))
def test_edge_attributes_round_trip_in_every_writable_format(tmp_path, fmt):
    if fmt == "ros-bag":
        pytest.importorskip("rosbags")
    g = TopoGraph.from_lists([(0, (0, 0)), (1, (2, 0)), (2, (2, 3))], [(0, 1, 2.0), (1, 2, 3.0)])
    g = g.replace(edge_attrs=({"kind": "door", "width": 0.9}, {"kind": "corridor", "width": 2}), frame="ground_truth")
    path = tmp_path / ("nodes.csv" if fmt == "csv" else "graph.out")
    save_graph(g, path, fmt)
    back = load_graph(path, fmt)
    pairs = {tuple(sorted((str(back.ids[u]), str(back.ids[v])))): a for (u, v), a in
             zip(back.edges.tolist(), back.edge_attrs)}
    if ROUND_TRIP_EDGE_ATTRS[fmt]:
        assert pairs == {("0", "1"): {"kind": "door", "width": 0.9}, ("1", "2"): {"kind": "corridor", "width": 2}}
    else:  # the format has no place for them
        assert set(pairs) == {("0", "1"), ("1", "2")} and all(not {"kind", "width"} & set(a) for a in pairs.values())


def test_native_json_exactly(tmp_path):
    g = TopoGraph.from_lists([{"id": 0, "position": [0, 0], "t": 1.5, "attributes": {"c": 1}}, (1, (1, 0, 2))],
                             [(0, 1, 2.0)], meta={"method": "m", "source": "old"})
    g = g.replace(edge_attrs=({"kind": "door"},), meta={**g.meta, "dropped_self_loops": 2})
    save_graph(g, tmp_path / "g.json")
    assert (tmp_path / "g.json").read_text() == json.dumps({
        "format": "topoeval-graph", "version": 1, "frame": "estimate", "meta": {"method": "m"},
        "vertices": [{"id": 0, "position": [0.0, 0.0, 0.0], "t": 1.5, "attributes": {"c": 1}},
                     {"id": 1, "position": [1.0, 0.0, 2.0]}],
        "edges": [{"u": 0, "v": 1, "weight": 2.0, "attributes": {"kind": "door"}}]}, indent=1) + "\n"
    back = load_graph(tmp_path / "g.json")
    assert back.meta == {"method": "m", "source": str(tmp_path / "g.json")} and back.edge_attrs == ({"kind": "door"},)
    # numpy values in attributes are written as plain numbers
    n = g.replace(vertex_attrs=({"c": np.int64(3)}, {"v": np.array([1.0, 2.0])}))
    save_graph(n, tmp_path / "n.json")
    assert [v.get("attributes") for v in json.loads((tmp_path / "n.json").read_text())["vertices"]] == \
        [{"c": 3}, {"v": [1.0, 2.0]}]
    with pytest.raises(TypeError, match=exact("not JSON serialisable: object")):
        save_graph(g.replace(vertex_attrs=({"c": object()}, {})), tmp_path / "o.json")


def test_native_reader_fields_and_messages(tmp_path):
    def load(obj):
        (tmp_path / "g.json").write_text(json.dumps({"format": "topoeval-graph", "version": 1, **obj}))
        return load_graph(tmp_path / "g.json")

    v = [{"id": "a", "position": [0, 0]}, {"id": "b", "position": [1, 0, 2], "t": None}]
    g = load({"vertices": v})  # no edges key: no edges; no frame: estimate
    assert g.num_edges == 0 and g.frame == "estimate" and np.isnan(g.anchor_times).all()
    g = load({"vertices": v, "frame": "ground_truth", "meta": {"k": 1},
              "edges": [{"u": "b", "v": "a", "attributes": {"x": 1}}, {"u": "a", "v": "b", "attributes": {"x": 2}}]})
    assert g.frame == "ground_truth" and g.meta["k"] == 1 and g.edge_attrs == ({"x": 1},)
    g = load({"vertices": v + [{"id": "c", "position": [2, 2]}],
              "edges": [{"u": "a", "v": "b"}, {"u": "c", "v": "b", "attributes": {"x": 3}}]})
    assert g.edge_attrs == ({}, {"x": 3})
    src = str(tmp_path / "g.json")
    cases = [({"vertices": {}}, "'vertices' and 'edges' must be lists"),
             ({"vertices": [], "edges": {}}, "'vertices' and 'edges' must be lists"),
             ({"vertices": [{"id": 1}]}, "vertex #0 needs 'id' and 'position'"),
             ({"vertices": [v[0], {"position": [0, 0]}]}, "vertex #1 needs 'id' and 'position'"),
             ({"vertices": [{"id": 1, "position": [0]}]}, "vertex 1: position must be [x, y] or [x, y, z] numbers"),
             ({"vertices": [{"id": 1, "position": [0, "1"]}]}, "vertex 1: position must be [x, y] or [x, y, z] numbers"),
             ({"vertices": [{"id": 1, "position": (0, 1, 2, 3)}]},
              "vertex 1: position must be [x, y] or [x, y, z] numbers"),
             ({"vertices": v, "edges": [{"u": "a"}]}, "edge #0 needs 'u' and 'v'"),
             ({"vertices": v, "edges": [{"u": "a", "v": "b"}, ["a", "b"]]}, "edge #1 needs 'u' and 'v'")]
    for obj, message in cases:
        with pytest.raises(FormatError, match=exact(f"{src}: {message}")):
            load(obj)
    (tmp_path / "g.json").write_text(json.dumps({"format": "topoeval-graph", "vertices": []}))
    with pytest.raises(FormatError, match=exact(f"{src}: topoeval-graph version None is not supported (this reader: 1)")):
        load_graph(tmp_path / "g.json")


def test_node_link_reader_fields_and_messages(tmp_path):
    src = tmp_path / "g.json"

    def load(obj):
        src.write_text(json.dumps(obj))
        return load_graph(src)

    nodes = [{"id": 7, "x": 0, "y": 0}, {"id": "b", "x": 1, "y": 2, "t": 4.5, "colour": "red"}]
    g = load({"nodes": nodes, "links": [{"source": 7, "target": "b", "weight": 2.0, "kind": "door"}],
              "graph": {"name": "n", "frame": "ground_truth"}})
    assert g.ids == (7, "b") and g.frame == "ground_truth" and g.meta == {"name": "n", "source": str(src)}
    assert g.vertex_attrs == ({}, {"colour": "red"}) and g.edge_attrs == ({"kind": "door"},)
    assert g.weights.tolist() == [2.0] and g.anchor_times[1] == 4.5
    cases = [({"nodes": nodes, "links": {}}, "node-link 'links'/'edges' must be a list"),
             ({"nodes": nodes, "links": None, "edges": []}, "node-link 'links'/'edges' must be a list"),
             ({"nodes": [{"x": 0}], "links": []}, "node #0 has no 'id'"),
             ({"nodes": [nodes[1], 5], "links": []}, "node #1 has no 'id'"),
             ({"nodes": [nodes[1], nodes[1]], "links": []}, "duplicate vertex id 'b' (node #1)"),
             ({"nodes": nodes, "links": [{"source": "b", "target": "b"}, {"source": "b"}]},
              "link #1 needs 'source' and 'target'"),
             ({"nodes": nodes, "links": [{"target": "b"}]}, "link #0 needs 'source' and 'target'"),
             ({"nodes": nodes, "links": [5]}, "link #0 needs 'source' and 'target'"),
             ({"nodes": nodes, "links": [{"source": "b", "target": "q"}]}, "link #0 refers to unknown vertex 'q'")]
    for obj, message in cases:
        with pytest.raises(FormatError, match=exact(f"{src}: {message}")):
            load(obj)
    # "links" wins over "edges"; "format" set means another format
    g = load({"nodes": nodes[1:], "links": [], "edges": [{"source": "b", "target": "x"}]})
    assert g.num_edges == 0
    with pytest.raises(FormatError, match="no known graph format"):
        load({"nodes": nodes, "links": [], "format": "other"})
    with pytest.raises(FormatError, match="no known graph format"):
        load({"nodes": {}, "links": []})


def test_node_link_writer_output(tmp_path):
    g = TopoGraph.from_lists([{"id": 0, "position": [1, 2, 3], "t": 0.5}, (1, (0, 0))], [(0, 1, 2.0)],
                             meta={"method": "m"})
    save_graph(g, tmp_path / "n.json", "node-link")
    data = json.loads((tmp_path / "n.json").read_text())
    assert data["links"] == [{"weight": 2.0, "source": 0, "target": 1}]
    assert data["nodes"] == [{"x": 1.0, "y": 2.0, "z": 3.0, "t": 0.5, "id": 0}, {"x": 0.0, "y": 0.0, "z": 0.0, "id": 1}]
    assert data["graph"] == {"method": "m", "frame": "estimate"}
    assert (tmp_path / "n.json").read_text().startswith('{\n "directed": false,\n')
    n = g.replace(vertex_attrs=({"c": np.float32(0.5)}, {}))
    save_graph(n, tmp_path / "f.json", "node-link")
    assert json.loads((tmp_path / "f.json").read_text())["nodes"][0]["c"] == 0.5


def test_graphml_reader_and_writer(tmp_path):
    g = TopoGraph.from_lists([{"id": "a", "position": [1, 2, 3], "attributes": {"tags": [1, 2]}}, ("b", (0, 0))],
                             [("a", "b", 1.5)])
    g = g.replace(edge_attrs=({"via": {"door": 1}},))
    save_graph(g, tmp_path / "g.graphml", "graphml")
    back = load_graph(tmp_path / "g.graphml")
    assert back.vertex_attrs[0] == {"tags": "[1, 2]"} and back.edge_attrs == ({"via": "{'door': 1}"},)
    assert back.weights.tolist() == [1.5] and back.meta["source"] == str(tmp_path / "g.graphml")
    # directed and multigraph files become simple undirected graphs
    d = nx.MultiDiGraph()
    d.add_node("p", x=0.0, y=0.0)
    d.add_node("q", x=1.0, y=0.0)
    d.add_edge("p", "q")
    d.add_edge("q", "p")
    buf = io.BytesIO()
    nx.write_graphml(d, buf)
    (tmp_path / "d.graphml").write_bytes(buf.getvalue())
    back = load_graph(tmp_path / "d.graphml")
    assert back.num_edges == 1 and back.edges.tolist() == [[0, 1]] and "dropped_duplicate_edges" not in back.meta
    text = buf.getvalue().decode().replace('<node id="q">', '<node id="p">', 1)
    (tmp_path / "dup.graphml").write_text(text)
    with pytest.raises(FormatError, match=exact(f"{tmp_path / 'dup.graphml'}: duplicate vertex id 'p'")):
        load_graph(tmp_path / "dup.graphml")
    (tmp_path / "bad.graphml").write_text("<graphml><graph><node id='1'></graph>")
    with pytest.raises(FormatError, match=rf"^{re.escape(str(tmp_path / 'bad.graphml'))}: malformed GraphML \(.+\)$"):
        load_graph(tmp_path / "bad.graphml")
    assert detect_format(tmp_path / "g.graphml") == "graphml"
    (tmp_path / "late.xml").write_bytes(b" " * 4096 + b"<graphml>")
    with pytest.raises(FormatError, match="not a graph file of any known format"):
        detect_format(tmp_path / "late.xml")


def test_csv_tables_exactly(tmp_path):
    g = TopoGraph.from_lists([{"id": 0, "position": [0.5, 1, 0], "t": 2.5, "attributes": {"room": "k", "n": [1]}},
                              (1, (1, 0, 0.25))], [(0, 1, 1.5)])
    g = g.replace(edge_attrs=({"kind": "door"},))
    save_graph(g, tmp_path / "run_nodes.csv", "csv")
    assert (tmp_path / "run_nodes.csv").read_text() == "id,x,y,z,t,n,room\n0,0.5,1.0,0.0,2.5,[1],k\n1,1.0,0.0,0.25,,,\n"
    assert (tmp_path / "run_edges.csv").read_text() == "u,v,weight,kind\n0,1,1.5,door\n"
    back = load_graph(tmp_path / "run_nodes.csv")
    assert back.ids == (0, 1) and back.vertex_attrs == ({"n": "[1]", "room": "k"}, {})
    assert back.edge_attrs == ({"kind": "door"},) and back.weights.tolist() == [1.5]
    assert back.meta == {"source": str(tmp_path / "run_nodes.csv"), "source_format": "csv",
                         "edges_table": str(tmp_path / "run_edges.csv")}
    # an empty weight or attribute cell means none; ids that are not all integers stay text
    (tmp_path / "a.csv").write_text("id,x,y\n1,0,0\nb,1,0\n")
    (tmp_path / "a_edges.csv").write_text("u,v,weight,kind\n1,b,,\n")
    back = load_graph(tmp_path / "a.csv")
    assert back.ids == ("1", "b") and math.isnan(back.weights[0]) and back.edge_attrs == ({},)
    assert back.positions.tolist() == [[0, 0, 0], [1, 0, 0]]
    (tmp_path / "b.csv").write_text("id,x,y\n1,0,0\n2,1,0\n")
    (tmp_path / "b_edges.csv").write_text("u,v\n1,2\n")
    (tmp_path / "b2.csv").write_text("u,v,weight\n1,2,inf\n")
    with pytest.raises(FormatError, match=exact(f"{tmp_path / 'b2.csv'}:2: weight is not finite")):
        load_graph(tmp_path / "b.csv", edges=tmp_path / "b2.csv")
    (tmp_path / "b2.csv").write_text("u,v,weight\n1,3,1\n")
    with pytest.raises(FormatError, match=exact(f"{tmp_path / 'b2.csv'}:2: edge refers to unknown vertex '3'")):
        load_graph(tmp_path / "b.csv", edges=tmp_path / "b2.csv")
    (tmp_path / "b2.csv").write_text("")
    with pytest.raises(FormatError, match=exact(f"{tmp_path / 'b2.csv'}: edges table is empty (expected a header u,v)")):
        load_graph(tmp_path / "b.csv", edges=tmp_path / "b2.csv")
    (tmp_path / "b2.csv").write_text("v,u\n")
    with pytest.raises(FormatError, match=exact(f"{tmp_path / 'b2.csv'}: edges table must start with the header u,v "
                                                "(got v,u)")):
        load_graph(tmp_path / "b.csv", edges=tmp_path / "b2.csv")
    (tmp_path / "c.csv").write_text("id,x,y,t\n1,0,0,inf\n2,0,x,\n")
    with pytest.raises(FormatError, match=exact(f"{tmp_path / 'c.csv'}:3: y is not a number: 'x'")):
        load_graph(tmp_path / "c.csv", "csv")
    (tmp_path / "c.csv").write_text("id,x,y\n,0,0\n")
    with pytest.raises(FormatError, match=exact(f"{tmp_path / 'c.csv'}:2: empty id")):
        load_graph(tmp_path / "c.csv", "csv")
    (tmp_path / "e.csv").write_text("id,x,y\n1,0,0\n")
    (tmp_path / "edges.csv").write_text("u,v\n")
    (tmp_path / "d.csv").write_text("u,v\n1,2\n")
    with pytest.raises(TopoevalError, match=exact(f"{tmp_path / 'd.csv'}: this is an edges table (u, v); pass the "
                                                  "nodes table (id, x, y) instead")):
        load_graph(tmp_path / "d.csv", "csv")
    (tmp_path / "f.csv").write_bytes(b"id,x,y\n1,0,\xff\n")
    with pytest.raises(FormatError, match=exact(f"{tmp_path / 'f.csv'}: nodes table is not UTF-8 text")):
        load_graph(tmp_path / "f.csv", "csv")
    # a byte-order mark and a quoted newline inside a cell are CSV, not errors
    (tmp_path / "q.csv").write_bytes('\ufeffid,x,y,note\n1,0,0,"two\nlines"\n'.encode())
    (tmp_path / "q_edges.csv").write_text("u,v\n")
    assert load_graph(tmp_path / "q.csv", "csv").vertex_attrs == ({"note": "two\nlines"},)


def test_edges_table_names(tmp_path):
    assert edges_path(tmp_path / "run3_Nodes.csv") == tmp_path / "run3_edges.csv"
    assert edges_path(tmp_path / "nodes_nodes.csv") == tmp_path / "nodes_edges.csv"
    assert edges_path(tmp_path / "graph") == tmp_path / "graph_edges.csv"
    assert edges_path(tmp_path / "graph.txt") == tmp_path / "graph_edges.txt"
    (tmp_path / "edges.csv").write_text("u,v\n")
    assert edges_path(tmp_path / "graph.csv") == tmp_path / "edges.csv"  # reading: the folder's edges.csv
    assert edges_path(tmp_path / "graph.csv", writing=True) == tmp_path / "graph_edges.csv"
    (tmp_path / "graph_edges.csv").write_text("u,v\n")
    assert edges_path(tmp_path / "graph.csv") == tmp_path / "graph_edges.csv"


def test_long_reader_errors_are_shortened(tmp_path):
    from topoeval.graphio import _short

    assert _short(ValueError("a  b\n c")) == "a b c"
    assert _short(ValueError("x" * 200)) == "x" * 200
    assert _short(ValueError("x" * 201)) == "x" * 197 + "..."


# --- survivors of the mutation run: exact cases for each ----------------------------------------
def test_map_grid_is_a_read_only_uint8_array():
    m = OccupancyMap([[0, 1], [2, 0]], 1.0)  # a list of ints
    assert isinstance(m.grid, np.ndarray) and m.grid.dtype == np.uint8 and not m.grid.flags.writeable
    assert OccupancyMap(np.array([[0, 2]], np.int64), 1.0).grid.dtype == np.uint8


def test_extent_of_a_map_turned_by_45_degrees():
    # W = 2, H = 3, res 1, yaw 45 deg: corner (u, v) -> ((u - v) h, (u + v) h), h = sqrt(1/2):
    # (0, 0) -> (0, 0); (2, 0) -> (2h, 2h); (0, 3) -> (-3h, 3h); (2, 3) -> (-h, 5h)
    m = OccupancyMap(np.zeros((3, 2)), 1.0, (0.0, 0.0, math.pi / 4))
    assert np.allclose(m.extent(), (-3 * H, 2 * H, 0.0, 5 * H), rtol=0, atol=1e-12)


def test_world_and_cell_frames_turned_by_60_degrees_and_by_1_radian():
    c, s = 0.5, math.sqrt(3) / 2
    m = OccupancyMap(np.zeros((4, 4)), 0.5, (1.0, 2.0, math.pi / 3))
    # world offset (2, 0) from the origin, turned back by 60 deg: (2c, -2s), / 0.5 cells
    assert np.allclose(m.world_to_cell_continuous(np.array([[3.0, 2.0], [1.0, 4.0]])),
                       [[4 * c, -4 * s], [4 * s, 4 * c]], rtol=0, atol=1e-12)
    # cell (2, 0) is 1 m along the map's u axis, (0, 2) 1 m along its v axis
    assert np.allclose(m.cell_to_world_continuous(np.array([[2.0, 0.0], [0.0, 2.0]])),
                       [[1 + c, 2 + s], [1 - s, 2 + c]], rtol=0, atol=1e-12)
    # a single point (shape (2,)) stays a single point
    assert np.allclose(m.world_to_cell_continuous(np.array([3.0, 2.0])), [4 * c, -4 * s], rtol=0, atol=1e-12)
    assert np.allclose(m.cell_to_world_continuous(np.array([2.0, 0.0])), [1 + c, 2 + s], rtol=0, atol=1e-12)
    # a yaw of exactly 1 rad is a rotation like any other
    m1 = OccupancyMap(np.zeros((4, 4)), 1.0, (0.0, 0.0, 1.0))
    assert np.allclose(m1.cell_to_world_continuous(np.array([[1.0, 0.0]])), [[math.cos(1), math.sin(1)]],
                       rtol=0, atol=1e-12)
    assert np.allclose(m1.world_to_cell_continuous(np.array([[math.cos(1), math.sin(1)]])), [[1.0, 0.0]],
                       rtol=0, atol=1e-12)


def test_cell_centre_of_one_cell_given_as_scalars():
    m = OccupancyMap(np.zeros((3, 3)), 0.5, (1.0, 2.0, 0.0))
    assert m.cell_centers(1, 2).tolist() == [1.0 + 2.5 * 0.5, 2.0 + 1.5 * 0.5]


def test_map_files_that_are_folders_or_not_utf8(tmp_path):
    (tmp_path / "d.yaml").mkdir()
    with pytest.raises(TopoevalError, match=exact(f"{tmp_path / 'd.yaml'}: is a directory, expected a map file")):
        load_map(tmp_path / "d.yaml")
    (tmp_path / "img").mkdir()
    (tmp_path / "m.yaml").write_text("image: img\nresolution: 1\n")
    with pytest.raises(TopoevalError, match=exact(f"{tmp_path / 'img'}: is a directory, expected a map image")):
        load_map(tmp_path / "m.yaml")
    (tmp_path / "bad.yaml").write_bytes(b"image: m.pgm\nresolution: \xff\n")
    with pytest.raises(TopoevalError, match=exact(f"{tmp_path / 'bad.yaml'}: map YAML is not UTF-8 text")):
        load_map(tmp_path / "bad.yaml")


def test_image_header_too_large_and_unreadable_image(tmp_path):
    # 8001 x 8001 = 64,016,001 cells, over the limit, though neither side is
    (tmp_path / "big.pgm").write_bytes(b"P5 8001 8001 255\n")
    with pytest.raises(FormatError, match=exact(f"{tmp_path / 'big.pgm'}: image of 8001 x 8001 pixels is larger "
                                                "than the 64,000,000 cells a map may have")):
        load_map(tmp_path / "big.pgm", resolution=1.0)
    (tmp_path / "junk.png").write_bytes(b"not an image at all")
    (tmp_path / "j.yaml").write_text("image: junk.png\nresolution: 1\n")
    with pytest.raises(FormatError, match="^" + re.escape(f"{tmp_path / 'junk.png'}: not a readable image (cannot "
                                                          "identify image file ")):
        load_map(tmp_path / "j.yaml")


def test_16_bit_images_big_endian_32_bit_and_rounding(tmp_path):
    # 65407 * 255 / 65535 = 254.502 -> 255; 32768 -> 127.502 -> 128
    Image.fromarray(np.array([[0, 32768, 65407, 65535]], ">u2")).save(tmp_path / "be.tif")
    assert Image.open(tmp_path / "be.tif").mode == "I;16B"
    assert maps._read_image(tmp_path / "be.tif").tolist() == [[0, 128, 255, 255]]
    Image.fromarray(np.array([[65535, 0]], np.int32)).save(tmp_path / "i.tif")
    assert maps._read_image(tmp_path / "i.tif").tolist() == [[255, 0]]
    Image.fromarray(np.array([[65536, 0]], np.int32)).save(tmp_path / "i2.tif")
    with pytest.raises(FormatError, match=exact(f"{tmp_path / 'i2.tif'}: grey levels outside 0..65535; a map image "
                                                "has 8 or 16 bits per pixel")):
        maps._read_image(tmp_path / "i2.tif")


def test_palette_image_is_read_by_luma(tmp_path):
    # a palette colour (255, 0, 0): Pillow's grey conversion L = 299 R / 1000 = 76 (not the mean, 85)
    img = Image.new("P", (2, 1))
    img.putpalette([255, 0, 0, 0, 0, 255] + [0] * 762)
    img.putpixel((1, 0), 1)
    img.save(tmp_path / "p.png")
    assert maps._read_image(tmp_path / "p.png").tolist() == [[76, 29]]  # blue: 114 * 255 / 1000 = 29


def test_raw_free_threshold_is_exact_for_fractional_levels():
    # raw percent 19.7 is above 0.196 * 100 = 19.6: not free, and below 65: unknown
    assert grid_from_image(np.array([[19.7, 19.6]]), mode="raw").tolist() == [[UNKNOWN, FREE]]


def test_plain_image_takes_the_given_origin_and_names_its_source(tmp_path):
    Image.fromarray(np.array([[254, 0]], np.uint8)).save(tmp_path / "a.png")
    m = load_map(tmp_path / "a.png", resolution=0.5, origin=(1.0, -2.0, 0.25))
    assert m.origin == (1.0, -2.0, 0.25) and m.source == str(tmp_path / "a.png")
    y = write_yaml(tmp_path, [[254]], ["resolution: 1"])
    assert load_map(y).source == str(y)


@pytest.mark.parametrize("lines, message", [
    (["resolution: 0"], "resolution must be positive, got 0"),
    (["resolution: 1000.5"], "resolution 1000.5 m per cell is outside 0.0001..1000"),
    (["resolution: 1", "origin: [10000000.5, 0, 0]"],
     "origin must be [x, y, yaw] of finite numbers (metres, radians), got [10000000.5, 0, 0]"),
    (["resolution: 1", "occupied_thresh: 1.5"], "need 0 <= free_thresh <= occupied_thresh <= 1, got 0.196, 1.5"),
])
def test_map_yaml_bounds_are_exact(tmp_path, lines, message):
    y = write_yaml(tmp_path, [[254]], lines)
    with pytest.raises(FormatError, match=exact(f"{y}: {message}")):
        load_map(y)


def test_map_yaml_bounds_themselves_are_allowed(tmp_path):
    y = write_yaml(tmp_path, [[254, 0, 128]], ["resolution: 1000", "origin: [10000000, -10000000, 0]",
                                               "free_thresh: 0", "occupied_thresh: 1"])
    m = load_map(y)
    assert m.resolution == 1000.0 and m.origin == (1e7, -1e7, 0.0)
    # p = 0, 1, 0.498: none below 0 or above 1, so all unknown
    assert m.grid.tolist() == [[UNKNOWN, UNKNOWN, UNKNOWN]]


def test_quat_to_yaw_of_a_pitch_is_zero():
    # a rotation about y alone (q = (0, 0.6, 0, 0.8)) has no yaw
    assert quat_to_yaw(np.array([0.0, 0.6, 0.0, 0.8])) == 0.0


def test_from_planar_default_source_is_empty():
    assert Trajectory.from_planar([0.0], [[0.0, 0.0, 0.0]]).source == ""


def test_slerp_of_one_rotation_with_a_dot_product_rounded_above_one():
    q = yaw_to_quat(np.array([0.014984994998332777, 0.014984994998332777]))
    tr = Trajectory(np.array([0.0, 1.0]), np.array([[0.0, 0, 0], [2.0, 0, 0]]), q)
    assert float(np.sum(tr.quaternions[0] * tr.quaternions[1])) > 1.0  # the case under test
    pos, quat = tr.poses_at([0.5])
    assert pos.tolist() == [[1.0, 0.0, 0.0]]
    assert np.allclose(quat, tr.quaternions[:1], rtol=0, atol=1e-15)


def test_poses_at_with_half_second_steps_and_the_gap_to_the_nearest():
    tr = Trajectory(np.array([1.0, 1.5, 3.0]), np.array([[0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0]]),
                    yaw_to_quat(np.zeros(3)))
    assert tr.poses_at([1.25])[0].tolist() == [[0.5, 0.0, 0.0]]  # halfway through a 0.5 s step
    # 1.54 is 0.04 s from the pose at 1.5 and 1.46 s from the one at 3
    assert tr.poses_at([1.54], interpolate=False)[0].tolist() == [[1.0, 0.0, 0.0]]


def test_trajectory_file_errors_name_the_file(tmp_path):
    with pytest.raises(TopoevalError, match=exact(f"{tmp_path / 'no.txt'}: trajectory file not found")):
        read_tum(tmp_path / "no.txt")


def test_graph_from_networkx_position_padding_and_long_pos():
    g = nx.Graph()
    g.add_node("a", position=[1.0, 2.0])
    g.add_node("b", pos=(1.0, 2.0, 3.0, 9.0))
    t = TopoGraph.from_networkx(g)
    assert t.positions.tolist() == [[1.0, 2.0, 0.0], [1.0, 2.0, 3.0]]


def test_native_vertex_attributes_are_read(tmp_path):
    doc = {"format": "topoeval-graph", "version": 1, "frame": "estimate",
           "vertices": [{"id": "a", "position": [0, 0], "attributes": {"room": 3}}, {"id": "b", "position": [1, 0]}],
           "edges": []}
    (tmp_path / "g.json").write_text(json.dumps(doc))
    assert load_graph(tmp_path / "g.json").vertex_attrs == ({"room": 3}, {})


def test_json_errors_name_the_cause(tmp_path):
    (tmp_path / "u.json").write_bytes(b'{"a": "\xff"}')
    with pytest.raises(FormatError, match=exact(f"{tmp_path / 'u.json'}: not a JSON text (UnicodeDecodeError)")):
        load_graph(tmp_path / "u.json", format="topoeval")
    (tmp_path / "n.json").write_text('{"a": ' + "7" * 5000 + "}")
    with pytest.raises(FormatError, match="^" + re.escape(f"{tmp_path / 'n.json'}: malformed JSON: a number is too "
                                                          "long (Exceeds the limit (") +
                       r"\d+ digits\) for integer string conversion[^;]*\)$"):
        load_graph(tmp_path / "n.json", format="topoeval")


def test_registering_a_format_and_declaring_its_reader(tmp_path, monkeypatch):
    from topoeval import graphio
    from topoeval.graphio import GraphFormat, readers
    from topoeval.graphio.readers import ReaderInfo, read_trajectory

    monkeypatch.setattr(graphio, "_REGISTRY", dict(graphio.formats()))
    monkeypatch.setattr(readers, "_INFO", dict(readers._INFO))
    loaded = TopoGraph.from_lists([("a", (1.0, 2.0))])
    fmt = graphio.register(GraphFormat(name="test-fmt", description="a test", kind="file",
                                       sniff=lambda head: False, load=lambda path, **kw: loaded))
    assert graphio.formats()["test-fmt"] is fmt
    seen = {}
    info = readers.declare(ReaderInfo(format="test-fmt", options=("level",),
                                      read_trajectory=lambda path, **kw: seen.update(kw) or "trajectory",
                                      trajectory_options=("agent",)))
    assert readers.reader_info("test-fmt") is info
    (tmp_path / "f.bin").write_bytes(b"x")
    assert load_graph(tmp_path / "f.bin", format="test-fmt", level=2) is loaded
    # the trajectory reader takes its own options, not the graph reader's
    assert read_trajectory(tmp_path / "f.bin", "test-fmt", agent="a") == "trajectory" and seen == {"agent": "a"}
    with pytest.raises(TopoevalError, match="level"):
        read_trajectory(tmp_path / "f.bin", "test-fmt", level=2)


def test_trajectory_of_a_detected_format_without_one(tmp_path):
    from topoeval.graphio.readers import read_trajectory

    save_graph(TopoGraph.from_lists([("a", (0.0, 0.0))]), tmp_path / "g.json")
    with pytest.raises(TopoevalError, match=exact(f"{tmp_path / 'g.json'}: a topoeval file holds no trajectory "
                                                  "(formats with one: hydra, ros-bag)")):
        read_trajectory(tmp_path / "g.json")


def test_folder_of_no_known_format(tmp_path):
    from topoeval.graphio.readers import detect_folder

    with pytest.raises(FormatError, match=exact(f"{tmp_path}: a folder holding no graph of a known format "
                                                "(folder formats: prism, ros-bag)")):
        detect_folder(tmp_path)


def test_csv_reader_messages_signed_ids_and_crlf_cells(tmp_path):
    from topoeval.graphio.csvgraph import load_csv

    with pytest.raises(TopoevalError, match=exact(f"{tmp_path / 'no_nodes.csv'}: nodes table not found")):
        load_csv(tmp_path / "no_nodes.csv")
    (tmp_path / "e_nodes.csv").write_text("u,v,weight\n1,2,0.5\n")
    with pytest.raises(TopoevalError, match=exact(f"{tmp_path / 'e_nodes.csv'}: this is an edges table (u, v); "
                                                  "pass the nodes table (id, x, y) instead")):
        load_csv(tmp_path / "e_nodes.csv")
    (tmp_path / "a_nodes.csv").write_text("id,x,y\n1,0,0\n")
    with pytest.raises(TopoevalError, match=exact(f"{tmp_path / 'a_edges.csv'}: edges table not found")):
        load_csv(tmp_path / "a_nodes.csv")
    (tmp_path / "t_nodes.csv").write_text("id,x,y,t\n1,0,0,abc\n")
    (tmp_path / "t_edges.csv").write_text("u,v\n")
    with pytest.raises(FormatError, match=exact(f"{tmp_path / 't_nodes.csv'}:2: t is not a number: 'abc'")):
        load_csv(tmp_path / "t_nodes.csv")
    # signed integer ids are ints; an id starting with a letter keeps every id text
    (tmp_path / "s_nodes.csv").write_text("id,x,y\n-1,0,0\n+2,1,0\n")
    (tmp_path / "s_edges.csv").write_text("u,v\n-1,+2\n")
    g = load_csv(tmp_path / "s_nodes.csv")
    assert g.ids == (-1, 2) and g.edges.tolist() == [[0, 1]]
    (tmp_path / "x_nodes.csv").write_text("id,x,y\nX1,0,0\n")
    (tmp_path / "x_edges.csv").write_text("u,v\n")
    assert load_csv(tmp_path / "x_nodes.csv").ids == ("X1",)
    # a quoted cell keeps its line break as written (the file is read with newline="")
    (tmp_path / "q_nodes.csv").write_bytes(b'id,x,y,note\r\n1,0,0,"a\r\nb"\r\n')
    (tmp_path / "q_edges.csv").write_text("u,v\n")
    assert load_csv(tmp_path / "q_nodes.csv").vertex_attrs == ({"note": "a\r\nb"},)
    # a cell over the csv module's field limit
    (tmp_path / "l_nodes.csv").write_text("id,x,y,note\n1,0,0," + "z" * 200_000 + "\n")
    (tmp_path / "l_edges.csv").write_text("u,v\n")
    with pytest.raises(FormatError, match=exact(f"{tmp_path / 'l_nodes.csv'}:2: malformed CSV (field larger than "
                                                "field limit (131072))")):
        load_csv(tmp_path / "l_nodes.csv")


def test_csv_writer_columns_and_cells_exactly(tmp_path):
    from topoeval.graphio.csvgraph import save_csv

    g = TopoGraph.from_lists(
        [{"id": "a", "position": (0.0, 0.0), "attributes": {"id": "A", "x": 9, "y": 9, "z": 9, "t": 9,
                                                           "tags": {"k": 1}, "s": {5}}},
         {"id": "b", "position": (1.0, 0.0)}, {"id": "c", "position": (2.0, 0.0)}],
        [("a", "b"), ("b", "c")])
    g = g.replace(edge_attrs=({"u": 1, "v": 2, "weight": 3, "kind": "door"}, {}))
    save_csv(g, tmp_path / "g_nodes.csv")
    assert (tmp_path / "g_nodes.csv").read_bytes() == (
        b'id,x,y,z,s,tags\na,0.0,0.0,0.0,"""{5}""","{""k"": 1}"\nb,1.0,0.0,0.0,,\nc,2.0,0.0,0.0,,\n')
    assert (tmp_path / "g_edges.csv").read_bytes() == b"u,v,kind\na,b,door\nb,c,\n"


def test_graphml_folder_multigraph_and_foreign_elements(tmp_path):
    (tmp_path / "d.graphml").mkdir()
    with pytest.raises(TopoevalError, match=exact(f"{tmp_path / 'd.graphml'}: is a directory, expected a graph file")):
        load_graph(tmp_path / "d.graphml", format="graphml")
    ns = 'xmlns="http://graphml.graphdrawing.org/xmlns"'
    keys = '<key id="x" for="node" attr.name="x" attr.type="double"/><key id="y" for="node" attr.name="y" ' \
           'attr.type="double"/>'
    nodes = '<node id="a"><data key="x">0</data><data key="y">0</data></node>' \
            '<node id="b"><data key="x">3</data><data key="y">4</data></node>'
    (tmp_path / "m.graphml").write_text(f'<graphml {ns}>{keys}<graph edgedefault="undirected">{nodes}'
                                        '<edge source="a" target="b"/><edge source="a" target="b"/></graph>'
                                        '<extra xmlns=""/></graphml>')
    g = load_graph(tmp_path / "m.graphml")
    assert g.ids == ("a", "b") and g.edges.tolist() == [[0, 1]]


@pytest.mark.parametrize("bad, kind", [([1, 2], "a list"), ({"a": 1}, "an object"), (True, "true/false"),
                                       (None, "null")])
def test_node_link_ids_of_the_wrong_kind_are_named(tmp_path, bad, kind):
    nodes = [{"id": "a", "x": 0, "y": 0}, {"id": "b", "x": 1, "y": 0}]
    doc = {"directed": False, "multigraph": False, "graph": {}, "nodes": [*nodes, {"id": bad, "x": 2, "y": 0}],
           "links": []}
    (tmp_path / "n.json").write_text(json.dumps(doc))
    with pytest.raises(FormatError, match=exact(f"{tmp_path / 'n.json'}: node #2: id must be a string or a number, "
                                                f"not {kind}")):
        load_graph(tmp_path / "n.json")
    doc = {"directed": False, "multigraph": False, "graph": {}, "nodes": nodes,
           "links": [{"source": "a", "target": "b"}, {"source": "a", "target": bad}]}
    (tmp_path / "l.json").write_text(json.dumps(doc))
    with pytest.raises(FormatError, match=exact(f"{tmp_path / 'l.json'}: link #1: 'source' and 'target' must be "
                                                f"vertex ids (strings or numbers), not {kind}")):
        load_graph(tmp_path / "l.json")


def test_node_link_links_both_ways_are_one_undirected_edge(tmp_path):
    # networkx's undirected graph: the later link b-a updates the edge a-b (weight 2), nothing is dropped
    doc = {"directed": False, "multigraph": False, "graph": {},
           "nodes": [{"id": "a", "x": 0, "y": 0}, {"id": "b", "x": 1, "y": 0}],
           "links": [{"source": "a", "target": "b", "weight": 1.0}, {"source": "b", "target": "a", "weight": 2.0}]}
    (tmp_path / "g.json").write_text(json.dumps(doc))
    g = load_graph(tmp_path / "g.json")
    assert g.edges.tolist() == [[0, 1]] and g.weights.tolist() == [2.0] and "dropped_duplicate_edges" not in g.meta


def test_dropped_attributes_warning_names_each_kind(tmp_path):
    from topoeval.graphio._loss import LossWarning, warn_dropped_attributes

    g = TopoGraph.from_lists([{"id": "a", "position": (0, 0), "attributes": {"room": 1, "b": 2}},
                              {"id": "c", "position": (1, 0), "attributes": {"height": 3}}], [("a", "c", 2.5)])
    g = g.replace(edge_attrs=({"kind": "door"},))
    with pytest.warns(LossWarning, match=exact("out.x: mp3d cannot hold vertex attributes b, room; edge attributes "
                                               "kind; edge weights: they are dropped (write topoeval, node-link, "
                                               "graphml or csv to keep them)")):
        warn_dropped_attributes(g, "out.x", "mp3d", kept=("height",))


def test_two_options_a_trajectory_reader_does_not_take(tmp_path, monkeypatch):
    from topoeval.graphio import readers
    from topoeval.graphio.readers import ReaderInfo, read_trajectory

    monkeypatch.setattr(readers, "_INFO", dict(readers._INFO))
    readers.declare(ReaderInfo(format="test-fmt", read_trajectory=lambda path, **kw: None, trajectory_options=("agent",)))
    (tmp_path / "f.bin").write_bytes(b"x")
    with pytest.raises(TopoevalError, match=exact("option level, zeta does not apply to the test-fmt trajectory "
                                                  "reader (it takes agent)")):
        read_trajectory(tmp_path / "f.bin", "test-fmt", zeta=1, level=2)


def test_quaternion_matrices_of_quarter_turns_by_hand():
    from topoeval.trajectory import quat_to_matrix

    # 90 degrees about x, y and z: q = (axis * sin 45, cos 45); each matrix written out by hand
    q = np.array([[H, 0, 0, H], [0, H, 0, H], [0, 0, H, H]])
    expected = [[[1, 0, 0], [0, 0, -1], [0, 1, 0]],
                [[0, 0, 1], [0, 1, 0], [-1, 0, 0]],
                [[0, -1, 0], [1, 0, 0], [0, 0, 1]]]
    assert np.allclose(quat_to_matrix(q), expected, atol=1e-12)
    # a turn about (1, 1, 1) by 120 degrees cycles the axes: x -> y -> z -> x
    assert np.allclose(quat_to_matrix(np.array([0.5, 0.5, 0.5, 0.5])), [[0, 0, 1], [1, 0, 0], [0, 1, 0]], atol=1e-12)


def test_graph_arrays_are_float_and_the_duplicate_named_is_the_repeated_id():
    g = TopoGraph(("a", "b"), [[0, 1, 2], [3, 4, 5]], np.zeros(2), [[0, 1]], [7])
    assert g.positions.dtype == np.float64 and g.weights.dtype == np.float64
    assert g.positions.tolist() == [[0.0, 1.0, 2.0], [3.0, 4.0, 5.0]] and g.weights.tolist() == [7.0]
    empty = TopoGraph((), np.zeros(0), np.zeros(0), np.zeros((0, 2)), np.zeros(0))
    assert empty.positions.shape == (0, 3) and empty.edges.shape == (0, 2)
    with pytest.raises(InputError, match=exact("duplicate vertex id 'b'")):
        TopoGraph(("a", "b", "b"), np.zeros((3, 3)), np.zeros(3), np.zeros((0, 2)), np.zeros(0))


def test_format_detection_reads_only_the_first_64_kib(tmp_path):
    # the head that the sniffers and the JSON test see is 65536 bytes, so a large file is never read
    # whole to tell its format: a JSON document after 64 KiB of blank space is not found
    late = tmp_path / "late.json"
    late.write_bytes(b" " * 65536 + b"{}")
    with pytest.raises(FormatError, match="^" + re.escape(f"{late}: not a graph file of any known format (known: ")):
        detect_format(late)
    early = tmp_path / "early.json"
    early.write_bytes(b" " * 65535 + b"{}")
    with pytest.raises(FormatError, match="^" + re.escape(f"{early}: JSON of no known graph format (known: ")):
        detect_format(early)
    # a JSON list is JSON too
    (tmp_path / "list.json").write_text("[1, 2]")
    with pytest.raises(FormatError, match="^" + re.escape(f"{tmp_path / 'list.json'}: JSON of no known graph format")):
        detect_format(tmp_path / "list.json")


def test_a_graph_file_gone_before_its_json_is_read_is_named(tmp_path, monkeypatch):
    import builtins

    from topoeval import _io

    path = tmp_path / "g.json"
    path.write_text('{"nodes": []}')
    opened = []

    def open_once(file, *args, **kwargs):  # the head is read, then the file is gone
        opened.append(file)
        if len(opened) > 1:
            raise FileNotFoundError(2, "No such file or directory")
        return builtins.open(file, *args, **kwargs)

    monkeypatch.setattr(_io, "open", open_once, raising=False)
    with pytest.raises(TopoevalError, match=exact(f"{path}: graph file not found")):
        detect_format(path)
    assert len(opened) == 2
