"""CARMEN robot logs (plain or gzip text) into episodes.

Lines read (fields separated by blanks):

    FLASER n r1 .. rn x y theta odom_x odom_y odom_theta timestamp host logger_timestamp
    ODOM x y theta tv rv accel timestamp host logger_timestamp
    PARAM name value host logger_timestamp

FLASER ranges are metres over a fan of `fov` (pi unless PARAM laser_front_laser_resolution says
otherwise) spread evenly from -fov/2 to +fov/2; readings at or above the maximum range (PARAM
robot_front_laser_max, else the largest reading of the log) are "no return". In "corrected" logs
the FLASER pose is the SLAM-corrected laser pose: it serves as ground truth, and the ground-truth
map is built from the scans at those poses. Other message types (NEFF, SYNC, ...) are skipped and
counted; ODOM lines that are markers (corrected logs follow each scan with one repeating its
corrected pose, at time 0 or a garbage time) are skipped. Times: the log's own clock when it
orders the scans, else re-timed from message order (`carmen_clock`).
"""

from __future__ import annotations

import dataclasses
import gzip
import io
import math
import os
import re
import zlib
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_write_bytes, open_input
from ..errors import FormatError, InputError, TopoevalError
from ..sim.odometry import NoiseModel
from ..sim.poses import planar_to_pose7
from ..sim.sensors import scan_angles, scan_spec
from ..trajectory import Trajectory
from ._common import Progress, odometry_poses, resolve_noise, trajectory_stats, write_episode
from .carmen_clock import MESSAGE_PERIOD, resolve_clock
from .gridmap import ROBOT_RADIUS, check_free_radius, map_from_scans

_MESSAGE = re.compile(r"[A-Z][A-Z0-9_]*")


@dataclass(frozen=True, eq=False)
class CarmenLog:
    """The laser scans and odometry of a CARMEN log.

    timestamps: (N,) seconds of the FLASER messages (strictly increasing).
    ranges: (N, B) float32 metres as logged.
    laser_poses: (N, 3) laser poses (x, y, theta) of the FLASER lines (ground truth in corrected logs).
    odom_poses: (N, 3) the odometry fields of the FLASER lines.
    odom_timestamps, odom: (M,) seconds and (M, 3) poses of the ODOM lines.
    params: PARAM name -> value; skipped: message type -> count of lines not read;
    dropped: FLASER lines dropped because their timestamp did not increase; clock: how the times
    were made (`carmen_clock`).
    """

    path: str
    timestamps: np.ndarray
    ranges: np.ndarray
    laser_poses: np.ndarray
    odom_poses: np.ndarray
    odom_timestamps: np.ndarray
    odom: np.ndarray
    params: dict[str, str] = field(default_factory=dict)
    skipped: dict[str, int] = field(default_factory=dict)
    dropped: int = 0
    clock: dict[str, Any] = field(default_factory=lambda: {"method": "log"})

    def __len__(self) -> int:
        return len(self.timestamps)

    @property
    def beams(self) -> int:
        return self.ranges.shape[1]

    def fov(self) -> float:
        """Field of view in radians: from PARAM laser_front_laser_resolution (degrees) or pi."""
        res = self.params.get("laser_front_laser_resolution")
        if res is not None:
            try:
                return math.radians(float(res)) * (self.beams - 1)
            except ValueError:
                raise FormatError(f"{self.path}: PARAM laser_front_laser_resolution is not a number: {res!r}") from None
        return math.pi

    def max_range(self) -> float:
        """Readings at or above this (metres) mean no return."""
        value = self.params.get("robot_front_laser_max")
        if value is not None:
            try:
                return float(value)
            except ValueError:
                raise FormatError(f"{self.path}: PARAM robot_front_laser_max is not a number: {value!r}") from None
        return float(self.ranges.max())


