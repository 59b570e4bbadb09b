import numpy as np
import pytest

pytest.importorskip("rosbags")
pytest.importorskip("trimesh")

from _simworld import box_room  # noqa: E402
from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import Writer as Writer2  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from topoeval.errors import FormatError, InputError, TopoevalError  # noqa: E402
from topoeval.maps import FREE, OCCUPIED  # noqa: E402
from topoeval.recorded.rosbag import bag_episode  # noqa: E402
from topoeval.sim import SensorRig, get_sensor, open_episode  # noqa: E402
from topoeval.sim.raycast import RayCaster  # noqa: E402
from topoeval.trajectory import Trajectory, write_tum  # noqa: E402

N = 30
T0 = 1_700_000_000.0


def _run():
    t = T0 + np.arange(N) * 0.1
    p = np.column_stack([np.linspace(-3, 3, N), np.linspace(-1, 1, N), np.linspace(0.0, 1.2, N)])
    return t, p


class _Bag:
    """Writes a bag of a robot crossing the 10 x 6 m box room with rosbags' own writers."""

    def __init__(self, ros2: bool):
        self.ros2 = ros2
        self.ts = get_typestore(Stores.ROS2_HUMBLE if ros2 else Stores.ROS1_NOETIC)
        self.T = self.ts.types

    def header(self, t, frame):
        stamp = self.T["builtin_interfaces/msg/Time"](sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))
        H = self.T["std_msgs/msg/Header"]
        return H(stamp=stamp, frame_id=frame) if self.ros2 else H(seq=0, stamp=stamp, frame_id=frame)

    def odometry(self, t, x, y, yaw):
        T = self.T
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0),
            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=float(np.sin(yaw / 2)), w=float(np.cos(yaw / 2))))
        zero = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
        return T["nav_msgs/msg/Odometry"](
            header=self.header(t, "odom"), child_frame_id="base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](
                twist=T["geometry_msgs/msg/Twist"](linear=zero, angular=zero), covariance=np.zeros(36)))

    def scan(self, t, ranges, angles):
        return self.T["sensor_msgs/msg/LaserScan"](
            header=self.header(t, "laser"), angle_min=float(angles[0]), angle_max=float(angles[-1]),
            angle_increment=float(angles[1] - angles[0]), time_increment=0.0, scan_time=0.1, range_min=0.1,
            range_max=8.0, ranges=np.asarray(ranges, np.float32), intensities=np.zeros(0, np.float32))

    def cloud(self, t, pts):
        T = self.T
        F = T["sensor_msgs/msg/PointField"]
        # x, y, z float32 plus a float64 intensity, to exercise offsets and the point step
        fields = [F(name="x", offset=0, datatype=7, count=1), F(name="y", offset=4, datatype=7, count=1),
                  F(name="z", offset=8, datatype=7, count=1), F(name="intensity", offset=16, datatype=8, count=1)]
        rec = np.zeros(len(pts), dtype=np.dtype({"names": ["x", "y", "z", "i"], "formats": ["<f4", "<f4", "<f4", "<f8"],
                                                 "offsets": [0, 4, 8, 16], "itemsize": 24}))
        rec["x"], rec["y"], rec["z"] = pts[:, 0], pts[:, 1], pts[:, 2]
        data = np.frombuffer(rec.tobytes(), np.uint8)
        return T["sensor_msgs/msg/PointCloud2"](
            header=self.header(t, "base_link"), height=1, width=len(pts), fields=fields, is_bigendian=False,
            point_step=24, row_step=24 * len(pts), data=data, is_dense=True)

    def write(self, path, *, cloud=False, odom_offset=(0.5, -0.2, 0.1), gt=True):
        ser = self.ts.serialize_cdr if self.ros2 else self.ts.serialize_ros1
        room = RayCaster(box_room())
        sensor = get_sensor("panoramic", width=16, image_height=9) if cloud else get_sensor("lidar", beams=90, max_range=8.0)
        rig = SensorRig(sensor, room)
        t, p = _run()
        writer = Writer2(path, version=9) if self.ros2 else Writer1(path)
        readings = []
        with writer as w:
            kind = "sensor_msgs/msg/PointCloud2" if cloud else "sensor_msgs/msg/LaserScan"
            c_range = w.add_connection("/points" if cloud else "/scan", kind, typestore=self.ts)
            c_odom = w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=self.ts)
            c_gt = w.add_connection("/ground_truth", "nav_msgs/msg/Odometry", typestore=self.ts) if gt else None
            for i in range(N):
                ns = int(round(t[i] * 1e9))
                r = rig.observe(*p[i])
                readings.append(r)
                msg = self.cloud(t[i], r.points) if cloud else self.scan(t[i], r.scan, sensor.angles())
                w.write(c_range, ns, ser(msg, kind))
                # odometry in its own frame: shifted and rotated, same motion
                c, s = np.cos(odom_offset[2]), np.sin(odom_offset[2])
                ox, oy = c * p[i, 0] - s * p[i, 1] + odom_offset[0], s * p[i, 0] + c * p[i, 1] + odom_offset[1]
                w.write(c_odom, ns, ser(self.odometry(t[i], ox, oy, p[i, 2] + odom_offset[2]), "nav_msgs/msg/Odometry"))
                if gt:
                    w.write(c_gt, ns, ser(self.odometry(t[i], *p[i]), "nav_msgs/msg/Odometry"))
        return path, readings


