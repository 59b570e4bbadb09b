"""Scenes from outside: mesh files a user has (Habitat/Matterport3D .glb, .ply, .obj) and 2D maps.

glTF (.glb/.gltf) is y-up by its specification; topoeval is z-up, so glTF meshes are turned on
reading and writing. PLY and OBJ are taken as z-up (Matterport3D's own meshes are); pass `up` to override.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from .._io import atomic_write_bytes
from ..errors import FormatError, InputError, TopoevalError
from ..maps import FREE, OCCUPIED, OccupancyMap
from .geometry import boxes_arrays, require_trimesh
from .scene import Scene
from .slicing import DEFAULT_FLOOR_TOLERANCE, estimate_floor_z, mesh_arrays

MESH_SUFFIXES = (".glb", ".gltf", ".ply", ".obj", ".stl", ".off")
_Y_UP_TO_Z_UP = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])  # (x, y, z)_yup -> (x, -z, y)


def _default_up(path: Path) -> str:
    return "y" if path.suffix.lower() in (".glb", ".gltf") else "z"


def _floor_area(v: np.ndarray, f: np.ndarray, floor_z: float) -> float:
    tri = v[f]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    a2 = np.linalg.norm(n, axis=1)
    z = tri[:, :, 2].mean(axis=1)
    floor = (n[:, 2] > 0.95 * np.maximum(a2, 1e-300)) & (np.abs(z - floor_z) <= DEFAULT_FLOOR_TOLERANCE)
    return float(n[floor, 2].sum() / 2)


def load_mesh_scene(
    path: str | os.PathLike, *, name: str | None = None, up: str | None = None, floor_z: float | None = None
) -> Scene:
    """A Scene from a mesh file (.glb, .gltf, .ply, .obj, ...), read with trimesh.

    up: "z" or "y", the file's up axis (default: "y" for glTF, "z" otherwise).
    floor_z: the floor's height after turning z-up; estimated when None (`estimate_floor_z`).
    The scene has no rooms: a trajectory through it covers its free space instead.
    """
    trimesh = require_trimesh()
    path = Path(path)
    if not path.exists():
        raise TopoevalError(f"{path}: mesh file not found")
    if path.is_dir():
        raise TopoevalError(f"{path}: is a directory, expected a mesh file")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise FormatError(f"{path}: unsupported mesh format {path.suffix!r} (use {', '.join(MESH_SUFFIXES)})")
    up = up or _default_up(path)
    if up not in ("y", "z"):
        raise InputError(f"up must be 'y' or 'z', got {up!r}")
    try:
        mesh = trimesh.load(str(path), force="mesh", process=False)
    except Exception as err:  # trimesh raises many types for a malformed file; all mean the same here
        raise FormatError(f"{path}: not a readable mesh ({type(err).__name__}: {err})") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise FormatError(f"{path}: no triangles in the mesh file")
    if up == "y":
        mesh = mesh.copy()
        mesh.vertices = mesh.vertices @ _Y_UP_TO_Z_UP.T
    try:
        v, f = mesh_arrays(mesh)
        fz = estimate_floor_z((v, f)) if floor_z is None else float(floor_z)
    except InputError as err:
        raise FormatError(f"{path}: {err}") from None
    meta = {
        "kind": "mesh", "source": str(path), "up": up, "n_faces": int(len(f)),
        "area_m2": round(_floor_area(v, f, fz), 2), "n_rooms": 0,
    }
    return Scene(name or path.stem, mesh, fz, (), meta)


def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Horizontal runs of True cells: (rows, first col, one past last col)."""
    h, w = mask.shape
    pad = np.zeros((h, w + 2), dtype=np.int8)
    pad[:, 1:-1] = mask
    d = np.diff(pad, axis=1)
    rs, cs = np.nonzero(d == 1)
    re, ce = np.nonzero(d == -1)
    return rs, cs, ce  # starts and ends pair up in row-major order


def map_to_scene(occupancy_map: OccupancyMap, *, wall_height: float = 2.5, name: str | None = None) -> Scene:
    """A Scene from a 2D map: a floor slab under every known cell, occupied cells extruded to `wall_height` m.

    Unknown cells get no floor, so slicing the scene gives the map back (same cells, same origin).
    """
    trimesh = require_trimesh()
    if not wall_height > 0:
        raise InputError(f"wall_height must be positive, got {wall_height}")
    m = occupancy_map
    g = m.grid
    res = m.resolution
    parts_lo, parts_hi = [], []
    for mask, z0, z1 in ((g != 2, -0.05, 0.0), (g == OCCUPIED, 0.0, float(wall_height))):
        rs, c0, c1 = _runs(mask)
        if len(rs) == 0:
            continue
        parts_lo.append(np.column_stack([c0 * res, rs * res, np.full(len(rs), z0)]))
        parts_hi.append(np.column_stack([c1 * res, (rs + 1) * res, np.full(len(rs), z1)]))
    if not parts_lo:
        raise InputError("map has no free or occupied cells to build a scene from")
    v, f = boxes_arrays(np.vstack(parts_lo), np.vstack(parts_hi))
    x0, y0, yaw = m.origin
    c, s = math.cos(yaw), math.sin(yaw)
    v = np.column_stack([x0 + c * v[:, 0] - s * v[:, 1], y0 + s * v[:, 0] + c * v[:, 1], v[:, 2]])
    colors = np.where((v[:, 2] > 0)[:, None], [[232, 230, 224, 255]], [[181, 152, 118, 255]]).astype(np.uint8)
    mesh = trimesh.Trimesh(vertices=v, faces=f, vertex_colors=colors, process=False)
    meta = {
        "kind": "map", "source": m.source, "resolution": res, "n_rooms": 0,
        "area_m2": round(float(np.count_nonzero(g == FREE)) * res * res, 2),
    }
    if yaw == 0.0:
        xmin, xmax, ymin, ymax = m.extent()
        meta["extent"] = (xmin, ymin, xmax, ymax)
        meta["map_resolution"] = res
    return Scene(name or (Path(m.source).stem if m.source else "map"), mesh, 0.0, (), meta)


def export_scene(scene: Scene, path: str | os.PathLike) -> Path:
    """Write the scene's mesh to .glb (turned y-up, as glTF requires), .ply or .obj. Returns the path."""
    require_trimesh()
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".glb", ".ply", ".obj"):
        raise InputError(f"{path}: export as .glb, .ply or .obj, not {suffix or 'no suffix'!r}")
    mesh = scene.mesh.copy()
    if suffix == ".glb":
        mesh.vertices = mesh.vertices @ _Y_UP_TO_Z_UP  # inverse of the rotation applied on reading
    data = mesh.export(file_type=suffix[1:])
    atomic_write_bytes(path, data if isinstance(data, bytes) else data.encode("utf-8"))
    return path
