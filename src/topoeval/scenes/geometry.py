"""Mesh building blocks: axis-aligned boxes and vertical cylinders, assembled without per-box trimesh calls.

Every part gets its own vertices (no sharing), so a per-part colour maps exactly to vertex colours,
which is what GLB and PLY carry.
"""

from __future__ import annotations

import numpy as np

from ..errors import TopoevalError

# corner i of a box has x = bit 0, y = bit 1, z = bit 2; triangles wound counter-clockwise seen from outside
_BOX_CORNERS = np.array([[(i >> k) & 1 for k in range(3)] for i in range(8)], dtype=float)
_BOX_FACES = np.array(
    [[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 4, 2], [2, 4, 6],
     [1, 3, 5], [3, 7, 5], [0, 1, 4], [1, 5, 4], [2, 6, 3], [3, 6, 7]],
    dtype=np.int64,
)

COLORS = {
    "floor": (181, 152, 118), "wall": (232, 230, 224), "ceiling": (245, 245, 245), "lintel": (232, 230, 224),
    "wood": (140, 98, 60), "light_wood": (196, 160, 112), "fabric": (88, 110, 140), "bedding": (225, 225, 235),
    "metal": (150, 150, 155), "white": (240, 240, 240), "stone": (120, 120, 118), "plant": (60, 130, 60),
    "panel": (110, 120, 130), "dark": (50, 50, 55),
}


def require_trimesh():
    """Import trimesh late, with an install hint when it is missing."""
    try:
        import trimesh
    except ImportError as err:
        raise TopoevalError("scenes need trimesh: pip install 'topoeval[mesh]'") from err
    return trimesh


def boxes_arrays(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(K, 3) lower and upper corners -> (8K, 3) vertices and (12K, 3) outward-wound faces."""
    lo = np.asarray(lo, dtype=float).reshape(-1, 3)
    hi = np.asarray(hi, dtype=float).reshape(-1, 3)
    if np.any(hi < lo):
        raise TopoevalError("box with upper corner below its lower corner")
    verts = lo[:, None, :] + _BOX_CORNERS[None, :, :] * (hi - lo)[:, None, :]
    faces = _BOX_FACES[None, :, :] + 8 * np.arange(len(lo))[:, None, None]
    return verts.reshape(-1, 3), faces.reshape(-1, 3)


def cylinder_arrays(cx: float, cy: float, radius: float, z0: float, z1: float, segments: int = 20):
    """A closed vertical cylinder -> (2n + 2, 3) vertices, (4n, 3) outward-wound faces."""
    a = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    ring = np.column_stack([cx + radius * np.cos(a), cy + radius * np.sin(a)])
    verts = np.vstack([
        np.column_stack([ring, np.full(segments, z0)]),
        np.column_stack([ring, np.full(segments, z1)]),
        [[cx, cy, z0], [cx, cy, z1]],
    ])
    i = np.arange(segments)
    j = (i + 1) % segments
    bc, tc = 2 * segments, 2 * segments + 1
    faces = np.vstack([
        np.column_stack([i, j, j + segments]),
        np.column_stack([i, j + segments, i + segments]),
        np.column_stack([np.full(segments, tc), i + segments, j + segments]),
        np.column_stack([np.full(segments, bc), j, i]),
    ])
    return verts, faces


class MeshBuilder:
    """Collects coloured boxes and cylinders, then makes one trimesh.Trimesh."""

    def __init__(self) -> None:
        self._box_lo: list[np.ndarray] = []
        self._box_hi: list[np.ndarray] = []
        self._box_rgb: list[tuple[int, int, int]] = []
        self._extra: list[tuple[np.ndarray, np.ndarray, tuple[int, int, int]]] = []

    def box(self, lo, hi, color: str) -> None:
        self._box_lo.append(np.asarray(lo, float))
        self._box_hi.append(np.asarray(hi, float))
        self._box_rgb.append(COLORS[color])

    def cylinder(self, cx, cy, radius, z0, z1, color: str) -> None:
        v, f = cylinder_arrays(cx, cy, radius, z0, z1)
        self._extra.append((v, f, COLORS[color]))

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(V, 3) vertices, (F, 3) faces, (V, 4) uint8 RGBA vertex colours."""
        verts, faces, cols = [], [], []
        n = 0
        if self._box_lo:
            v, f = boxes_arrays(np.array(self._box_lo), np.array(self._box_hi))
            verts.append(v)
            faces.append(f)
            cols.append(np.repeat(np.array(self._box_rgb, np.uint8), 8, axis=0))
            n = len(v)
        for v, f, rgb in self._extra:
            verts.append(v)
            faces.append(f + n)
            cols.append(np.tile(np.array(rgb, np.uint8), (len(v), 1)))
            n += len(v)
        if not verts:
            raise TopoevalError("empty mesh")
        rgb = np.vstack(cols)
        rgba = np.column_stack([rgb, np.full(len(rgb), 255, np.uint8)])
        return np.vstack(verts), np.vstack(faces), rgba

    def to_trimesh(self):
        trimesh = require_trimesh()
        v, f, c = self.arrays()
        return trimesh.Trimesh(vertices=v, faces=f, vertex_colors=c, process=False)
