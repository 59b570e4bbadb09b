"""Ground-truth occupancy maps from a Matterport3D ``.house`` file (house_segmentations).

The file's region records give the free floor: each region (``R region_index level_index 0 0 label
px py pz xlo ylo zlo xhi yhi zhi height ...``) has floor surfaces (``S surface_index region_index 0
label px py pz nx ny nz ...``) whose vertices (``V vertex_index surface_index label px py pz ...``)
are its floor polygon, counter-clockwise. Cells whose centre lies in a floor polygon of the chosen
level (``L`` records) are free; every other cell, walls and outside alike, is occupied. The file is
read line by line; only these records are kept.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import FormatError, TopoevalError
from ..graphio.readers import read_head
from ..maps import FREE, OCCUPIED, OccupancyMap
from .levels import MAX_CELLS, Level, check_grid_size, pick_level

# fields before the numbers we read, per record type
_MIN_FIELDS = {"L": 13, "R": 16, "S": 17, "V": 10}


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


def _level_polygons(house: House) -> dict[int, list[np.ndarray]]:
    out: dict[int, list[np.ndarray]] = {}
    for s, pts in house.polygons.items():
        if len(pts) >= 3:
            out.setdefault(house.regions[house.surfaces[s]], []).append(np.array(pts, float))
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


def rasterize_polygons(polygons: list[np.ndarray], *, resolution: float, margin: float, max_cells: int = MAX_CELLS,
                       source: str = "") -> OccupancyMap:
    """Free inside any of the (K, 2) polygons (by cell centre), occupied elsewhere; the grid spans
    their bounding box plus `margin` metres."""
    from matplotlib.path import Path as Polygon

    pts = np.concatenate(polygons)
    x0 = math.floor((pts[:, 0].min() - margin) / resolution) * resolution
    y0 = math.floor((pts[:, 1].min() - margin) / resolution) * resolution
    w = int(math.ceil((pts[:, 0].max() + margin - x0) / resolution))
    h = int(math.ceil((pts[:, 1].max() + margin - y0) / resolution))
    check_grid_size(w, h, resolution, max_cells, source)
    grid = np.full((h, w), OCCUPIED, np.uint8)
    for poly in polygons:
        c0 = max(0, int((poly[:, 0].min() - x0) / resolution))
        c1 = min(w, int(math.ceil((poly[:, 0].max() - x0) / resolution)))
        r0 = max(0, int((poly[:, 1].min() - y0) / resolution))
        r1 = min(h, int(math.ceil((poly[:, 1].max() - y0) / resolution)))
        if c1 <= c0 or r1 <= r0:
            continue
        cc, rr = np.meshgrid(np.arange(c0, c1), np.arange(r0, r1))
        centres = np.column_stack([x0 + (cc.ravel() + 0.5) * resolution, y0 + (rr.ravel() + 0.5) * resolution])
        inside = Polygon(poly).contains_points(centres).reshape(rr.shape)
        grid[r0:r1, c0:c1][inside] = FREE
    return OccupancyMap(grid, resolution, (x0, y0, 0.0), source=source)


def load_house_map(path: str | os.PathLike, *, level: int | None = None, resolution: float = 0.05,
                   margin: float = 0.5, max_cells: int = MAX_CELLS) -> OccupancyMap:
    """The occupancy map of one level of a .house file (its own level number; `None` for a
    single-level house). The grid spans the level's floor polygons plus `margin` metres of wall."""
    path = Path(path)
    if not (resolution > 0 and margin >= 0):
        raise TopoevalError("need resolution > 0 and margin >= 0")
    house = read_house(path)
    polys = _level_polygons(house)
    chosen = pick_level(_levels(house), level, str(path))
    if not polys.get(chosen.index):
        raise FormatError(f"{path}: level {chosen.index} has no floor polygon")
    return rasterize_polygons(polys[chosen.index], resolution=resolution, margin=margin, max_cells=max_cells,
                              source=str(path))