@pytest.mark.parametrize("ros2", [False, True], ids=["ros1", "ros2"])
def test_scan_bag_round_trip(tmp_path, ros2):
    path, readings = _Bag(ros2).write(tmp_path / ("run" if ros2 else "run.bag"))
    ep = open_episode(bag_episode(path, tmp_path / "run.episode", odom_topic="/odom", gt_topic="/ground_truth",
                                  map_resolution=0.1))
    t, p = _run()
    assert len(ep) == N and ep.meta["source"] == "rosbag" and ep.meta["bag"]["range_topic"] == "/scan"
    np.testing.assert_allclose(ep.timestamps, t, atol=1e-6)
    np.testing.assert_allclose(ep.gt_trajectory().planar(), p, atol=1e-9)
    # the shifted odometry frame is moved onto the ground truth; without noise they agree
    np.testing.assert_allclose(ep.odom_poses[:, :2], ep.gt_poses[:, :2], atol=1e-6)
    assert ep.scan_spec["beams"] == 90
    for f, r in zip(ep.frames(), readings):
        np.testing.assert_array_equal(f.scan, r.scan)
        np.testing.assert_allclose(f.points, r.points, atol=6e-4)
    m = ep.gt_map
    free = m.world_to_cell(np.array([[0.0, 0.0], [3.0, 1.0]]))
    wall = m.world_to_cell(np.array([[4.99, 0.0], [0.0, 2.99]]))
    assert np.all(m.grid[free[:, 0], free[:, 1]] == FREE)
    assert np.all(m.grid[wall[:, 0], wall[:, 1]] == OCCUPIED)


def test_scan_bag_map_keeps_what_a_robot_covers(tmp_path):
    from topoeval.recorded.gridmap import open_free_space

    path, _ = _Bag(False).write(tmp_path / "run.bag")
    kw = dict(odom_topic="/odom", gt_topic="/ground_truth")
    ep = open_episode(bag_episode(path, tmp_path / "a.episode", **kw))
    plain = open_episode(bag_episode(path, tmp_path / "b.episode", min_free_radius=0.0, **kw))
    assert ep.meta["map"]["min_free_radius"] == 0.18 and plain.meta["map"]["min_free_radius"] == 0.0
    np.testing.assert_array_equal(ep.gt_map.grid, open_free_space(plain.gt_map.grid, 0.05, 0.18))
    assert 0 < ep.gt_map.free_mask().sum() < plain.gt_map.free_mask().sum()
    with pytest.raises(InputError, match="min_free_radius"):
        bag_episode(path, tmp_path / "c.episode", min_free_radius=float("nan"), **kw)


