"""Ground-truth occupancy maps sliced from a scene mesh (.glb / .ply / .obj).

For one level with floor height f, a cell is
  occupied when any geometry lies in the band f + obstacle_above .. f + robot_height above it,
  free when a floor surface (facing up, within floor_tolerance of f) lies below it and the band is empty,
  unknown otherwise (holes in the scan, outside the building).
Levels are the heights with the most upward-facing area, at least `min_level_gap` apart (furniture
tops are within that gap of their floor and never outweigh it), that are storeys: sliced there, the
floor has at least `min_area` of free space under the obstacle band and at least half of that free
space's border is wall. A roof or the top of a ceiling slab has no walls above it and is no level.

Up axis: glTF (.glb) is y-up by its specification and is read so; PLY, OBJ and STL have no
convention and are read z-up unless `up` says otherwise ("x", "y" or "z").

Each level's triangles are clipped to its height windows and rasterised by the scenes' slicer
(`topoeval.scenes.slicing.slice_mesh`), so an external mesh is sliced exactly as a generated scene.
Needs trimesh (``pip install 'topoeval[mesh]'``).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Literal

import numpy as np

from ..errors import FormatError, TopoevalError
from ..graphio.readers import read_head
from ..maps import OccupancyMap
from .levels import MAX_CELLS, Level, check_grid_size, pick_level

Up = Literal["x", "y", "z"]
UP_AXES = ("x", "y", "z")
_INSTALL = "pip install 'topoeval[mesh]'"
_UP_FACING = 0.9  # normal z above this: a floor candidate (about 25 degrees of slope)
_BIN = 0.1  # metres, height bins of the floor histogram


def mesh_type(head: bytes, size: int | None = None) -> str | None:
    """'glb', 'ply', 'obj' or 'stl' judged from a file's first bytes (and its size in bytes, which
    tells a binary STL); None for anything else."""
    if head[:4] == b"glTF":
        return "glb"
    if head[:4] == b"ply\n" or head[:5] == b"ply\r\n":
        return "ply"
    if head[:6] == b"solid " and b"facet" in head:
        return "stl"
    if size is not None and len(head) >= 84 and size == 84 + 50 * int.from_bytes(head[80:84], "little") and size > 84:
        return "stl"
    if b"\0" not in head:
        lines = head.decode("ascii", errors="replace").splitlines()
        if any(line.startswith("v ") for line in lines) and all(
                not line.strip() or line.split()[0] in _OBJ_KEYWORDS or line.startswith("#") for line in lines[:-1]):
            return "obj"
    return None


_OBJ_KEYWORDS = {"v", "vt", "vn", "vp", "f", "l", "p", "o", "g", "s", "mtllib", "usemtl", "#"}


def default_up(kind: str) -> str:
    """The up axis a mesh type has by convention: y for glTF, z for the rest (they have none)."""
    return "y" if kind == "glb" else "z"


def load_triangles(path: str | os.PathLike, *, up: Up | None = None) -> np.ndarray:
    """(T, 3, 3) float triangles of a mesh file, metres, turned z up from the file's `up` axis
    (default: y for glTF, as its specification says; z for PLY, OBJ and STL). Every part of a
    multi-part scene is included, with its transform."""
    path = Path(path)
    head = read_head(path, 4096, "mesh")
    kind = mesh_type(head, path.stat().st_size)
    if kind is None:
        raise FormatError(f"{path}: not a .glb, .ply, .obj or .stl mesh")
    if up is None:
        up = default_up(kind)  # type: ignore[assignment]
    if up not in UP_AXES:
        raise TopoevalError(f"up must be x, y or z, got {up!r}")
    try:
        import trimesh
    except ImportError as err:
        raise TopoevalError(f"reading meshes needs trimesh installed ({_INSTALL})") from err
    try:
        mesh = trimesh.load_mesh(str(path), file_type=kind, process=False)
    except Exception as err:  # noqa: BLE001 - trimesh's parsers raise any type on damaged input (even UnboundLocalError)
        raise FormatError(f"{path}: unreadable {kind} mesh ({type(err).__name__}: {str(err)[:120]})") from None
    if not isinstance(mesh, trimesh.Trimesh):
        raise FormatError(f"{path}: the file holds no triangle mesh")
    faces = np.asarray(mesh.faces, np.int64).reshape(-1, 3)
    vertices = np.asarray(mesh.vertices, float).reshape(-1, 3)
    if len(faces) == 0 or faces.min() < 0 or faces.max() >= len(vertices):
        raise FormatError(f"{path}: the mesh has no (valid) triangles")
    tri = vertices[faces]
    # proper rotations taking the file's up axis to z
    if up == "y":
        tri = np.stack([tri[..., 0], -tri[..., 2], tri[..., 1]], axis=-1)
    elif up == "x":
        tri = np.stack([tri[..., 1], tri[..., 2], tri[..., 0]], axis=-1)
    if not np.all(np.isfinite(tri)):
        raise FormatError(f"{path}: the mesh has NaN or infinite vertices")
    return tri


def _normals_areas(tri: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(n, axis=1)
    return n / np.where(norm > 0, norm, 1.0)[:, None], 0.5 * norm


def find_levels(tri: np.ndarray, *, min_area: float = 2.0, min_level_gap: float = 2.0,
                min_fraction: float = 0.05, obstacle_above: float = 0.05, robot_height: float = 0.88,
                check_resolution: float = 0.1) -> tuple[Level, ...]:
    """Floor levels of (T, 3, 3) triangles, lowest first: the heights with the most upward-facing
    area (at least `min_area` m^2 and `min_fraction` of the largest), `min_level_gap` m apart,
    that are storeys (`is_storey`, sliced at `check_resolution`)."""
    normal, area = _normals_areas(tri)
    up = (normal[:, 2] > _UP_FACING) & (area > 0)
    if not np.any(up):
        return ()
    z = tri[up, :, 2].mean(axis=1)
    a = area[up]
    # a sparse histogram: one stray vertex far away must not make a dense one of its whole range
    keys, inverse = np.unique(np.floor(z / _BIN).astype(np.int64), return_inverse=True)
    hist = np.bincount(inverse, weights=a)

    def at(k: np.ndarray) -> np.ndarray:
        i = np.minimum(np.searchsorted(keys, k), len(keys) - 1)
        return np.where(keys[i] == k, hist[i], 0.0)

    def floor_height(c: float) -> tuple[float, float]:
        near = np.abs(z - c) <= 1.5 * _BIN
        order = np.argsort(z[near])
        cum = np.cumsum(a[near][order])
        return float(z[near][order][np.searchsorted(cum, cum[-1] / 2)]), float(cum[-1])  # area-weighted median

    # a floor spread over two bins counts as one: sum each bin with its neighbours
    smooth = hist + at(keys - 1) + at(keys + 1)
    chosen: list[tuple[float, float, float]] = []
    largest = 0.0
    for b in np.argsort(-smooth, kind="stable"):
        if smooth[b] < max(min_area, min_fraction * largest):
            break
        centre = (keys[b] + 0.5) * _BIN
        if any(abs(centre - c) < min_level_gap for c, _, _ in chosen):
            continue
        largest = max(largest, smooth[b])
        floor_z, found = floor_height(centre)
        if is_storey(tri, floor_z, min_area=min_area, obstacle_above=obstacle_above, robot_height=robot_height,
                     resolution=check_resolution):
            chosen.append((centre, floor_z, found))
    return tuple(Level(k, fz, ar) for k, (_, fz, ar) in enumerate(sorted(chosen)))


def is_storey(tri: np.ndarray, floor_z: float, *, min_area: float = 2.0, obstacle_above: float = 0.05,
              robot_height: float = 0.88, resolution: float = 0.1, wall_share: float = 0.5) -> bool:
    """Whether the floor at `floor_z` is a storey: sliced there, at least `min_area` m^2 is free and at
    least `wall_share` of the free space's border cells touch a wall (not unknown space)."""
    from scipy.ndimage import binary_dilation

    from ..maps import FREE, OCCUPIED

    try:
        m = slice_level(tri, floor_z, resolution=resolution, obstacle_above=obstacle_above, robot_height=robot_height)
    except TopoevalError:
        return False
    free = m.grid == FREE
    if free.sum() * resolution**2 < min_area:
        return False
    cross = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], dtype=bool)
    border = free & binary_dilation(~free, cross, border_value=1)
    walled = border & binary_dilation(m.grid == OCCUPIED, cross)
    return bool(walled.sum() >= wall_share * border.sum())