def _lines(path: Path) -> Iterator[str]:
    with open_input(path, "CARMEN log") as fh:
        gz = fh.read(2) == b"\x1f\x8b"
    raw = gzip.open(path, "rb") if gz else open(path, "rb")
    try:
        with io.TextIOWrapper(raw, encoding="utf-8", errors="strict") as text:
            yield from text
    except (gzip.BadGzipFile, EOFError, zlib.error) as err:
        raise FormatError(f"{path}: damaged gzip data ({err})") from None
    except UnicodeDecodeError:
        raise FormatError(f"{path}: not a CARMEN text log (not UTF-8 text)") from None


def read_carmen(path: str | os.PathLike, *, clock: str = "auto", message_period: float = MESSAGE_PERIOD,
                scan_rate: float | None = None, allow_drop: bool = False) -> CarmenLog:
    """Read the FLASER, ODOM and PARAM lines of a CARMEN log (gzip detected from its content).

    clock, message_period, scan_rate, allow_drop: how the scans get their times (see
    `carmen_clock.resolve_clock`): by default the log's clock when it orders the scans, else
    message order, with a `ClockWarning`.
    """
    path = Path(path)
    times: list[float] = []
    ranges: list[list[float]] = []
    poses: list[list[float]] = []
    scan_order: list[int] = []
    odom_t: list[float] = []
    odom: list[list[float]] = []
    odom_order: list[int] = []
    marker: list[bool] = []
    params: dict[str, str] = {}
    skipped: Counter[str] = Counter()
    beams = None
    order = 0  # place among the FLASER and ODOM lines that are not markers
    after_scan = False
    for lineno, line in enumerate(_lines(path), 1):
        tok = line.split()
        if not tok or tok[0].startswith("#"):
            continue
        kind = tok[0]
        try:
            if kind == "FLASER":
                n = int(tok[1])
                if n < 1 or len(tok) < 9 + n:
                    raise FormatError(f"{path}:{lineno}: FLASER with {n} readings needs {9 + n} fields, has {len(tok)}")
                if beams is None:
                    beams = n
                elif n != beams:
                    raise FormatError(f"{path}:{lineno}: FLASER has {n} readings, earlier lines {beams}")
                ranges.append([float(v) for v in tok[2:2 + n]])
                poses.append([float(v) for v in tok[2 + n:8 + n]])
                times.append(float(tok[8 + n]))
                scan_order.append(order)
                order += 1
                after_scan = True
            elif kind == "ODOM":
                if len(tok) < 8:
                    raise FormatError(f"{path}:{lineno}: ODOM needs 8 fields, has {len(tok)}")
                t = float(tok[7])
                pose = [float(v) for v in tok[1:4]]
                # corrected logs follow each scan with an ODOM line repeating its corrected pose
                # (time 0, or garbage): a marker, not odometry
                is_marker = after_scan and np.allclose(pose, poses[-1][:3], rtol=0, atol=1e-9)
                after_scan = False
                odom.append(pose)
                odom_t.append(t)
                marker.append(is_marker)
                odom_order.append(order)
                if not is_marker:
                    order += 1
            elif kind == "PARAM":
                if len(tok) >= 3:
                    params[tok[1]] = tok[2]
            elif _MESSAGE.fullmatch(kind):
                skipped[kind] += 1
            else:
                skipped["(not a message)"] += 1
        except (ValueError, IndexError):
            raise FormatError(f"{path}:{lineno}: malformed {kind} line (not a number where one is needed)") from None
    if not times:
        found = ", ".join(f"{v} {k}" for k, v in skipped.most_common(4)) or "no lines"
        raise FormatError(f"{path}: not a CARMEN laser log, no FLASER lines (found {found})")
    r = np.array(ranges, dtype=np.float32)
    p = np.array(poses, dtype=np.float64)
    if not (np.all(np.isfinite(r)) and np.all(np.isfinite(p)) and np.all(np.isfinite(times))):
        raise FormatError(f"{path}: CARMEN log has NaN or infinite values")
    o = np.array(odom, dtype=np.float64).reshape(-1, 3)
    c = resolve_clock(str(path), np.array(times), np.array(scan_order), p[:, 3:6], np.array(odom_t),
                      np.array(odom_order, dtype=np.int64), np.array(marker, dtype=bool), clock=clock,
                      message_period=message_period, scan_rate=scan_rate, allow_drop=allow_drop)
    k = c.scan_keep
    return CarmenLog(
        str(path), c.scan_times, r[k], p[k, :3], p[k, 3:6], c.odom_times, o[c.odom_keep],
        params, dict(skipped), int(len(k) - k.sum()), c.info,
    )


