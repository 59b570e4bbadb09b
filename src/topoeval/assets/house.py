"""Ground-truth occupancy maps from a Matterport3D ``.house`` file (house_segmentations).

The file's region records give the free floor: each region (``R region_index level_index 0 0 label
px py pz xlo ylo zlo xhi yhi zhi height ...``) has floor surfaces (``S surface_index region_index 0
label px py pz nx ny nz ...``) whose vertices (``V vertex_index surface_index label px py pz ...``)
are its floor polygon, counter-clockwise. Cells whose centre lies in a floor polygon of the chosen
level (``L`` records) are free; every other cell, walls and outside alike, is occupied. The file is
read line by line; only these records are kept.

Adjacent rooms' polygons do not touch at doorways (gaps of a few cm to about 0.2 m), so the rooms of
a level are joined into one floor: a gap between two different rooms is closed where it is at most
`join_width` (0.25 m) wide, unless it runs along them for more than `max_opening` (2.0 m) — that is
a thin wall, not a doorway (`join_rooms` tries narrow gaps first, so a doorway narrower than its
wall opens while the wall stays). Gaps wider than `join_width` stay walls. A level that still has several
separate free regions gets a `HouseWarning` naming them; `free_regions` labels them.
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import FormatError, TopoevalError
from ..graphio.readers import read_head
from ..maps import FREE, OCCUPIED, OccupancyMap
from .levels import MAX_CELLS, Level, check_grid_size, pick_level
from .regions import MIN_REGION_AREA, free_regions

# fields before the numbers we read, per record type
_MIN_FIELDS = {"L": 13, "R": 16, "S": 17, "V": 10}
JOIN_WIDTH = 0.25  # metres: the widest gap between two rooms' polygons that is a doorway
MAX_OPENING = 2.0  # metres: a narrow gap running longer than this along two rooms is a wall


class HouseWarning(UserWarning):
    """A .house level whose floor is not one connected free region."""


def is_house(head: bytes) -> bool:
    """Whether a file's first bytes look like a Matterport3D .house file."""
    text = head.lstrip()
    return text.startswith(b"ASCII 1.1") or text.startswith(b"H ")


@dataclass(frozen=True)
class House:
    """The level, region and floor-polygon records of a .house file (filled while parsing)."""

    levels: dict[int, float] = field(default_factory=dict)  # level index -> bottom z of its box
    regions: dict[int, int] = field(default_factory=dict)  # region index -> level index
    region_floor: dict[int, float] = field(default_factory=dict)  # region index -> bottom z of its box
    surfaces: dict[int, int] = field(default_factory=dict)  # surface index -> region index
    polygons: dict[int, list[tuple[float, float]]] = field(default_factory=dict)  # surface -> (x, y) vertices


def read_house(path: str | os.PathLike) -> House:
    """Parse the L, R, S and V records of a .house file (other records are skipped)."""
    path = Path(path)
    if not is_house(read_head(path, 64, "house file")):
        raise FormatError(f"{path}: not a Matterport3D .house file (expected 'ASCII 1.1' or an 'H' record first)")
    house = House()
    try:
        fh = open(path, encoding="ascii", errors="strict")
    except OSError as err:
        raise TopoevalError(f"{path}: cannot read house file: {err.strerror}") from None
    with fh:
        try:
            for lineno, line in enumerate(fh, 1):
                parts = line.split()
                if not parts or parts[0] not in _MIN_FIELDS:
                    continue
                if len(parts) < _MIN_FIELDS[parts[0]]:
                    raise FormatError(f"{path}:{lineno}: a {parts[0]} record needs at least "
                                      f"{_MIN_FIELDS[parts[0]]} fields, got {len(parts)}")
                try:
                    _record(house, parts)
                except ValueError:
                    raise FormatError(f"{path}:{lineno}: not a number in {parts[0]} record {line.strip()[:80]!r}") from None
        except UnicodeDecodeError:
            raise FormatError(f"{path}: not an ASCII .house file") from None
    for s, r in house.surfaces.items():
        if r not in house.regions:
            raise FormatError(f"{path}: surface {s} belongs to region {r}, which the file does not define")
    for s in house.polygons:
        if s not in house.surfaces:
            raise FormatError(f"{path}: vertices of surface {s}, which the file does not define")
    for r, lv in house.regions.items():
        if lv not in house.levels and lv >= 0:
            raise FormatError(f"{path}: region {r} is on level {lv}, which the file does not define")
    return house


