"""The episode file: what a robot sensed along one run, step by step, plus the ground truth.

An episode is a zip container (suffix `.episode` by convention) of NumPy `.npy` members, each
deflate-compressed, and one JSON header:

    episode.json                 header: format, version, frame count, chunk table, map and scan
                                 description, metadata (scene, sensor, noise, seed, versions, ...)
    trajectory/timestamps.npy    (N,) float64 seconds
    trajectory/gt_poses.npy      (N, 7) float64 ground-truth poses (x, y, z, qx, qy, qz, qw)
    trajectory/odom_poses.npy    (N, 7) float64 odometry poses, same layout
    map/grid.npy                 (H, W) uint8 ground-truth occupancy grid (resolution, origin in header)
    chunks/000000/counts.npy     (n,) int32 points per frame of the chunk
    chunks/000000/points.npy     (3, sum counts) the chunk's points (robot frame, metres), one row
                                 per axis; encoding "delta": int16/int32 differences of consecutive
                                 points in multiples of the chunk's quantum (1 mm by default),
                                 encoding "plain": float32 coordinates
    chunks/000000/scan.npy       (n, B) float32 ranges (only for scanning sensors)

Frames are written and read a chunk at a time, so neither side holds a long episode in memory
(only the poses, 15 doubles per frame). The file appears at its path only when complete.
"""

from __future__ import annotations

import io
import json
import math
import os
import zipfile
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from .._io import temp_file
from ..errors import FormatError, InputError, TopoevalError
from ..maps import OccupancyMap
from ..trajectory import Trajectory
from .poses import planar_to_pose7, pose7_to_planar, pose7_to_trajectory

FORMAT = "topoeval-episode"
VERSION = 1
HEADER = "episode.json"
_DATE = (1980, 1, 1, 0, 0, 0)  # fixed member dates keep equal episodes byte-identical


@dataclass(frozen=True, eq=False)
class Frame:
    """One step of an episode.

    index: position in the episode; timestamp: seconds.
    gt_pose, odom_pose: (7,) float64 (x, y, z, qx, qy, qz, qw), metres, body to world.
    points: (K, 3) float32 metres in the robot frame (x forward, y left, z up from the floor).
    scan: (B,) float32 ranges in metres (inf for no return), or None.
    """

    index: int
    timestamp: float
    gt_pose: np.ndarray
    odom_pose: np.ndarray
    points: np.ndarray
    scan: np.ndarray | None = None

    @property
    def gt_xy_yaw(self) -> np.ndarray:
        """(3,) ground-truth planar pose (x, y, yaw)."""
        return pose7_to_planar(self.gt_pose)[0]

    @property
    def odom_xy_yaw(self) -> np.ndarray:
        """(3,) odometry planar pose (x, y, yaw)."""
        return pose7_to_planar(self.odom_pose)[0]


def _npy_bytes(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.ascontiguousarray(a), allow_pickle=False)
    return buf.getvalue()


