"""Occupancy maps: a 2D grid of free / occupied / unknown cells with its resolution and origin.

Conventions (ROS map_server): ``grid[row, col]`` with row 0 at the bottom, i.e. cell (row, col)
covers ``[col, col + 1) x [row, row + 1)`` in cell units of the map frame; the map frame's origin is
the world pose ``origin = (x, y, yaw)`` of the lower-left corner of cell (0, 0). Everything outside
this module speaks metres in the world frame; `OccupancyMap` converts.
"""

from __future__ import annotations

import io
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
import yaml

from ._io import atomic_write_bytes, atomic_write_text, read_bytes, read_text
from .errors import FormatError, TopoevalError

FREE = np.uint8(0)
OCCUPIED = np.uint8(1)
UNKNOWN = np.uint8(2)

UnknownAs = Literal["unknown", "occupied", "free"]
MapMode = Literal["trinary", "scale", "raw"]


@dataclass(frozen=True, eq=False)
class OccupancyMap:
    """A 2D occupancy grid.

    grid: (H, W) uint8 of FREE (0), OCCUPIED (1), UNKNOWN (2); row 0 is the bottom row.
    resolution: metres per cell.
    origin: world pose (x, y, yaw) of the lower-left corner of cell (0, 0), metres and radians.
    """

    grid: np.ndarray
    resolution: float
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    source: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        grid = np.ascontiguousarray(self.grid, dtype=np.uint8)
        if grid.ndim != 2 or grid.size == 0:
            raise TopoevalError(f"map grid must be a non-empty 2D array, got shape {grid.shape}")
        if np.any(grid > 2):
            raise TopoevalError("map grid values must be FREE (0), OCCUPIED (1) or UNKNOWN (2)")
        if not (math.isfinite(self.resolution) and self.resolution > 0):
            raise TopoevalError(f"map resolution must be a positive number, got {self.resolution}")
        origin = tuple(float(v) for v in self.origin)
        if len(origin) == 2:
            origin = (*origin, 0.0)
        if len(origin) != 3 or not all(math.isfinite(v) for v in origin):
            raise TopoevalError(f"map origin must be (x, y, yaw), got {self.origin}")
        grid.setflags(write=False)
        object.__setattr__(self, "grid", grid)
        object.__setattr__(self, "resolution", float(self.resolution))
        object.__setattr__(self, "origin", origin)

    # --- shape -------------------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        return self.grid.shape  # type: ignore[return-value]

    @property
    def height(self) -> int:
        return self.grid.shape[0]

    @property
    def width(self) -> int:
        return self.grid.shape[1]

    @property
    def cell_area(self) -> float:
        return self.resolution**2

    def extent(self) -> tuple[float, float, float, float]:
        """World-frame bounding box (xmin, xmax, ymin, ymax) of the grid (exact for yaw = 0)."""
        corners = self.cell_to_world_continuous(
            np.array([[0, 0], [self.width, 0], [0, self.height], [self.width, self.height]], float)
        )
        return (corners[:, 0].min(), corners[:, 0].max(), corners[:, 1].min(), corners[:, 1].max())

    # --- masks -------------------------------------------------------------------------------
    def free_mask(self) -> np.ndarray:
        return self.grid == FREE

    def occupied_mask(self) -> np.ndarray:
        return self.grid == OCCUPIED

    def unknown_mask(self) -> np.ndarray:
        return self.grid == UNKNOWN

    def blocked_mask(self, unknown_as: Literal["occupied", "free"] = "occupied") -> np.ndarray:
        """Cells a path may not enter: occupied cells, and unknown ones unless `unknown_as='free'`."""
        if unknown_as == "free":
            return self.grid == OCCUPIED
        return self.grid != FREE

    # --- world <-> cell ----------------------------------------------------------------------
    def world_to_cell_continuous(self, xy: np.ndarray) -> np.ndarray:
        """(N, 2) world metres -> (N, 2) continuous cell coordinates (col, row) as floats."""
        xy = np.asarray(xy, dtype=float)[..., :2]
        x0, y0, yaw = self.origin
        d = xy - np.array([x0, y0])
        if yaw != 0.0:
            c, s = math.cos(yaw), math.sin(yaw)
            d = np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)
        return d / self.resolution

    def cell_to_world_continuous(self, uv: np.ndarray) -> np.ndarray:
        """(N, 2) continuous cell coordinates (col, row) -> (N, 2) world metres."""
        uv = np.asarray(uv, dtype=float) * self.resolution
        x0, y0, yaw = self.origin
        if yaw != 0.0:
            c, s = math.cos(yaw), math.sin(yaw)
            uv = np.stack([c * uv[..., 0] - s * uv[..., 1], s * uv[..., 0] + c * uv[..., 1]], axis=-1)
        return uv + np.array([x0, y0])

    def world_to_cell(self, xy: np.ndarray) -> np.ndarray:
        """(N, 2) world metres -> (N, 2) int (row, col) indices of the containing cells."""
        uv = np.floor(self.world_to_cell_continuous(xy)).astype(np.int64)
        return uv[..., ::-1]

    def cell_centers(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """World positions (N, 2) of the centres of cells (rows[i], cols[i])."""
        uv = np.stack([np.asarray(cols, float) + 0.5, np.asarray(rows, float) + 0.5], axis=-1)
        return self.cell_to_world_continuous(uv)

    def contains(self, xy: np.ndarray) -> np.ndarray:
        """Boolean (N,): which world points lie on the grid."""
        rc = self.world_to_cell(xy)
        return (rc[..., 0] >= 0) & (rc[..., 0] < self.height) & (rc[..., 1] >= 0) & (rc[..., 1] < self.width)

    def with_grid(self, grid: np.ndarray) -> "OccupancyMap":
        return OccupancyMap(grid, self.resolution, self.origin, self.source)


# --- reading ----------------------------------------------------------------------------------
#: the largest map read (cells): 8000 x 8000, a 400 m square building at 5 cm; larger images are
#: refused before they are decoded, so a header cannot make the reader allocate gigabytes
MAX_MAP_CELLS = 64_000_000


def _read_image(path: Path) -> np.ndarray:
    """Read a PGM/PNG/... image as (H, W) uint8 grey levels (top row first), alpha-blind.

    16-bit images are scaled by their type's range (65535), not by their own maximum, so that a
    map's grey levels mean the same whatever it contains.
    """
    from PIL import Image, UnidentifiedImageError

    data = read_bytes(path, "map image")
    try:
        with _no_pillow_limit(Image):
            img = Image.open(io.BytesIO(data))
        w, h = img.size
        if w * h > MAX_MAP_CELLS:
            raise FormatError(f"{path}: image of {w} x {h} pixels is larger than the {MAX_MAP_CELLS:,} cells "
                              "a map may have")
        img.load()
    except (UnidentifiedImageError, OSError, ValueError, EOFError, SyntaxError) as err:
        raise FormatError(f"{path}: not a readable image ({' '.join(str(err).split())})") from None
    if w == 0 or h == 0:
        raise FormatError(f"{path}: image has no pixels")
    if img.mode in ("I;16", "I;16B", "I;16L", "I"):
        arr = np.asarray(img, dtype=np.float64)
        if arr.size and (arr.min() < 0 or arr.max() > 65535):
            raise FormatError(f"{path}: grey levels outside 0..65535; a map image has 8 or 16 bits per pixel")
        return np.round(arr * (255.0 / 65535.0)).astype(np.uint8)
    if img.mode == "F":
        raise FormatError(f"{path}: floating-point image; a map image has 8 or 16 bits per pixel")
    if img.mode not in ("L", "P", "1"):
        # map_server averages the colour channels and ignores alpha
        rgb = np.asarray(img.convert("RGB"), dtype=np.float64)
        return np.round(rgb.mean(axis=2)).astype(np.uint8)
    return np.asarray(img.convert("L"), dtype=np.uint8)


class _no_pillow_limit:
    """Pillow's own decompression-bomb check raises past 179 M pixels; the size check above, with
    a clearer message and a lower limit, replaces it while an image is opened."""

    def __init__(self, image_module) -> None:
        self.image = image_module

    def __enter__(self) -> None:
        self.saved = self.image.MAX_IMAGE_PIXELS
        self.image.MAX_IMAGE_PIXELS = None

    def __exit__(self, *exc) -> None:
        self.image.MAX_IMAGE_PIXELS = self.saved


def grid_from_image(
    pixels: np.ndarray,
    *,
    negate: bool = False,
    occupied_thresh: float = 0.65,
    free_thresh: float = 0.196,
    mode: MapMode = "trinary",
    unknown_as: UnknownAs = "unknown",
) -> np.ndarray:
    """map_server's pixel rule: grey levels (top row first) -> FREE/OCCUPIED/UNKNOWN grid (row 0 bottom).

    trinary / scale: occupancy p = (255 - v) / 255 (v / 255 if negate); p > occupied_thresh is
    occupied, p < free_thresh free, the rest unknown ("scale" keeps them as intermediate values in
    ROS; here they are the grey cells that `unknown_as` decides). raw: v in 0..100 is the
    occupancy percent (>= occupied_thresh*100 occupied, <= free_thresh*100 free), other values unknown.
    """
    v = np.asarray(pixels, dtype=np.float64)
    if mode == "raw":
        pct = v
        known = v <= 100
        occ = known & (pct >= occupied_thresh * 100.0)
        free = known & (pct <= free_thresh * 100.0)
    elif mode in ("trinary", "scale"):
        p = v / 255.0 if negate else (255.0 - v) / 255.0
        occ = p > occupied_thresh
        free = p < free_thresh
    else:
        raise TopoevalError(f"unknown map mode {mode!r} (trinary, scale or raw)")
    grid = np.full(v.shape, UNKNOWN, dtype=np.uint8)
    grid[free] = FREE
    grid[occ] = OCCUPIED
    if unknown_as == "occupied":
        grid[grid == UNKNOWN] = OCCUPIED
    elif unknown_as == "free":
        grid[grid == UNKNOWN] = FREE
    elif unknown_as != "unknown":
        raise TopoevalError(f"unknown_as must be unknown, occupied or free, got {unknown_as!r}")
    return np.flipud(grid).copy()


def load_map(
    path: str | os.PathLike,
    *,
    resolution: float | None = None,
    origin: tuple[float, float, float] | None = None,
    unknown_as: UnknownAs = "unknown",
    free_thresh: float | None = None,
    occupied_thresh: float | None = None,
    negate: bool | None = None,
    mode: MapMode | None = None,
) -> OccupancyMap:
    """Load a ROS map_server YAML (with its PGM/PNG image) or a plain image.

    A plain image needs `resolution` (and optionally `origin`); for a YAML the keyword arguments,
    when given, override the file's values. `unknown_as` says how cells that are neither free nor
    occupied count (keep as unknown, or count as occupied / free).
    """
    path = Path(path)
    if not path.exists():
        raise TopoevalError(f"{path}: map file not found")
    data = read_bytes(path, "map file")
    is_image = data[:2] in (b"P2", b"P5") or data[:8] == b"\x89PNG\r\n\x1a\n" or data[:3] == b"\xff\xd8\xff"
    if is_image:
        if resolution is None:
            raise TopoevalError(f"{path}: a plain image map needs a resolution (--resolution)")
        meta: dict = {"image": path.name, "resolution": resolution, "origin": list(origin or (0.0, 0.0, 0.0))}
        image_path = path
    else:
        try:
            meta = yaml.safe_load(read_text(path, "map YAML"))
        except yaml.YAMLError as err:
            raise FormatError(f"{path}: malformed YAML ({str(err).splitlines()[0]})") from None
        if not isinstance(meta, dict):
            raise FormatError(f"{path}: not a map_server YAML (expected a mapping with image, resolution, origin)")
        for key in ("image", "resolution"):
            if key not in meta:
                raise FormatError(f"{path}: map YAML lacks '{key}'")
        if resolution is not None:
            meta["resolution"] = resolution
        if origin is not None:
            meta["origin"] = list(origin)
        image_path = Path(str(meta["image"]))
        if not image_path.is_absolute():
            image_path = path.parent / image_path
        if not image_path.exists():
            raise TopoevalError(f"{path}: map image {meta['image']!r} not found (looked at {image_path})")
    try:
        res = float(meta["resolution"])
        org = [float(v) for v in meta.get("origin", [0.0, 0.0, 0.0])]
        occ_t = float(meta.get("occupied_thresh", 0.65) if occupied_thresh is None else occupied_thresh)
        free_t = float(meta.get("free_thresh", 0.196) if free_thresh is None else free_thresh)
        neg = bool(int(meta.get("negate", 0))) if negate is None else negate
        mode_v = str(meta.get("mode", "trinary") if mode is None else mode)
    except (TypeError, ValueError, OverflowError) as err:
        raise FormatError(f"{path}: bad value in map YAML ({err})") from None
    if not (res > 0 and math.isfinite(res)):
        raise FormatError(f"{path}: resolution must be positive, got {meta['resolution']}")
    if len(org) not in (2, 3) or not all(math.isfinite(v) and abs(v) <= 1e7 for v in org):
        raise FormatError(f"{path}: origin must be [x, y, yaw] of finite numbers (metres, radians), "
                          f"got {meta.get('origin')}")
    if not (res >= 1e-4 and res <= 1e3):
        raise FormatError(f"{path}: resolution {res} m per cell is outside 0.0001..1000")
    if not (0.0 <= free_t <= occ_t <= 1.0):
        raise FormatError(f"{path}: need 0 <= free_thresh <= occupied_thresh <= 1, got {free_t}, {occ_t}")
    if mode_v not in ("trinary", "scale", "raw"):
        raise FormatError(f"{path}: unknown mode {mode_v!r} (trinary, scale or raw)")
    pixels = _read_image(image_path)
    grid = grid_from_image(
        pixels, negate=neg, occupied_thresh=occ_t, free_thresh=free_t, mode=mode_v, unknown_as=unknown_as  # type: ignore[arg-type]
    )
    return OccupancyMap(grid, res, tuple(org), source=str(path))  # type: ignore[arg-type]


def save_map(m: OccupancyMap, path: str | os.PathLike) -> Path:
    """Save as map_server YAML + PGM (trinary: free 254, occupied 0, unknown 205). Returns the YAML path."""
    from PIL import Image

    path = Path(path)
    if path.suffix.lower() not in (".yaml", ".yml"):
        path = path.with_suffix(".yaml")
    image_path = path.with_suffix(".pgm")
    pixels = np.full(m.grid.shape, 205, dtype=np.uint8)
    pixels[m.grid == FREE] = 254
    pixels[m.grid == OCCUPIED] = 0
    buf = io.BytesIO()
    Image.fromarray(np.flipud(pixels)).save(buf, format="PPM")
    atomic_write_bytes(image_path, buf.getvalue())
    meta = {
        "image": image_path.name,
        "mode": "trinary",
        "resolution": m.resolution,
        "origin": list(m.origin),
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    atomic_write_text(path, yaml.safe_dump(meta, sort_keys=False))
    return path
