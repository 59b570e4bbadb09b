"""Range sensors simulated by ray casting, registered by name.

A sensor is a frozen dataclass of options that knows its rays in the robot frame (x forward, y left,
z up, origin on the floor below the robot centre) and how to turn ranges into a reading. `SensorRig`
binds one to a mesh and casts the rays of one or several robot poses in one call.

Readings: `points` (K, 3) float32 metres in the robot frame with z measured from the floor, and
for scanning sensors `scan` (B,) float32 ranges in metres (inf where nothing was hit in range).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from ..errors import TopoevalError
from .raycast import RayCaster
from .registry import Registry


@dataclass(frozen=True)
class Reading:
    """What a sensor returns at one pose.

    points: (K, 3) float32 metres, robot frame, z above the floor.
    scan: (B,) float32 metres per beam, inf for no return; None for sensors without a scan.
    """

    points: np.ndarray
    scan: np.ndarray | None = None


class Sensor(Protocol):
    height: float
    range_noise_std: float

    def rays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(N, 3) unit directions (robot frame), (N,) nearest and (N,) farthest valid range, metres."""
        ...

    def reading(self, ranges: np.ndarray, valid: np.ndarray) -> Reading: ...

    def describe(self) -> dict[str, Any]: ...


SENSORS: Registry[Sensor] = Registry("sensor")


def _check_positive(**values: float) -> None:
    for key, v in values.items():
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{key} must be a positive number, got {v!r}")


@SENSORS.register("panoramic", help="Four 90-degree depth cameras around the robot (the paper's RGB-D rig)")
@dataclass(frozen=True)
class PanoramicDepth:
    """A ring of pinhole depth cameras; the paper's rig is 4 cameras of 90 degrees at 640x360.

    The default 64x36 per camera keeps the paper's field of view (90 x 58.7 degrees) at a tenth of
    its resolution: 9216 rays per step. Depth is measured along each camera's optical axis and is
    valid in [min_depth, max_depth]; pixels outside give no point.
    """

    cameras: int = 4
    width: int = 64
    image_height: int = 36
    hfov_deg: float = 90.0
    min_depth: float = 0.2
    max_depth: float = 8.0
    height: float = 0.88
    range_noise_std: float = 0.0

    def __post_init__(self) -> None:
        _check_positive(cameras=self.cameras, width=self.width, image_height=self.image_height,
                        max_depth=self.max_depth, height=self.height)
        if not 0 < self.hfov_deg < 180:
            raise ValueError(f"hfov_deg must lie in (0, 180), got {self.hfov_deg}")
        if not 0 <= self.min_depth < self.max_depth:
            raise ValueError(f"need 0 <= min_depth < max_depth, got {self.min_depth}, {self.max_depth}")
        if self.range_noise_std < 0:
            raise ValueError("range_noise_std must be >= 0")

    @property
    def focal(self) -> float:
        return (self.width / 2) / math.tan(math.radians(self.hfov_deg) / 2)

    def rays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        f = self.focal
        u = (np.arange(self.width) + 0.5 - self.width / 2) / f  # right
        v = (np.arange(self.image_height) + 0.5 - self.image_height / 2) / f  # down
        vv, uu = np.meshgrid(v, u, indexing="ij")
        yaw = np.arange(self.cameras) * (2 * math.pi / self.cameras)
        c, s = np.cos(yaw)[:, None, None], np.sin(yaw)[:, None, None]
        # forward (c, s, 0), right (s, -c, 0), down (0, 0, -1)
        d = np.stack(
            [np.broadcast_to(c + uu * s, (self.cameras, *uu.shape)),
             np.broadcast_to(s - uu * c, (self.cameras, *uu.shape)),
             np.broadcast_to(-vv, (self.cameras, *uu.shape))],
            axis=-1,
        ).reshape(-1, 3)
        norm = np.linalg.norm(d, axis=1)
        # depth = range * cos(angle to the optical axis) = range / norm
        return d / norm[:, None], self.min_depth * norm, self.max_depth * norm

    def reading(self, ranges: np.ndarray, valid: np.ndarray) -> Reading:
        dirs = _cached_rays(self)[0]
        pts = dirs[valid] * ranges[valid, None]
        pts[:, 2] += self.height
        return Reading(pts.astype(np.float32))

    def describe(self) -> dict[str, Any]:
        vfov = 2 * math.degrees(math.atan((self.image_height / 2) / self.focal))
        return {"kind": "depth_cameras", "options": dataclasses.asdict(self), "rays": self.cameras * self.width * self.image_height,
                "vfov_deg": vfov, "max_range": self.max_depth, "height": self.height}


