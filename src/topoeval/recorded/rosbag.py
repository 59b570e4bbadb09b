"""ROS 1 and ROS 2 bags (through `rosbags`) into episodes.

Read: one range topic (sensor_msgs/PointCloud2 or sensor_msgs/LaserScan), one nav_msgs/Odometry
topic for the odometry, and the ground truth from a second Odometry topic or a TUM file. Each
range message becomes a frame at its header stamp; poses are interpolated there. Frames outside
the spans of the ground truth or the odometry, or not later than the previous frame, are dropped
and counted in the metadata.

Frames: TF is not read. The range data are taken as given in the robot frame, moved by
`sensor_pose` (x, y, z, yaw of the sensor in the robot frame): scans default to a plane 0.3 m
above the floor, clouds to no offset (their z already measured from the floor).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import FormatError, InputError, TopoevalError
from ..maps import OccupancyMap, load_map
from ..sim.episode import EpisodeWriter
from ..sim.odometry import NoiseModel, integrate_odometry
from ..sim.poses import planar_to_pose7, pose7_to_planar
from ..sim.seeds import STREAM_ODOMETRY, rng_stream
from ..sim.sensors import scan_spec
from ..trajectory import Trajectory, read_tum, yaw_to_quat
from ._common import Progress, resolve_noise
from .gridmap import ROBOT_RADIUS, GridAccumulator, check_free_radius

ODOMETRY = "nav_msgs/msg/Odometry"
SCAN = "sensor_msgs/msg/LaserScan"
CLOUD = "sensor_msgs/msg/PointCloud2"
_FLOAT_TYPES = {7: "f4", 8: "f8"}  # sensor_msgs/PointField FLOAT32, FLOAT64


def _import_rosbags():
    try:
        from rosbags.highlevel import AnyReader, AnyReaderError
        from rosbags.rosbag1 import ReaderError as Reader1Error
        from rosbags.rosbag2 import ReaderError as Reader2Error
        from rosbags.typesys import Stores, get_typestore
    except ImportError as err:
        raise TopoevalError(f"reading ROS bags needs rosbags ({err}); install the extra: pip install 'topoeval[ros]'") from err
    return AnyReader, (AnyReaderError, Reader1Error, Reader2Error), Stores, get_typestore


def _stamp(msg: Any, fallback_ns: int) -> float:
    st = msg.header.stamp
    ns = int(st.sec) * 1_000_000_000 + int(st.nanosec)
    return (ns if ns > 0 else fallback_ns) * 1e-9


def cloud_points(msg: Any, where: str = "PointCloud2") -> np.ndarray:
    """(K, 3) float32 finite x, y, z of a sensor_msgs/PointCloud2 message."""
    fields = {f.name: f for f in msg.fields}
    if not {"x", "y", "z"} <= set(fields):
        raise FormatError(f"{where}: point cloud lacks x, y, z fields (has {sorted(fields)})")
    end = ">" if msg.is_bigendian else "<"
    try:
        formats = [end + _FLOAT_TYPES[int(fields[k].datatype)] for k in "xyz"]
    except KeyError:
        raise FormatError(f"{where}: point cloud x, y, z must be FLOAT32 or FLOAT64") from None
    h, w, step, row = int(msg.height), int(msg.width), int(msg.point_step), int(msg.row_step)
    # rosbags hands over uint8 arrays; other producers may give bytes
    data = msg.data.reshape(-1) if isinstance(msg.data, np.ndarray) else np.frombuffer(bytes(msg.data), np.uint8)
    ends = [int(fields[k].offset) + (8 if int(fields[k].datatype) == 8 else 4) for k in "xyz"]
    if w * step > row or len(data) < h * row or max(ends) > step:
        raise FormatError(f"{where}: point cloud sizes do not match its data ({h}x{w}, step {step}, row {row}, {len(data)} bytes)")
    rows = data[: h * row].reshape(h, row)[:, : w * step].reshape(-1)
    dtype = np.dtype({"names": ["x", "y", "z"], "formats": formats,
                      "offsets": [int(fields[k].offset) for k in "xyz"], "itemsize": step})
    arr = rows.view(dtype) if rows.size else np.zeros(0, dtype)
    xyz = np.column_stack([arr["x"], arr["y"], arr["z"]]).astype(np.float32)
    return xyz[np.all(np.isfinite(xyz), axis=1)]


def _odometry(reader: Any, conn: Any, where: str) -> Trajectory:
    times, rows = [], []
    for c, t_ns, raw in reader.messages(connections=[conn]):
        msg = reader.deserialize(raw, c.msgtype)
        t = _stamp(msg, t_ns)
        if times and t <= times[-1]:
            continue
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        times.append(t)
        rows.append([p.x, p.y, p.z, q.x, q.y, q.z, q.w])
    if len(times) < 2:
        raise InputError(f"{where}: topic {conn.topic} has {len(times)} odometry message(s), need at least 2")
    a = np.array(rows, dtype=np.float64)
    return Trajectory(np.array(times), a[:, :3], a[:, 3:], source=f"{where} {conn.topic}")


@dataclass(frozen=True)
class BagTopics:
    """The connections an episode is read from (rosbags `Connection`s)."""

    range: Any
    odom: Any
    gt: Any | None

    @property
    def is_scan(self) -> bool:
        return self.range.msgtype == SCAN


def choose_topics(connections: list[Any], where: str, *, odom_topic: str | None = None, gt_topic: str | None = None,
                  scan_topic: str | None = None, cloud_topic: str | None = None) -> BagTopics:
    """The range, odometry and ground-truth connections; a topic left out is found by its type
    when exactly one topic has it."""
    by_topic = {c.topic: c for c in connections}

    def pick(topic: str | None, types: tuple[str, ...], what: str, exclude: str | None = None) -> Any:
        if topic is not None:
            if topic not in by_topic:
                raise InputError(f"{where}: no topic {topic} (topics: {', '.join(sorted(by_topic)) or 'none'})")
            if by_topic[topic].msgtype not in types:
                raise InputError(f"{where}: topic {topic} is {by_topic[topic].msgtype}, expected {' or '.join(types)}")
            return by_topic[topic]
        cands = [c for c in connections if c.msgtype in types and c.topic != exclude]
        if len(cands) != 1:
            found = ", ".join(c.topic for c in cands) or "none"
            raise InputError(f"{where}: cannot tell the {what} topic ({' or '.join(types)}: {found}); name it")
        return cands[0]

    if scan_topic is not None and cloud_topic is not None:
        raise InputError("give scan_topic or cloud_topic, not both")
    gt = pick(gt_topic, (ODOMETRY,), "ground truth") if gt_topic is not None else None
    odom = pick(odom_topic, (ODOMETRY,), "odometry", exclude=gt_topic)
    if gt is not None and gt.topic == odom.topic:
        raise InputError(f"{where}: the odometry and ground-truth topics must differ ({odom.topic})")
    if scan_topic is not None:
        rng = pick(scan_topic, (SCAN,), "scan")
    elif cloud_topic is not None:
        rng = pick(cloud_topic, (CLOUD,), "point cloud")
    else:
        rng = pick(None, (SCAN, CLOUD), "range (LaserScan or PointCloud2)")
    return BagTopics(rng, odom, gt)


def _scan_points(msg: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(K, 3) returns in the scanner frame, (B,) float32 ranges (inf: none), (B,) beam angles."""
    r = np.asarray(msg.ranges, dtype=np.float64)
    a = float(msg.angle_min) + np.arange(len(r)) * float(msg.angle_increment)
    valid = np.isfinite(r) & (r >= float(msg.range_min)) & (r <= float(msg.range_max))
    pts = np.column_stack([r[valid] * np.cos(a[valid]), r[valid] * np.sin(a[valid]), np.zeros(int(valid.sum()))])
    return pts, np.where(valid, r, np.inf).astype(np.float32), a