def _as_pose7(pose: Any, what: str) -> np.ndarray:
    p = np.asarray(pose, dtype=np.float64).reshape(-1)
    if p.shape == (3,):
        p = planar_to_pose7(p)[0]
    if p.shape != (7,) or not np.all(np.isfinite(p)):
        raise InputError(f"{what} must be 7 finite numbers (x, y, z, qx, qy, qz, qw) or (x, y, yaw), got {pose!r}")
    norm = float(np.linalg.norm(p[3:]))
    if norm < 1e-9:
        raise InputError(f"{what} has a zero quaternion")
    p[3:] /= norm
    return p


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for pkg in ("topoeval", "numpy", "trimesh", "embreex", "rosbags"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            pass
    return out


def _jsonable(value: Any) -> Any:
    """Metadata made JSON-safe: arrays become lists, numpy scalars numbers, other objects strings."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if value is None or isinstance(value, (str, int, float, bool)):
        return value
    return str(value)


class EpisodeWriter:
    """Writes an episode frame by frame; use as a context manager (an exception discards the file).

    meta: free-form JSON-able metadata (scene, sensor, noise, seed, ...); package versions are added.
    gt_map: the ground-truth map (may also be given later with `set_map`, before closing).
    scan_spec: for scanning sensors, the scan description (beams, angle_min, angle_increment, ...).
    chunk_size: frames per chunk. point_precision: quantum in metres for stored points (None keeps
    float32). compresslevel: deflate level 0-9.
    """

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        meta: dict[str, Any] | None = None,
        gt_map: OccupancyMap | None = None,
        scan_spec: dict[str, Any] | None = None,
        chunk_size: int = 64,
        point_precision: float | None = 0.001,
        compresslevel: int = 4,
    ) -> None:
        if chunk_size < 1:
            raise TopoevalError(f"chunk_size must be at least 1, got {chunk_size}")
        if point_precision is not None and not (math.isfinite(point_precision) and point_precision > 0):
            raise TopoevalError(f"point_precision must be positive or None, got {point_precision}")
        self.path = Path(path)
        self.meta = dict(meta or {})
        self.meta.setdefault("versions", _versions())
        self.gt_map = gt_map
        self.scan_spec = dict(scan_spec) if scan_spec else None
        self.chunk_size = int(chunk_size)
        self.point_precision = point_precision
        self.compresslevel = int(compresslevel)
        self._times: list[float] = []
        self._gt: list[np.ndarray] = []
        self._odom: list[np.ndarray] = []
        self._buf_points: list[np.ndarray] = []
        self._buf_scans: list[np.ndarray] = []
        self._chunks: list[dict[str, Any]] = []
        self._n_points = 0
        try:
            self._tmp = temp_file(self.path)
        except OSError as err:
            raise TopoevalError(f"{self.path}: cannot write episode: {err.strerror}") from None
        self._zip: zipfile.ZipFile | None = zipfile.ZipFile(self._tmp, "w", allowZip64=True)

    # --- writing -----------------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self._times)

    def add(self, timestamp: float, gt_pose: Any, odom_pose: Any, points: np.ndarray,
            scan: np.ndarray | None = None) -> None:
        """Append one frame (shapes as in `Frame`; a pose may also be planar (x, y, yaw) with z = 0)."""
        if self._zip is None:
            raise TopoevalError(f"{self.path}: episode writer is closed")
        t = float(timestamp)
        if not math.isfinite(t):
            raise InputError(f"frame {len(self)}: timestamp must be finite, got {timestamp!r}")
        if self._times and t <= self._times[-1]:
            raise InputError(f"frame {len(self)}: timestamps must increase strictly ({t} after {self._times[-1]})")
        pts = np.asarray(points, dtype=np.float32)
        if pts.size == 0:
            pts = pts.reshape(0, 3)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise InputError(f"frame {len(self)}: points must have shape (K, 3), got {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise InputError(f"frame {len(self)}: points must be finite")
        if (scan is None) != (self.scan_spec is None):
            raise InputError(f"frame {len(self)}: a scan is needed exactly when the writer has a scan_spec")
        if scan is not None:
            scan = np.asarray(scan, dtype=np.float32).reshape(-1)
            if len(scan) != int(self.scan_spec["beams"]):  # type: ignore[index]
                raise InputError(f"frame {len(self)}: scan has {len(scan)} beams, expected {self.scan_spec['beams']}")  # type: ignore[index]
        gt = _as_pose7(gt_pose, f"frame {len(self)}: gt_pose")
        odom = _as_pose7(odom_pose, f"frame {len(self)}: odom_pose")
        # all checked: only now does the frame change the writer's state
        self._times.append(t)
        self._gt.append(gt)
        self._odom.append(odom)
        self._buf_points.append(pts)
        if scan is not None:
            self._buf_scans.append(scan)
        if len(self._buf_points) >= self.chunk_size:
            self._flush()

    def set_map(self, gt_map: OccupancyMap) -> None:
        self.gt_map = gt_map

    def _write(self, name: str, data: bytes) -> None:
        info = zipfile.ZipInfo(name, date_time=_DATE)
        info.compress_type = zipfile.ZIP_DEFLATED
        info.external_attr = 0o644 << 16
        assert self._zip is not None
        try:
            self._zip.writestr(info, data, compresslevel=self.compresslevel)
        except OSError as err:  # a full disk: nothing half-written stays behind
            self.abort()
            raise TopoevalError(f"{self.path}: cannot write episode: {err.strerror or err}") from None

    def _flush(self) -> None:
        if not self._buf_points:
            return
        i = len(self._chunks)
        start = len(self._times) - len(self._buf_points)
        counts = np.array([len(p) for p in self._buf_points], dtype=np.int32)
        pts = np.concatenate(self._buf_points) if counts.sum() else np.zeros((0, 3), np.float32)
        entry: dict[str, Any] = {"start": start, "count": len(counts), "points": int(counts.sum())}
        # column-major (3, M): x, y, z runs; quantised points are delta-coded along the point
        # order, since neighbouring rays hit nearby surfaces (about 5x smaller after deflate)
        stored: np.ndarray = np.ascontiguousarray(pts.T)
        entry["encoding"] = "plain"
        if self.point_precision is not None:
            q = np.round(pts.T.astype(np.float64) / self.point_precision).astype(np.int64)
            delta = np.diff(q, axis=1, prepend=0)
            peak = int(np.abs(delta).max()) if delta.size else 0
            if peak <= np.iinfo(np.int32).max:
                stored = delta.astype(np.int16 if peak <= np.iinfo(np.int16).max else np.int32)
                entry["encoding"] = "delta"
                entry["quantum"] = self.point_precision
        entry["dtype"] = str(stored.dtype)
        prefix = f"chunks/{i:06d}/"
        self._write(prefix + "counts.npy", _npy_bytes(counts))
        self._write(prefix + "points.npy", _npy_bytes(stored))
        if self._buf_scans:
            self._write(prefix + "scan.npy", _npy_bytes(np.stack(self._buf_scans)))
        self._chunks.append(entry)
        self._n_points += int(counts.sum())
        self._buf_points, self._buf_scans = [], []

    def close(self) -> Path:
        """Finish the file and move it into place; returns its path."""
        if self._zip is None:
            return self.path
        try:
            self._flush()
            n = len(self._times)
            self._write("trajectory/timestamps.npy", _npy_bytes(np.array(self._times, dtype=np.float64)))
            self._write("trajectory/gt_poses.npy", _npy_bytes(np.array(self._gt, dtype=np.float64).reshape(n, 7)))
            self._write("trajectory/odom_poses.npy", _npy_bytes(np.array(self._odom, dtype=np.float64).reshape(n, 7)))
            map_info = None
            if self.gt_map is not None:
                self._write("map/grid.npy", _npy_bytes(self.gt_map.grid))
                map_info = {"resolution": self.gt_map.resolution, "origin": list(self.gt_map.origin),
                            "shape": list(self.gt_map.shape)}
            header = {
                "format": FORMAT, "version": VERSION, "frames": n, "points": self._n_points,
                "chunk_size": self.chunk_size, "chunks": self._chunks, "map": map_info,
                "scan": self.scan_spec, "meta": _jsonable(self.meta),
            }
            self._write(HEADER, json.dumps(header, indent=1, sort_keys=True).encode("utf-8"))
            self._zip.close()
            self._zip = None
            os.replace(self._tmp, self.path)
        except OSError as err:
            self.abort()
            raise TopoevalError(f"{self.path}: cannot write episode: {err.strerror or err}") from None
        except BaseException:
            self.abort()
            raise
        return self.path

    def abort(self) -> None:
        """Discard everything written; no file appears at the path."""
        if self._zip is not None:
            try:
                self._zip.close()
            except (OSError, ValueError):
                pass
            self._zip = None
        self._tmp.unlink(missing_ok=True)

    def __enter__(self) -> EpisodeWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    def __del__(self) -> None:
        if getattr(self, "_zip", None) is not None:
            self.abort()


# --- reading ----------------------------------------------------------------------------------
_READ_ERRORS = (KeyError, zipfile.BadZipFile, zlib.error, ValueError, EOFError, OSError)


class Episode:
    """A read-only episode file. Frames stream chunk by chunk; poses and the map load on demand."""

    def __init__(self, path: Path, header: dict[str, Any]) -> None:
        self.path = path
        self.header = header
        self.meta: dict[str, Any] = header.get("meta", {})

    def __len__(self) -> int:
        return int(self.header["frames"])

    def __repr__(self) -> str:
        return f"Episode({str(self.path)!r}, frames={len(self)})"

    @property
    def scan_spec(self) -> dict[str, Any] | None:
        """Scan description (beams, angle_min, angle_increment, range_min, range_max) or None."""
        return self.header.get("scan")

    def scan_angles(self) -> np.ndarray | None:
        """(B,) beam angles in radians of the frames' scans, or None without scans."""
        s = self.scan_spec
        if not s:
            return None
        return s["angle_min"] + np.arange(int(s["beams"])) * s["angle_increment"]

    def _read(self, zf: zipfile.ZipFile, name: str, shape: tuple[int, ...], dtypes: tuple[str, ...]) -> np.ndarray:
        """Member `name`, which must hold an array of `shape` and one of `dtypes`; its .npy header is
        checked against them, and its size against the header, before any data is read."""
        try:
            info = zf.getinfo(name)
            with zf.open(info) as fh:
                version = np.lib.format.read_magic(fh)
                if version == (1, 0):
                    got_shape, fortran, dtype = np.lib.format.read_array_header_1_0(fh)
                elif version == (2, 0):
                    got_shape, fortran, dtype = np.lib.format.read_array_header_2_0(fh)
                else:
                    raise ValueError(f".npy version {version}")
                if tuple(got_shape) != tuple(shape) or dtype.str.lstrip("<>|=") not in dtypes or fortran:
                    raise FormatError(f"{self.path}: damaged episode, {name} holds a {dtype} array of shape "
                                      f"{tuple(got_shape)}, the header declares {tuple(shape)}")
                nbytes = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
                if info.file_size - fh.tell() != nbytes:
                    raise FormatError(f"{self.path}: damaged episode, {name} has {info.file_size - fh.tell()} bytes "
                                      f"of data for {nbytes} declared")
                data = fh.read(nbytes)
            if len(data) != nbytes:
                raise EOFError("truncated member")
            return np.frombuffer(data, dtype=dtype).reshape(shape)
        except FormatError:
            raise
        except _READ_ERRORS as err:
            raise FormatError(f"{self.path}: damaged episode, cannot read {name} ({err})") from None

    def _open(self) -> zipfile.ZipFile:
        try:
            return zipfile.ZipFile(self.path)
        except (zipfile.BadZipFile, OSError) as err:
            raise FormatError(f"{self.path}: cannot open episode ({err})") from None

    def _read_one(self, name: str, shape: tuple[int, ...], dtypes: tuple[str, ...] = ("f8",)) -> np.ndarray:
        with self._open() as zf:
            return self._read(zf, name, shape, dtypes)

    @cached_property
    def timestamps(self) -> np.ndarray:
        """(N,) seconds."""
        return self._read_one("trajectory/timestamps.npy", (len(self),))

    @cached_property
    def gt_poses(self) -> np.ndarray:
        """(N, 7) ground-truth poses (x, y, z, qx, qy, qz, qw)."""
        return self._read_one("trajectory/gt_poses.npy", (len(self), 7))

    @cached_property
    def odom_poses(self) -> np.ndarray:
        """(N, 7) odometry poses (x, y, z, qx, qy, qz, qw)."""
        return self._read_one("trajectory/odom_poses.npy", (len(self), 7))

    def gt_trajectory(self) -> Trajectory:
        return pose7_to_trajectory(self.timestamps, self.gt_poses, source=f"{self.path} (ground truth)")

    def odom_trajectory(self) -> Trajectory:
        return pose7_to_trajectory(self.timestamps, self.odom_poses, source=f"{self.path} (odometry)")

    @cached_property
    def gt_map(self) -> OccupancyMap:
        """The ground-truth occupancy map."""
        info = self.header.get("map")
        if not info:
            raise TopoevalError(f"{self.path}: episode has no ground-truth map")
        grid = self._read_one("map/grid.npy", tuple(info["shape"]), ("u1",))
        try:
            return OccupancyMap(grid, info["resolution"], tuple(info["origin"]), source=str(self.path))
        except (TopoevalError, KeyError, TypeError) as err:
            raise FormatError(f"{self.path}: bad ground-truth map ({err})") from None

    def frames(self, start: int = 0, stop: int | None = None) -> Iterator[Frame]:
        """Frames start..stop-1, read one chunk at a time."""
        n = len(self)
        stop = n if stop is None else min(int(stop), n)
        start = max(int(start), 0)
        if start >= stop:
            return
        times, gt, odom = self.timestamps, self.gt_poses, self.odom_poses
        if not (len(times) == len(gt) == len(odom) == n):
            raise FormatError(f"{self.path}: damaged episode, trajectory arrays do not have {n} rows")
        with self._open() as zf:
            for ci, chunk in enumerate(self.header["chunks"]):
                c0, cn = int(chunk["start"]), int(chunk["count"])
                if c0 + cn <= start or c0 >= stop:
                    continue
                prefix = f"chunks/{ci:06d}/"
                counts = self._read(zf, prefix + "counts.npy", (cn,), ("i4",)).astype(np.int64)
                if np.any(counts < 0) or counts.sum() != int(chunk["points"]):
                    raise FormatError(f"{self.path}: damaged episode, chunk {ci} has inconsistent sizes")
                raw = self._read(zf, prefix + "points.npy", (3, int(chunk["points"])), (_DTYPES[chunk["dtype"]],))
                if chunk.get("encoding") == "delta":
                    pts = np.ascontiguousarray((np.cumsum(raw, axis=1, dtype=np.int64) * float(chunk["quantum"])).T, dtype=np.float32)
                else:
                    pts = np.ascontiguousarray(raw.T, dtype=np.float32)
                pts.setflags(write=False)
                scans = (self._read(zf, prefix + "scan.npy", (cn, int(self.scan_spec["beams"])), ("f4",))
                         if self.scan_spec else None)
                offsets = np.concatenate([[0], np.cumsum(counts)])
                for j in range(max(start - c0, 0), min(stop - c0, cn)):
                    i = c0 + j
                    yield Frame(
                        index=i, timestamp=float(times[i]), gt_pose=gt[i], odom_pose=odom[i],
                        points=pts[offsets[j]:offsets[j + 1]], scan=None if scans is None else scans[j],
                    )

    def __iter__(self) -> Iterator[Frame]:
        return self.frames()


def open_episode(path: str | os.PathLike) -> Episode:
    """Open an episode file (reads only its header)."""
    path = Path(path)
    if not path.exists():
        raise TopoevalError(f"{path}: episode file not found")
    if path.is_dir():
        raise TopoevalError(f"{path}: is a directory, expected an episode file")
    if not zipfile.is_zipfile(path):
        raise FormatError(f"{path}: not a topoeval episode (not a zip container)")
    try:
        with zipfile.ZipFile(path) as zf:
            size = zf.getinfo(HEADER).file_size
            if size > MAX_HEADER_BYTES:
                raise FormatError(f"{path}: episode header declares {size:,} bytes (at most {MAX_HEADER_BYTES:,})")
            raw = zf.read(HEADER)
    except KeyError:
        raise FormatError(f"{path}: not a topoeval episode (no {HEADER})") from None
    except _READ_ERRORS as err:
        raise FormatError(f"{path}: damaged episode ({err})") from None
    try:
        header = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as err:
        raise FormatError(f"{path}: malformed episode header ({' '.join(str(err).split())[:200]})") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise FormatError(f"{path}: not a topoeval episode (header format is {header.get('format') if isinstance(header, dict) else None!r})")
    version = header.get("version")
    if not isinstance(version, int) or version > VERSION:
        raise FormatError(f"{path}: episode format version {version!r} is newer than this topoeval reads ({VERSION})")
    problem = _header_problem(header)
    if problem:
        raise FormatError(f"{path}: damaged episode header: {problem}")
    return Episode(path, header)


# --- the header's schema: every size a reader allocates comes from here, so each is bounded ------
MAX_HEADER_BYTES = 64 * 2**20
MAX_FRAMES = 10_000_000
MAX_CHUNK_POINTS = 100_000_000  # 1.2 GB of int32 coordinates
MAX_BEAMS = 100_000
_DTYPES = {"int16": "i2", "int32": "i4", "float32": "f4"}


def _is_int(v: Any, low: int, high: int) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and low <= v <= high


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _header_problem(h: dict[str, Any]) -> str | None:
    """What is wrong with an episode header, or None: types, ranges and the chunk table's coverage."""
    from ..maps import MAX_MAP_CELLS

    if not _is_int(h.get("frames"), 0, MAX_FRAMES):
        return f"'frames' must be an integer in 0..{MAX_FRAMES}, got {h.get('frames')!r}"
    chunks = h.get("chunks")
    if not isinstance(chunks, list):
        return f"'chunks' must be a list, got {type(chunks).__name__}"
    at = 0
    for i, c in enumerate(chunks):
        if not isinstance(c, dict):
            return f"chunk {i} is not a mapping"
        if c.get("start") != at or not _is_int(c.get("count"), 1, MAX_FRAMES):
            return f"chunk {i} must start at frame {at} and hold at least one frame"
        at += c["count"]
        if not _is_int(c.get("points"), 0, MAX_CHUNK_POINTS):
            return f"chunk {i}: 'points' must be an integer in 0..{MAX_CHUNK_POINTS}, got {c.get('points')!r}"
        if c.get("dtype") not in _DTYPES or c.get("encoding") not in ("delta", "plain"):
            return f"chunk {i}: unknown encoding {c.get('encoding')!r} / dtype {c.get('dtype')!r}"
        if c["encoding"] == "delta" and not (_is_num(c.get("quantum")) and c["quantum"] > 0):
            return f"chunk {i}: 'quantum' must be a positive number, got {c.get('quantum')!r}"
    if at != h["frames"]:
        return f"the chunks hold {at} frames, 'frames' says {h['frames']}"
    m = h.get("map")
    if m is not None:
        if not isinstance(m, dict):
            return "'map' must be a mapping or null"
        shape = m.get("shape")
        if not (isinstance(shape, list) and len(shape) == 2 and all(_is_int(v, 1, MAX_MAP_CELLS) for v in shape)
                and shape[0] * shape[1] <= MAX_MAP_CELLS):
            return f"map 'shape' must be [rows, columns] with at most {MAX_MAP_CELLS:,} cells, got {shape!r}"
        if not (_is_num(m.get("resolution")) and m["resolution"] > 0):
            return f"map 'resolution' must be a positive number, got {m.get('resolution')!r}"
        origin = m.get("origin")
        if not (isinstance(origin, list) and len(origin) in (2, 3) and all(_is_num(v) for v in origin)):
            return f"map 'origin' must be [x, y, yaw], got {origin!r}"
    scan = h.get("scan")
    if scan is not None:
        if not isinstance(scan, dict) or not _is_int(scan.get("beams"), 1, MAX_BEAMS):
            return f"scan 'beams' must be an integer in 1..{MAX_BEAMS}"
        if not all(_is_num(scan.get(k)) for k in ("angle_min", "angle_increment")):
            return "scan 'angle_min' and 'angle_increment' must be numbers"
    if not isinstance(h.get("meta", {}), dict):
        return "'meta' must be a mapping"
    return None