def _number(text: str) -> float:
    v = float(text)
    if not math.isfinite(v):
        raise ValueError(text)
    return v


def _record(house: House, p: list[str]) -> None:
    kind = p[0]
    if kind == "L":
        house.levels[int(p[1])] = _number(p[9])  # zlo of the level's box
    elif kind == "R":
        house.regions[int(p[1])] = int(p[2])
        house.region_floor[int(p[1])] = _number(p[11])  # zlo
    elif kind == "S":
        house.surfaces[int(p[1])] = int(p[2])
    else:
        house.polygons.setdefault(int(p[2]), []).append((_number(p[4]), _number(p[5])))


def _level_polygons(house: House, *, with_region: bool = False) -> dict[int, list]:
    """level -> its floor polygons ((K, 2) arrays, or (region, array) pairs `with_region`)."""
    out: dict[int, list] = {}
    for s, pts in house.polygons.items():
        if len(pts) >= 3:
            region = house.surfaces[s]
            poly = np.array(pts, float)
            out.setdefault(house.regions[region], []).append((region, poly) if with_region else poly)
    return out


def _polygon_area(p: np.ndarray) -> float:
    x, y = p[:, 0], p[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def house_levels(path: str | os.PathLike) -> tuple[Level, ...]:
    """The levels of a .house file: its own level numbers, floor height (lowest region floor), floor area."""
    return _levels(read_house(path))


def _levels(house: House) -> tuple[Level, ...]:
    polys = _level_polygons(house)
    levels = []
    for lv, zlo in sorted(house.levels.items()):
        floors = [house.region_floor[r] for r, v in house.regions.items() if v == lv]
        levels.append(Level(lv, min(floors) if floors else zlo, sum(_polygon_area(p) for p in polys.get(lv, ()))))
    return tuple(levels)


def _labels(polygons: list[tuple[int, np.ndarray]], x0: float, y0: float, w: int, h: int,
            resolution: float) -> np.ndarray:
    """(h, w) int32: 1 + the index (in `polygons`' order of regions) of the room whose polygon holds
    each cell centre, 0 outside every polygon."""
    from matplotlib.path import Path as Polygon

    ids = {r: k + 1 for k, r in enumerate(dict.fromkeys(r for r, _ in polygons))}
    labels = np.zeros((h, w), np.int32)
    for region, poly in polygons:
        c0 = max(0, int((poly[:, 0].min() - x0) / resolution))
        c1 = min(w, int(math.ceil((poly[:, 0].max() - x0) / resolution)))
        r0 = max(0, int((poly[:, 1].min() - y0) / resolution))
        r1 = min(h, int(math.ceil((poly[:, 1].max() - y0) / resolution)))
        if c1 <= c0 or r1 <= r0:
            continue
        cc, rr = np.meshgrid(np.arange(c0, c1), np.arange(r0, r1))
        centres = np.column_stack([x0 + (cc.ravel() + 0.5) * resolution, y0 + (rr.ravel() + 0.5) * resolution])
        inside = Polygon(poly).contains_points(centres).reshape(rr.shape)
        labels[r0:r1, c0:c1][inside] = ids[region]
    return labels


def join_rooms(labels: np.ndarray, resolution: float, *, join_width: float = JOIN_WIDTH,
               max_opening: float = MAX_OPENING) -> np.ndarray:
    """Free mask of the rooms in `labels` (see `_labels`) with the doorway gaps between them closed.

    A cell outside every room lies in a gap of width (d1 + d2 - 1) cells, d1 and d2 its distances
    (cell centre to cell centre) to the two nearest rooms. For each width w from one cell up to
    `join_width` m, the cells in gaps at most w wide between the same two rooms are split into
    connected pieces, and a piece no longer than `max_opening` m (the longer side of its bounding
    box) is opened. A doorway narrower than the wall it is in opens at a smaller w than the wall,
    which, as long as the two rooms' shared side, stays.
    """
    from scipy import ndimage

    free = labels > 0
    rooms = int(labels.max())
    if join_width <= 0 or rooms < 2:
        return free
    reach = join_width / resolution + 1.0
    d1 = np.full(labels.shape, np.inf)
    d2 = np.full(labels.shape, np.inf)
    r1 = np.zeros(labels.shape, np.int64)
    r2 = np.zeros(labels.shape, np.int64)
    for k in range(1, rooms + 1):
        d = ndimage.distance_transform_edt(labels != k)
        d[d > reach] = np.inf
        nearer = d < d1
        second = ~nearer & (d < d2)
        d2 = np.where(nearer, d1, np.where(second, d, d2))
        r2 = np.where(nearer, r1, np.where(second, k, r2))
        d1 = np.where(nearer, d, d1)
        r1 = np.where(nearer, k, r1)
    width = np.where(free, np.inf, d1 + d2 - 1.0)
    pair = np.minimum(r1, r2) * (rooms + 1) + np.maximum(r1, r2)
    out = free.copy()
    eight = np.ones((3, 3), bool)
    for step in range(1, int(math.floor(join_width / resolution + 1e-9)) + 1):
        gap = width <= step + 1e-9
        for p in np.unique(pair[gap]):
            pieces, _ = ndimage.label(gap & (pair == p), structure=eight)
            for k, box in enumerate(ndimage.find_objects(pieces), 1):
                if max(b.stop - b.start for b in box) * resolution <= max_opening + 1e-9:
                    out[box] |= pieces[box] == k
    return out


def rasterize_polygons(polygons: list, *, resolution: float, margin: float, max_cells: int = MAX_CELLS,
                       source: str = "", join_width: float = 0.0, max_opening: float = MAX_OPENING) -> OccupancyMap:
    """Free inside any of the polygons (by cell centre), occupied elsewhere; the grid spans their
    bounding box plus `margin` metres. Polygons: (K, 2) arrays, or (room, array) pairs whose doorway
    gaps are closed up to `join_width` m (`join_rooms`)."""
    pairs = [p if isinstance(p, tuple) else (k, p) for k, p in enumerate(polygons)]
    pts = np.concatenate([p for _, p in pairs])
    x0 = math.floor((pts[:, 0].min() - margin) / resolution) * resolution
    y0 = math.floor((pts[:, 1].min() - margin) / resolution) * resolution
    w = int(math.ceil((pts[:, 0].max() + margin - x0) / resolution))
    h = int(math.ceil((pts[:, 1].max() + margin - y0) / resolution))
    check_grid_size(w, h, resolution, max_cells, source)
    free = join_rooms(_labels(pairs, x0, y0, w, h, resolution), resolution, join_width=join_width,
                      max_opening=max_opening)
    grid = np.where(free, FREE, OCCUPIED).astype(np.uint8)
    return OccupancyMap(grid, resolution, (x0, y0, 0.0), source=source)


def load_house_map(path: str | os.PathLike, *, level: int | None = None, resolution: float = 0.05,
                   margin: float = 0.5, join_width: float = JOIN_WIDTH, max_opening: float = MAX_OPENING,
                   max_cells: int = MAX_CELLS) -> OccupancyMap:
    """The occupancy map of one level of a .house file (its own level number; `None` for a
    single-level house). The grid spans the level's floor polygons plus `margin` metres of wall;
    rooms are joined across gaps up to `join_width` m (see the module docstring), and a level left
    in several free regions gets a `HouseWarning`."""
    path = Path(path)
    if not (resolution > 0 and margin >= 0 and join_width >= 0 and max_opening >= 0):
        raise TopoevalError("need resolution > 0 and margin, join_width, max_opening >= 0")
    house = read_house(path)
    polys = _level_polygons(house, with_region=True)
    chosen = pick_level(_levels(house), level, str(path))
    if not polys.get(chosen.index):
        raise FormatError(f"{path}: level {chosen.index} has no floor polygon")
    occ = rasterize_polygons(polys[chosen.index], resolution=resolution, margin=margin, max_cells=max_cells,
                             source=str(path), join_width=join_width, max_opening=max_opening)
    _, areas = free_regions(occ)
    if len(areas) > 1:
        listing = ", ".join(f"{a:.1f}" for a in areas[:6]) + (", ..." if len(areas) > 6 else "")
        warnings.warn(f"{path}: level {chosen.index} has {len(areas)} separate free regions ({listing} m^2): gaps "
                      f"between rooms wider than {join_width:g} m stay walls (raise join_width, or convert the "
                      f"scene's mesh instead)", HouseWarning, stacklevel=2)
    return occ