def write_carmen(path: str | os.PathLike, *, timestamps: np.ndarray, ranges: np.ndarray, laser_poses: np.ndarray,
                 odom_poses: np.ndarray | None = None, compress: bool = False, host: str = "topoeval") -> Path:
    """Write FLASER lines (and a PARAM with the maximum range) as a CARMEN log; gzip with `compress`.

    ranges: (N, B) metres, non-finite values are written as `max_range` (the largest finite one).
    """
    t = np.asarray(timestamps, dtype=np.float64).reshape(-1)
    r = np.asarray(ranges, dtype=np.float64).reshape(len(t), -1)
    lp = np.asarray(laser_poses, dtype=np.float64).reshape(len(t), 3)
    op = lp if odom_poses is None else np.asarray(odom_poses, dtype=np.float64).reshape(len(t), 3)
    finite = r[np.isfinite(r)]
    rmax = float(finite.max()) if finite.size else 1.0
    r = np.where(np.isfinite(r), r, rmax)
    lines = ["# message formats defined: PARAM FLASER", f"PARAM robot_front_laser_max {rmax:g} {host} 0"]
    for i in range(len(t)):
        vals = " ".join(f"{v:.4f}" for v in r[i])
        pose = " ".join(f"{v:.6f}" for v in (*lp[i], *op[i]))
        lines.append(f"FLASER {r.shape[1]} {vals} {pose} {t[i]:.6f} {host} {t[i]:.6f}")
    data = ("\n".join(lines) + "\n").encode("utf-8")
    if compress:
        data = gzip.compress(data, mtime=0)
    atomic_write_bytes(path, data)
    return Path(path)


def _cut(log: CarmenLog, max_length_m: float) -> CarmenLog:
    """The scans of `log` up to `max_length_m` metres of laser path (at least one), and the ODOM
    lines up to the last of them."""
    if not max_length_m > 0:
        raise InputError(f"{log.path}: max length must be positive, got {max_length_m}")
    seg = np.linalg.norm(np.diff(log.laser_poses[:, :2], axis=0), axis=1)
    n = max(1, int(np.searchsorted(np.concatenate([[0.0], np.cumsum(seg)]), max_length_m, side="right")))
    m = int(np.searchsorted(log.odom_timestamps, log.timestamps[n - 1], side="right"))
    return dataclasses.replace(log, timestamps=log.timestamps[:n], ranges=log.ranges[:n], laser_poses=log.laser_poses[:n],
                               odom_poses=log.odom_poses[:n], odom_timestamps=log.odom_timestamps[:m], odom=log.odom[:m])


