import math

import numpy as np
import pytest

trimesh = pytest.importorskip("trimesh")

from _simworld import box_room, mesh_distance, room_with_pillar, to_world  # noqa: E402

from topoeval.errors import TopoevalError  # noqa: E402
from topoeval.sim import SENSORS, SensorRig, get_sensor, list_sensors  # noqa: E402
from topoeval.sim.raycast import RayCaster  # noqa: E402


@pytest.fixture(scope="module")
def room():
    return room_with_pillar(floor_z=0.5)


@pytest.fixture(scope="module")
def caster(room):
    return RayCaster(room)


def test_registry_lists_both_sensors():
    assert {"panoramic", "lidar"} <= set(list_sensors())
    assert get_sensor("panoramic").cameras == 4
    assert get_sensor("lidar", beams=90).beams == 90


def test_embree_is_the_backend():
    pytest.importorskip("embreex")
    assert trimesh.ray.has_embree
    c = RayCaster(box_room())
    assert c.backend == "embreex"
    assert type(c._scene).__module__.startswith("embreex")


@pytest.mark.parametrize("name", ["panoramic", "lidar"])
def test_points_lie_on_the_mesh(room, caster, name):
    rig = SensorRig(get_sensor(name), caster, floor_z=0.5)
    for x, y, yaw in [(0.0, 0.0, 0.0), (-3.1, 1.7, 2.2), (3.5, -2.0, -1.0)]:
        r = rig.observe(x, y, yaw)
        assert r.points.dtype == np.float32 and r.points.shape[1] == 3 and len(r.points) > 100
        d = mesh_distance(room, to_world(r.points, x, y, yaw, floor_z=0.5))
        assert d.max() < 1e-4


def test_panoramic_geometry(caster):
    s = get_sensor("panoramic")
    assert s.width * s.image_height * s.cameras == 9216
    assert s.describe()["vfov_deg"] == pytest.approx(2 * math.degrees(math.atan(18 / 32)))
    r = SensorRig(s, caster, floor_z=0.5).observe(0.0, 0.0, 0.0)
    # z above the floor: the floor at 0, the ceiling at 3 m
    assert r.points[:, 2].min() == pytest.approx(0.0, abs=1e-4)
    assert r.points[:, 2].max() <= 3.0 + 1e-4
    # depth along each camera axis stays within [0.2, 8]
    ang = np.arctan2(r.points[:, 1], r.points[:, 0])
    axis = np.round(ang / (np.pi / 2)) * (np.pi / 2)
    depth = r.points[:, 0] * np.cos(axis) + r.points[:, 1] * np.sin(axis)
    assert depth.min() >= 0.2 - 1e-4 and depth.max() <= 8.0 + 1e-4


def test_depth_limit_drops_far_surfaces():
    far_room = box_room(30.0, 30.0)
    r = SensorRig(get_sensor("panoramic"), RayCaster(far_room)).observe(0.0, 0.0, 0.3)
    # walls are 15 m away: only floor and ceiling within 8 m of depth remain
    z = r.points[:, 2]
    assert np.all((z < 1e-3) | (z > 3.0 - 1e-3))
    assert len(r.points) < 9216


def test_lidar_scan_in_box_room_is_exact():
    s = get_sensor("lidar", beams=4, max_range=20.0)
    # facing +x from (1, 0.5): walls at x = 5, y = 3, x = -5, y = -3
    r = SensorRig(s, RayCaster(box_room())).observe(1.0, 0.5, 0.0)
    np.testing.assert_allclose(s.angles(), [-np.pi, -np.pi / 2, 0.0, np.pi / 2])
    np.testing.assert_allclose(r.scan, [6.0, 3.5, 4.0, 2.5], atol=1e-4)
    np.testing.assert_allclose(r.points[:, 2], 0.3)
    # rotate the robot by 90 degrees: the beam ahead now sees the y = 3 wall
    r = SensorRig(s, RayCaster(box_room())).observe(1.0, 0.5, np.pi / 2)
    np.testing.assert_allclose(r.scan, [3.5, 4.0, 2.5, 6.0], atol=1e-4)