def _roll(t: np.ndarray, shift: np.ndarray) -> np.ndarray:
    idx = (np.arange(3)[None, :] + shift[:, None]) % 3
    return np.take_along_axis(t, idx[:, :, None], axis=1)


def _cut(p: np.ndarray, q: np.ndarray, z: float) -> np.ndarray:
    s = (z - p[:, 2]) / (q[:, 2] - p[:, 2])
    return p + s[:, None] * (q - p)


def _keep_above(tri: np.ndarray, lo: float) -> np.ndarray:
    """The parts of (T, 3, 3) triangles with z >= lo, as triangles (each gives 0, 1 or 2)."""
    inside = tri[:, :, 2] >= lo
    n = inside.sum(axis=1)
    one = _roll(tri[n == 1], np.argmax(inside[n == 1], axis=1))  # the vertex inside first
    two = _roll(tri[n == 2], np.argmin(inside[n == 2], axis=1) + 1)  # the vertex outside last
    a1, a2, b2 = one[:, 0], two[:, 0], two[:, 1]
    bc, ac = _cut(b2, two[:, 2], lo), _cut(a2, two[:, 2], lo)
    return np.concatenate([tri[n == 3], np.stack([a1, _cut(a1, one[:, 1], lo), _cut(a1, one[:, 2], lo)], axis=1),
                           np.stack([a2, b2, bc], axis=1), np.stack([a2, bc, ac], axis=1)])