def carmen_episode(
    path: str | os.PathLike,
    out: str | os.PathLike,
    *,
    noise: str | NoiseModel = "paper",
    noise_options: dict[str, Any] | None = None,
    seed: int = 0,
    odometry: str = "log",
    map_resolution: float = 0.05,
    max_range: float | None = None,
    fov_deg: float | None = None,
    laser_height: float = 0.3,
    no_return_free: float = 0.0,
    occupied_ratio: float = 0.25,
    min_free_radius: float = ROBOT_RADIUS,
    chunk_size: int = 64,
    progress: Progress | None = None,
    clock: str = "auto",
    message_period: float = MESSAGE_PERIOD,
    scan_rate: float | None = None,
    allow_drop: bool = False,
    max_length_m: float | None = None,
) -> Path:
    """Turn a CARMEN log into an episode at `out`; returns the path.

    Ground truth: the FLASER laser poses. Odometry: the motion of `odometry` ("log": the FLASER
    odometry fields, "odom": the ODOM lines interpolated at scan times, "gt": the ground truth)
    with `noise` added (seeded), chained from the ground-truth start. Points: the returns in the
    laser frame at `laser_height` above the floor (logs carry no height). The ground-truth map
    is ray-cast from the scans at the ground-truth poses (see `gridmap`); its free cells are those a
    disk of `min_free_radius` metres of free cells covers (default: the robot's radius; 0: every
    cell a beam passed through). clock, message_period,
    scan_rate, allow_drop: how the scans get their times (`read_carmen`); meta "clock" says how.
    max_length_m: keep only the scans up to this much ground-truth path (None: all).
    """
    min_free_radius = check_free_radius(min_free_radius, str(path))
    log = read_carmen(path, clock=clock, message_period=message_period, scan_rate=scan_rate, allow_drop=allow_drop)
    noise_name, model = resolve_noise(noise, noise_options)
    rmax = float(max_range) if max_range is not None else log.max_range()  # of the whole log, cut or not
    if max_length_m is not None:
        log = _cut(log, max_length_m)
    fov = math.radians(fov_deg) if fov_deg is not None else log.fov()
    if not (rmax > 0 and 0 < fov <= 2 * math.pi):
        raise InputError(f"{path}: need max_range > 0 and 0 < fov <= 360 degrees")
    angles = scan_angles(log.beams, fov)
    t = log.timestamps
    gt7 = planar_to_pose7(log.laser_poses, 0.0)
    if odometry == "log":
        reference = log.odom_poses
    elif odometry == "gt":
        reference = log.laser_poses
    elif odometry == "odom":
        if len(log.odom_timestamps) < 2:
            raise InputError(f"{path}: odometry='odom' needs ODOM lines with timestamps, found {len(log.odom_timestamps)}")
        traj = Trajectory.from_planar(log.odom_timestamps, log.odom, source=f"{path} (ODOM lines)")
        pos, quat = traj.poses_at(t, tolerance=1.0)
        reference = Trajectory(t, pos, quat).planar()
    else:
        raise TopoevalError(f"odometry must be log, odom or gt, got {odometry!r}")
    odom7 = odometry_poses(t, gt7, reference, model, seed)

    r = log.ranges.astype(np.float64)
    valid = (r > 0) & (r < rmax)
    scans = np.where(valid, r, np.inf).astype(np.float32)
    c, s = np.cos(angles), np.sin(angles)

    def readings():
        for i in range(len(t)):
            v = valid[i]
            pts = np.column_stack([r[i, v] * c[v], r[i, v] * s[v], np.full(int(v.sum()), laser_height)])
            yield pts, scans[i]

    def gt_map():
        return map_from_scans(log.laser_poses, scans, angles, resolution=map_resolution,
                              no_return_free=no_return_free, occupied_ratio=occupied_ratio,
                              min_free_radius=min_free_radius, source=str(path))

    meta = {
        "source": "carmen",
        "log": {"path": str(path), "name": Path(path).name, "params": log.params, "skipped": log.skipped,
                "dropped_scans": log.dropped, "odom_lines": len(log.odom_timestamps)},
        "sensor": {"name": "carmen-flaser", "kind": "lidar2d", "rays": log.beams, "max_range": rmax,
                   "height": laser_height, "scan": scan_spec(angles, 0.0, rmax)},
        "noise": {"name": noise_name, **model.describe()},
        "clock": log.clock,
        "odometry": odometry,
        "seed": int(seed),
        "trajectory": {"source": "FLASER laser poses", **trajectory_stats(t, gt7)},
        "map": {"resolution": map_resolution, "from": "scans at ground-truth poses",
                "occupied_ratio": occupied_ratio, "no_return_free": no_return_free,
                "min_free_radius": min_free_radius},
    }
    return write_episode(out, timestamps=t, gt7=gt7, odom7=odom7, readings=readings(), meta=meta,
                         scan_spec=meta["sensor"]["scan"], gt_map=gt_map, chunk_size=chunk_size, progress=progress)