def test_lidar_out_of_range_is_inf():
    s = get_sensor("lidar", beams=4, max_range=3.6)
    r = SensorRig(s, RayCaster(box_room())).observe(1.0, 0.5, 0.0)
    assert np.isinf(r.scan[[0, 2]]).all() and np.isfinite(r.scan[[1, 3]]).all()
    assert len(r.points) == 2


def test_fan_lidar_spans_fov_with_ends():
    s = get_sensor("lidar", beams=181, fov_deg=180.0)
    a = s.angles()
    assert a[0] == pytest.approx(-np.pi / 2) and a[-1] == pytest.approx(np.pi / 2) and a[90] == pytest.approx(0.0)


def test_batched_equals_single(caster):
    rig = SensorRig(get_sensor("panoramic", width=16, image_height=9), caster, floor_z=0.5)
    poses = np.array([[0.0, 0.0, 0.0], [1.0, -1.0, 1.0], [-2.0, 1.5, -2.5]])
    batch = rig.observe_many(poses)
    for p, b in zip(poses, batch):
        np.testing.assert_array_equal(rig.observe(*p).points, b.points)


def test_range_noise_is_seeded(caster):
    s = get_sensor("lidar", range_noise_std=0.02)
    a = SensorRig(s, caster, floor_z=0.5, rng=np.random.default_rng(3)).observe(0.0, 0.0, 0.0)
    b = SensorRig(s, caster, floor_z=0.5, rng=np.random.default_rng(3)).observe(0.0, 0.0, 0.0)
    c = SensorRig(s, caster, floor_z=0.5, rng=np.random.default_rng(4)).observe(0.0, 0.0, 0.0)
    exact = SensorRig(get_sensor("lidar"), caster, floor_z=0.5).observe(0.0, 0.0, 0.0)
    np.testing.assert_array_equal(a.scan, b.scan)
    assert not np.array_equal(a.scan, c.scan)
    err = (a.scan - exact.scan)[np.isfinite(exact.scan)]
    assert 0.015 < err.std() < 0.025


def test_ranges_agree_with_trimesh_ray_interface(room, caster):
    d, _, far = get_sensor("panoramic", width=32, image_height=18).rays()
    o = np.broadcast_to([0.4, -0.3, 1.38], d.shape)
    ours = caster.cast(o, d, far)
    loc, idx, _ = room.ray.intersects_location(o, d, multiple_hits=False)
    ref = np.full(len(d), np.inf)
    ref[idx] = np.linalg.norm(loc - o[idx], axis=1)
    ref[ref >= far] = np.inf
    np.testing.assert_array_equal(np.isfinite(ours), np.isfinite(ref))
    np.testing.assert_allclose(ours[np.isfinite(ours)], ref[np.isfinite(ref)], atol=1e-4)


def test_trimesh_fallback_agrees(caster):
    pytest.importorskip("rtree")
    s = get_sensor("lidar", beams=36)
    fast = SensorRig(s, caster, floor_z=0.5).observe(0.3, 0.2, 0.1)
    slow = SensorRig(s, RayCaster(caster.mesh, backend="trimesh"), floor_z=0.5).observe(0.3, 0.2, 0.1)
    np.testing.assert_allclose(fast.scan, slow.scan, atol=1e-4)


def test_bad_options_are_clear_errors():
    with pytest.raises(TopoevalError, match="no option.*wdth"):
        get_sensor("panoramic", wdth=3)
    with pytest.raises(TopoevalError, match="unknown sensor 'sonar'"):
        get_sensor("sonar")
    with pytest.raises(TopoevalError, match="max_depth"):
        get_sensor("panoramic", min_depth=9.0)
    assert SENSORS.parse_options("panoramic", ["width=128", "max-depth=5"]) == {"width": 128, "max_depth": 5.0}
    with pytest.raises(TopoevalError, match="KEY=VALUE"):
        SENSORS.parse_options("lidar", ["beams"])
    with pytest.raises(TopoevalError, match="cannot read 'many' as int"):
        SENSORS.parse_options("lidar", ["beams=many"])
