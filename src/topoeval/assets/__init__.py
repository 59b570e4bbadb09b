"""Ground-truth occupancy maps from scene assets a user holds: meshes and Matterport3D .house files.

`load_scene_map` tells the kind of asset from the file's content (a .glb / .ply / .obj mesh is
sliced at robot height, a .house file's floor polygons are rasterised) and returns the
`OccupancyMap` of one level; `scene_levels` lists the levels to choose from.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from ..errors import FormatError
from ..graphio.readers import read_head
from ..maps import OccupancyMap
from .house import house_levels, is_house, load_house_map
from .levels import Level, pick_level
from .mesh import load_mesh_map, mesh_levels, mesh_type

KINDS = ("mesh", "house")


def scene_kind(path: str | os.PathLike) -> str | None:
    """'mesh' or 'house' judged from the file's content; None when it is neither."""
    head = read_head(path, 4096, "scene asset")
    if is_house(head):
        return "house"
    return "mesh" if mesh_type(head, Path(path).stat().st_size) is not None else None


def _kind(path: Path) -> str:
    kind = scene_kind(path)
    if kind is None:
        raise FormatError(f"{path}: not a scene asset (a .glb / .ply / .obj / .stl mesh or a Matterport3D .house file)")
    return kind


def load_scene_map(path: str | os.PathLike, *, level: int | None = None, resolution: float = 0.05,
                   **options: Any) -> OccupancyMap:
    """The ground-truth map of one level of a scene asset; options go to `load_mesh_map` or `load_house_map`."""
    path = Path(path)
    load = load_house_map if _kind(path) == "house" else load_mesh_map
    return load(path, level=level, resolution=resolution, **options)


def scene_levels(path: str | os.PathLike, **options: Any) -> tuple[Level, ...]:
    """The levels of a scene asset, lowest first."""
    path = Path(path)
    return house_levels(path) if _kind(path) == "house" else mesh_levels(path, **options)


__all__ = ["KINDS", "Level", "scene_kind", "load_scene_map", "scene_levels", "load_mesh_map", "mesh_levels",
           "load_house_map", "house_levels", "pick_level"]