def _mount(local: np.ndarray, mount: tuple[float, float, float, float]) -> np.ndarray:
    """Sensor-frame points -> robot frame, for a sensor at (x, y, z, yaw) on the robot."""
    x, y, z, yaw = mount
    c, s = math.cos(yaw), math.sin(yaw)
    return np.column_stack([c * local[:, 0] - s * local[:, 1] + x, s * local[:, 0] + c * local[:, 1] + y, local[:, 2] + z])


def bag_episode(
    path: str | os.PathLike,
    out: str | os.PathLike,
    *,
    odom_topic: str | None = None,
    gt_topic: str | None = None,
    gt_tum: str | os.PathLike | None = None,
    scan_topic: str | None = None,
    cloud_topic: str | None = None,
    noise: str | NoiseModel = "none",
    noise_options: dict[str, Any] | None = None,
    seed: int = 0,
    sensor_pose: tuple[float, float, float, float] | None = None,
    gt_map: str | os.PathLike | OccupancyMap | None = None,
    map_resolution: float = 0.05,
    map_band: tuple[float, float] = (0.1, 2.0),
    map_max_range: float = 30.0,
    no_return_free: float = 0.0,
    min_free_radius: float = ROBOT_RADIUS,
    tolerance: float = 0.1,
    chunk_size: int = 64,
    progress: Progress | None = None,
) -> Path:
    """Turn a ROS bag (a ROS 1 .bag file or a ROS 2 bag directory) into an episode at `out`.

    Topics left out are found by type when only one topic has it. The odometry is the odometry
    topic's motion with `noise` added (seeded, default none: real odometry drifts already),
    aligned to the ground truth at the first frame. `gt_map`: a map_server YAML or a map; by
    default the map is ray-cast from the range data at the ground-truth poses (cloud points with
    z in `map_band` metres, rays up to `map_max_range`), its free cells those a disk of
    `min_free_radius` metres of free cells covers (default: the robot's radius; 0: every cell a
    ray passed through; see `gridmap`). `tolerance`: seconds a frame may lie
    outside the pose spans and still take their end pose.
    """
    AnyReader, bag_errors, Stores, get_typestore = _import_rosbags()
    path = Path(path)
    if not path.exists():
        raise TopoevalError(f"{path}: ROS bag not found")
    if gt_topic is None and gt_tum is None:
        raise InputError(f"{path}: give the ground truth as gt_topic (nav_msgs/Odometry) or gt_tum (TUM file)")
    noise_name, model = resolve_noise(noise, noise_options)
    min_free_radius = check_free_radius(min_free_radius, str(path))
    if isinstance(gt_map, (str, os.PathLike)):
        gt_map = load_map(gt_map)
    tum = read_tum(gt_tum) if gt_tum is not None else None
    try:
        reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except (*bag_errors, FileNotFoundError) as err:
        raise FormatError(f"{path}: not a readable ROS bag ({err})") from None
    writer: EpisodeWriter | None = None
    try:
        topics = choose_topics(reader.connections, str(path), odom_topic=odom_topic, gt_topic=gt_topic,
                               scan_topic=scan_topic, cloud_topic=cloud_topic)
        odom_traj = _odometry(reader, topics.odom, str(path))
        gt_traj = _odometry(reader, topics.gt, str(path)) if topics.gt is not None else tum
        assert gt_traj is not None
        noisy = integrate_odometry(odom_traj.planar(), odom_traj.timestamps, model, rng_stream(seed, STREAM_ODOMETRY))
        noisy_traj = Trajectory(odom_traj.timestamps, np.column_stack([noisy[:, :2], odom_traj.positions[:, 2]]),
                                yaw_to_quat(noisy[:, 2]))
        mount = sensor_pose if sensor_pose is not None else (0.0, 0.0, 0.3 if topics.is_scan else 0.0, 0.0)
        lo = max(gt_traj.timestamps[0], odom_traj.timestamps[0]) - tolerance
        hi = min(gt_traj.timestamps[-1], odom_traj.timestamps[-1]) + tolerance
        acc: GridAccumulator | None = None
        align = spec = None
        dropped = {"outside_poses": 0, "not_increasing": 0}
        last_t = -math.inf
        total, done = topics.range.msgcount, 0
        for c, t_ns, raw in reader.messages(connections=[topics.range]):
            done += 1
            msg = reader.deserialize(raw, c.msgtype)
            t = _stamp(msg, t_ns)
            if not (lo <= t <= hi) or t <= last_t:
                dropped["outside_poses" if not (lo <= t <= hi) else "not_increasing"] += 1
                continue
            last_t = t
            scan = None
            if topics.is_scan:
                local, scan, angles = _scan_points(msg)
                if spec is None:
                    spec = scan_spec(angles, float(msg.range_min), float(msg.range_max))
                elif len(scan) != spec["beams"]:
                    raise FormatError(f"{path}: scans on {c.topic} change from {spec['beams']} to {len(scan)} beams")
            else:
                local = cloud_points(msg, f"{path} {c.topic}").astype(np.float64)
            pts = _mount(local, mount)
            gpos, gq = gt_traj.poses_at(np.array([t]), tolerance=tolerance)
            opos, oq = noisy_traj.poses_at(np.array([t]), tolerance=tolerance)
            gt7 = np.concatenate([gpos[0], gq[0]])
            gt_planar = pose7_to_planar(gt7)[0]
            odom_planar = pose7_to_planar(np.concatenate([opos[0], oq[0]]))[0]
            if align is None:
                # place the odometry frame so that its first frame pose is the ground truth's
                align = _relative(gt_planar, odom_planar)
            odom7 = planar_to_pose7(_compose(align, odom_planar), gt7[2])[0]
            if writer is None:
                meta = _meta(path, topics, gt_tum, noise_name, model, seed, mount, spec, gt_map, map_resolution, map_band,
                             min_free_radius)
                writer = EpisodeWriter(out, meta=meta, scan_spec=spec, chunk_size=chunk_size)
            writer.add(t, gt7, odom7, pts, scan)
            if gt_map is None:
                if acc is None:
                    margin = min(map_max_range, spec["range_max"]) if spec else map_max_range
                    g = gt_traj.positions[:, :2]
                    acc = GridAccumulator(*(g.min(axis=0) - margin), *(g.max(axis=0) + margin), map_resolution)
                _add_map_rays(acc, gt_planar, pts, scan, spec, mount, map_band, map_max_range, no_return_free)
            if progress is not None and (done % 16 == 0 or done == total):
                progress(done, total)
        if writer is None:
            raise InputError(f"{path}: no {topics.range.msgtype} message on {topics.range.topic} lies within the pose spans")
        writer.meta["frames_dropped"] = dropped
        writer.meta["trajectory"] = {"source": gt_topic or str(gt_tum), "frames": len(writer)}
        writer.set_map(gt_map if gt_map is not None else
                       acc.to_map(min_free_radius=min_free_radius, source=str(path)))  # type: ignore[union-attr]
        writer.close()
    except bag_errors as err:
        if writer is not None:
            writer.abort()
        raise FormatError(f"{path}: damaged ROS bag ({err})") from None
    except BaseException:
        if writer is not None:
            writer.abort()
        raise
    finally:
        reader.close()
    return Path(out)