@SENSORS.register("lidar", help="A planar 2D lidar (360 beams over 360 degrees by default)")
@dataclass(frozen=True)
class Lidar2D:
    """A planar scanner at `height` above the floor.

    A full circle (fov_deg = 360) has beams at -180 + i * 360/beams degrees; a partial fan has
    `beams` angles spread evenly from -fov/2 to +fov/2, ends included (the CARMEN convention).
    """

    beams: int = 360
    fov_deg: float = 360.0
    min_range: float = 0.1
    max_range: float = 12.0
    height: float = 0.3
    range_noise_std: float = 0.0

    def __post_init__(self) -> None:
        _check_positive(beams=self.beams, fov_deg=self.fov_deg, max_range=self.max_range)
        if self.fov_deg > 360:
            raise ValueError(f"fov_deg must be at most 360, got {self.fov_deg}")
        if not 0 <= self.min_range < self.max_range:
            raise ValueError(f"need 0 <= min_range < max_range, got {self.min_range}, {self.max_range}")
        if self.height < 0 or self.range_noise_std < 0:
            raise ValueError("height and range_noise_std must be >= 0")

    def angles(self) -> np.ndarray:
        """(B,) beam angles in radians, counter-clockwise from the robot's x axis."""
        return scan_angles(self.beams, math.radians(self.fov_deg))

    def rays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a = self.angles()
        d = np.column_stack([np.cos(a), np.sin(a), np.zeros_like(a)])
        return d, np.full(len(a), self.min_range), np.full(len(a), self.max_range)

    def reading(self, ranges: np.ndarray, valid: np.ndarray) -> Reading:
        dirs = _cached_rays(self)[0]
        pts = dirs[valid] * ranges[valid, None]
        pts[:, 2] = self.height
        scan = np.where(valid, ranges, np.inf).astype(np.float32)
        return Reading(pts.astype(np.float32), scan)

    def describe(self) -> dict[str, Any]:
        a = self.angles()
        return {"kind": "lidar2d", "options": dataclasses.asdict(self), "rays": self.beams,
                "max_range": self.max_range, "height": self.height,
                "scan": scan_spec(a, self.min_range, self.max_range)}


def scan_angles(beams: int, fov: float) -> np.ndarray:
    """Beam angles (rad) of a scan of `beams` over `fov` radians, centred on the x axis."""
    if fov >= 2 * math.pi - 1e-9:
        return -math.pi + np.arange(beams) * (2 * math.pi / beams)
    if beams == 1:
        return np.zeros(1)
    return np.linspace(-fov / 2, fov / 2, beams)


def scan_spec(angles: np.ndarray, range_min: float, range_max: float) -> dict[str, float | int]:
    """The episode header's description of a scan (ROS LaserScan naming)."""
    inc = float(angles[1] - angles[0]) if len(angles) > 1 else 0.0
    return {"beams": int(len(angles)), "angle_min": float(angles[0]), "angle_increment": inc,
            "range_min": float(range_min), "range_max": float(range_max)}


_RAYS: dict[Any, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


def _cached_rays(sensor: Sensor) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    # sensors are frozen and hashable, so their rays are computed once
    rays = _RAYS.get(sensor)
    if rays is None:
        rays = _RAYS[sensor] = sensor.rays()
    return rays


def list_sensors() -> list[str]:
    return SENSORS.names()


def get_sensor(name: str, **options: Any) -> Sensor:
    """The registered sensor `name` with its options overridden by `options`."""
    return SENSORS.create(name, **options)


class SensorRig:
    """A sensor bound to a mesh: casts its rays from robot poses.

    floor_z: world height of the floor (the sensor sits `sensor.height` above it).
    rng: generator for range noise (only drawn from when `range_noise_std > 0`).
    """

    def __init__(self, sensor: Sensor, caster: RayCaster, *, floor_z: float = 0.0,
                 rng: np.random.Generator | None = None) -> None:
        self.sensor = sensor
        self.caster = caster
        self.floor_z = float(floor_z)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self._dirs, self._near, self._far = _cached_rays(sensor)

    @property
    def rays_per_step(self) -> int:
        return len(self._dirs)

    def observe(self, x: float, y: float, yaw: float) -> Reading:
        return self.observe_many(np.array([[x, y, yaw]], dtype=float))[0]

    def observe_many(self, poses: np.ndarray) -> list[Reading]:
        """Readings at (M, 3) planar poses (x, y, yaw), cast in one batch."""
        poses = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
        if not np.all(np.isfinite(poses)):
            raise TopoevalError("sensor poses must be finite")
        m, n = len(poses), len(self._dirs)
        c, s = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
        dx, dy = self._dirs[:, 0][None, :], self._dirs[:, 1][None, :]
        dirs = np.empty((m, n, 3))
        dirs[..., 0] = c * dx - s * dy
        dirs[..., 1] = s * dx + c * dy
        dirs[..., 2] = self._dirs[:, 2][None, :]
        origins = np.empty((m, n, 3))
        origins[..., 0] = poses[:, 0:1]
        origins[..., 1] = poses[:, 1:2]
        origins[..., 2] = self.floor_z + self.sensor.height
        far = np.tile(self._far, m)
        t = self.caster.cast(origins.reshape(-1, 3), dirs.reshape(-1, 3), far).reshape(m, n)
        valid = np.isfinite(t) & (t >= self._near[None, :])
        if self.sensor.range_noise_std > 0:
            noise = self.rng.normal(0.0, self.sensor.range_noise_std, size=t.shape)
            t = np.where(valid, np.maximum(t + noise, 0.0), t)
        return [self.sensor.reading(t[i], valid[i]) for i in range(m)]