def clip_to_slab(tri: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """The parts of (T, 3, 3) triangles between heights lo and hi, as triangles."""
    t = _keep_above(tri, lo) * np.array([1.0, 1.0, -1.0])
    return _keep_above(t, -hi) * np.array([1.0, 1.0, -1.0])


def slice_level(tri: np.ndarray, floor_z: float, *, resolution: float = 0.05, obstacle_above: float = 0.05,
                robot_height: float = 0.88, floor_tolerance: float = 0.3, max_cells: int = MAX_CELLS,
                source: str = "") -> OccupancyMap:
    """The occupancy map of the level whose floor is at `floor_z` (see the module docstring)."""
    if not (resolution > 0 and 0 <= obstacle_above < robot_height and floor_tolerance >= 0):
        raise TopoevalError("need resolution > 0 and 0 <= obstacle_above < robot_height, floor_tolerance >= 0")
    # only what lies between this level's floor and the top of its obstacle band is sliced: other
    # storeys are left out, and the slicer still sees the undersides that mark the inside of solids
    used = clip_to_slab(tri, floor_z - floor_tolerance, floor_z + robot_height)
    normal, area = _normals_areas(used)
    if not np.any((normal[:, 2] > _UP_FACING) & (area > 0) & (used[:, :, 2].mean(axis=1) <= floor_z + obstacle_above)):
        raise TopoevalError(f"{source}: no floor surface near z={floor_z:.2f} m")
    span = used[:, :, :2].reshape(-1, 2)
    w, h = (int(math.ceil((span[:, k].max() - span[:, k].min()) / resolution)) + 2 * math.ceil(0.1 / resolution) + 2
            for k in (0, 1))
    check_grid_size(w, h, resolution, max_cells, source)
    # the scenes' slicer, on this level's triangles only, over their extent with its padding and
    # snapping: a generated scene's exported mesh gives that scene's own map
    from ..scenes.slicing import slice_mesh

    v = used.reshape(-1, 3)
    return slice_mesh((v, np.arange(len(v)).reshape(-1, 3)), resolution=resolution, floor_z=floor_z,
                      robot_height=robot_height, floor_clearance=obstacle_above, floor_tolerance=floor_tolerance,
                      source=source)


def mesh_levels(path: str | os.PathLike, *, up: Up | None = None, min_area: float = 2.0,
                min_level_gap: float = 2.0) -> tuple[Level, ...]:
    """The levels of a mesh file, lowest first (see `find_levels`)."""
    return find_levels(load_triangles(path, up=up), min_area=min_area, min_level_gap=min_level_gap)


def load_mesh_map(path: str | os.PathLike, *, level: int | None = None, resolution: float = 0.05,
                  obstacle_above: float = 0.05, robot_height: float = 0.88, floor_tolerance: float = 0.3,
                  up: Up | None = None, min_area: float = 2.0, min_level_gap: float = 2.0,
                  max_cells: int = MAX_CELLS) -> OccupancyMap:
    """Slice a .glb / .ply / .obj mesh into the occupancy map of one level (0 = lowest; `None` when
    the mesh has a single level). Heights in metres above that level's floor."""
    tri = load_triangles(path, up=up)
    levels = find_levels(tri, min_area=min_area, min_level_gap=min_level_gap, obstacle_above=obstacle_above,
                         robot_height=robot_height)
    chosen = pick_level(levels, level, str(path))
    return slice_level(tri, chosen.floor_z, resolution=resolution, obstacle_above=obstacle_above,
                       robot_height=robot_height, floor_tolerance=floor_tolerance, max_cells=max_cells,
                       source=str(path))