def _relative(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The planar transform T with T (+) b = a."""
    yaw = a[2] - b[2]
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([a[0] - (c * b[0] - s * b[1]), a[1] - (s * b[0] + c * b[1]), yaw])


def _compose(t: np.ndarray, p: np.ndarray) -> np.ndarray:
    c, s = math.cos(t[2]), math.sin(t[2])
    return np.array([t[0] + c * p[0] - s * p[1], t[1] + s * p[0] + c * p[1], t[2] + p[2]])


def _add_map_rays(acc: GridAccumulator, pose: np.ndarray, pts: np.ndarray, scan: np.ndarray | None,
                  spec: dict[str, Any] | None, mount: tuple[float, float, float, float], band: tuple[float, float],
                  max_range: float, no_return_free: float) -> None:
    """Rays of one frame from the sensor to its robot-frame points, at the robot's pose."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    origin = pose[:2] + np.array([c * mount[0] - s * mount[1], s * mount[0] + c * mount[1]])
    if scan is None:
        pts = pts[(pts[:, 2] >= band[0]) & (pts[:, 2] <= band[1])]
    world = np.column_stack([pose[0] + c * pts[:, 0] - s * pts[:, 1], pose[1] + s * pts[:, 0] + c * pts[:, 1]])
    d = world - origin
    dist = np.hypot(d[:, 0], d[:, 1])
    far = dist > max_range
    ends = np.where(far[:, None], origin + d * (max_range / np.maximum(dist, 1e-12))[:, None], world)
    acc.add_rays(np.broadcast_to(origin, ends.shape), ends, ~far)
    if scan is not None and spec is not None and no_return_free > 0:
        a = spec["angle_min"] + np.arange(spec["beams"]) * spec["angle_increment"] + pose[2] + mount[3]
        miss = ~np.isfinite(scan)
        ends = origin + no_return_free * np.column_stack([np.cos(a[miss]), np.sin(a[miss])])
        acc.add_rays(np.broadcast_to(origin, ends.shape), ends, False)


def _meta(path: Path, topics: BagTopics, gt_tum: Any, noise_name: str, model: NoiseModel, seed: int,
          mount: tuple[float, float, float, float], spec: dict[str, Any] | None, gt_map: OccupancyMap | None,
          resolution: float, band: tuple[float, float], min_free_radius: float) -> dict[str, Any]:
    return {
        "source": "rosbag",
        "bag": {"path": str(path), "name": path.name, "range_topic": topics.range.topic,
                "range_type": topics.range.msgtype, "odom_topic": topics.odom.topic,
                "gt_topic": topics.gt.topic if topics.gt is not None else None,
                "gt_tum": str(gt_tum) if gt_tum is not None else None},
        "sensor": {"name": "rosbag-" + ("scan" if topics.is_scan else "cloud"), "kind": "lidar2d" if topics.is_scan else "cloud",
                   "mount": list(mount), "height": mount[2], "max_range": spec["range_max"] if spec else None, "scan": spec},
        "noise": {"name": noise_name, **model.describe()},
        "seed": int(seed),
        "map": ({"from": "map file", "resolution": gt_map.resolution, "file": gt_map.source} if gt_map is not None else
                {"from": "range data at ground-truth poses", "resolution": resolution, "band": list(band),
                 "min_free_radius": min_free_radius}),
    }
