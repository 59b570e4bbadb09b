"""Levels (storeys) of a scene and the choice of one."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from ..errors import InputError

# the largest map a scene asset may give (10^8 cells: 500 x 500 m at 0.05 m); more is a stray vertex
MAX_CELLS = 10**8


@dataclass(frozen=True)
class Level:
    """One storey: index (0 = lowest, or the file's own level number), floor height z (metres),
    and the floor area found at that height (square metres)."""

    index: int
    floor_z: float
    area: float


def pick_level(levels: Sequence[Level], level: int | None, source: str) -> Level:
    """The level numbered `level`; `None` is allowed only when the scene has a single level."""
    listing = ", ".join(f"{lv.index} (floor z={lv.floor_z:.2f} m, {lv.area:.0f} m^2)" for lv in levels)
    if not levels:
        raise InputError(f"{source}: no floor found (no upward-facing surface large enough)")
    if level is None:
        if len(levels) > 1:
            raise InputError(f"{source}: {len(levels)} levels, choose one: {listing}")
        return levels[0]
    for lv in levels:
        if lv.index == level:
            return lv
    raise InputError(f"{source}: no level {level}; levels: {listing}")


def check_grid_size(width: int, height: int, resolution: float, max_cells: int, source: str) -> None:
    """Refuse a grid of more than `max_cells` cells before allocating it."""
    if width * height > max_cells:
        raise InputError(f"{source}: the level spans {width * resolution:.0f} x {height * resolution:.0f} m "
                         f"({width} x {height} cells), more than {max_cells} cells; a stray vertex far away? "
                         f"(raise max_cells or coarsen the resolution)")