@pytest.mark.parametrize("ros2", [False, True], ids=["ros1", "ros2"])
def test_cloud_bag_with_tum_ground_truth(tmp_path, ros2):
    path, readings = _Bag(ros2).write(tmp_path / ("run" if ros2 else "run.bag"), cloud=True, gt=False)
    t, p = _run()
    write_tum(Trajectory.from_planar(t, p), tmp_path / "gt.tum")
    ep = open_episode(bag_episode(path, tmp_path / "run.episode", gt_tum=tmp_path / "gt.tum", noise="paper", seed=3))
    assert len(ep) == N and ep.scan_spec is None and ep.meta["sensor"]["kind"] == "cloud"
    np.testing.assert_allclose(ep.gt_trajectory().planar(), p, atol=1e-6)
    assert not np.allclose(ep.odom_poses[-1, :2], ep.gt_poses[-1, :2], atol=1e-6)  # paper noise on top
    for f, r in zip(ep.frames(), readings):
        np.testing.assert_allclose(f.points, r.points, atol=6e-4)
    assert ep.gt_map.occupied_mask().sum() > 50


def test_topic_errors(tmp_path):
    path, _ = _Bag(True).write(tmp_path / "run")
    with pytest.raises(InputError, match="cannot tell the odometry topic .nav_msgs/msg/Odometry: /odom, /ground_truth"):
        bag_episode(path, tmp_path / "a.episode", gt_tum=_tum(tmp_path))
    with pytest.raises(InputError, match="no topic /laser"):
        bag_episode(path, tmp_path / "a.episode", odom_topic="/odom", gt_topic="/ground_truth", scan_topic="/laser")
    with pytest.raises(InputError, match="topic /odom is nav_msgs/msg/Odometry, expected sensor_msgs/msg/PointCloud2"):
        bag_episode(path, tmp_path / "a.episode", odom_topic="/odom", gt_topic="/ground_truth", cloud_topic="/odom")
    with pytest.raises(InputError, match="give the ground truth"):
        bag_episode(path, tmp_path / "a.episode", odom_topic="/odom")
    # the odometry topic is found when the ground truth topic is named
    ep = open_episode(bag_episode(path, tmp_path / "a.episode", gt_topic="/ground_truth"))
    assert ep.meta["bag"]["odom_topic"] == "/odom"


def _tum(tmp_path):
    t, p = _run()
    write_tum(Trajectory.from_planar(t, p), tmp_path / "gt.tum")
    return tmp_path / "gt.tum"


def test_frames_outside_the_ground_truth_are_dropped(tmp_path):
    path, _ = _Bag(False).write(tmp_path / "run.bag", gt=False)
    t, p = _run()
    write_tum(Trajectory.from_planar(t[10:20], p[10:20]), tmp_path / "gt.tum")
    ep = open_episode(bag_episode(path, tmp_path / "a.episode", gt_tum=tmp_path / "gt.tum", tolerance=0.05))
    assert len(ep) == 10 and ep.meta["frames_dropped"]["outside_poses"] == 20


def test_not_a_bag(tmp_path):
    bad = tmp_path / "bad.bag"
    bad.write_bytes(b"not a bag at all")
    with pytest.raises(FormatError, match="bad.bag: not a readable ROS bag"):
        bag_episode(bad, tmp_path / "a.episode", gt_topic="/gt")
    with pytest.raises(TopoevalError, match="missing.bag: ROS bag not found"):
        bag_episode(tmp_path / "missing.bag", tmp_path / "a.episode", gt_topic="/gt")
    assert not (tmp_path / "a.episode").exists()


def test_cli_from_bag(tmp_path, capsys):
    from topoeval.cli import main

    path, _ = _Bag(False).write(tmp_path / "run.bag")
    out = tmp_path / "cli.episode"
    assert main(["episode", "from-bag", str(path), "-o", str(out), "--gt-topic", "/ground_truth", "-q"]) == 0
    assert "30 frames" in capsys.readouterr().out
    assert main(["episode", "export", str(out), "--gt", str(tmp_path / "gt.tum"), "--map", str(tmp_path / "m.yaml")]) == 0
    assert (tmp_path / "gt.tum").exists() and (tmp_path / "m.pgm").exists()
