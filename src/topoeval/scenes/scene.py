"""The scene record: a triangle mesh of an indoor environment with its rooms and furniture.

Frame: z up, metres; the floor lies at ``z = floor_z``. Room polygons and object footprints are in
the same world frame as the mesh, which is also the frame of the ground-truth map and trajectory.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # trimesh is an optional dependency, imported late
    import trimesh


@dataclass(frozen=True)
class Room:
    """A room (or corridor) of a scene.

    polygon: ((x, y), ...) metres, counter-clockwise, the clear floor inside the walls.
    kind: what the room is for ("bedroom", "corridor", "office", ...).
    """

    name: str
    kind: str
    polygon: tuple[tuple[float, float], ...]

    @classmethod
    def from_box(cls, name: str, kind: str, box: tuple[float, float, float, float]) -> "Room":
        x0, y0, x1, y1 = (float(v) for v in box)
        return cls(name, kind, ((x0, y0), (x1, y0), (x1, y1), (x0, y1)))

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) metres."""
        p = np.asarray(self.polygon)
        return (float(p[:, 0].min()), float(p[:, 1].min()), float(p[:, 0].max()), float(p[:, 1].max()))

    @property
    def area(self) -> float:
        """Clear floor area inside the walls, m²."""
        p = np.asarray(self.polygon)
        x, y = p[:, 0], p[:, 1]
        return float(abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2)

    @property
    def centroid(self) -> tuple[float, float]:
        p = np.asarray(self.polygon)
        return (float(p[:, 0].mean()), float(p[:, 1].mean()))

    def contains(self, xy: np.ndarray) -> np.ndarray:
        """Boolean (N,): which of the (N, 2) world points lie inside the polygon (even-odd rule)."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        p = np.asarray(self.polygon, dtype=float)
        x, y = xy[:, 0], xy[:, 1]
        inside = np.zeros(len(xy), dtype=bool)
        for (xa, ya), (xb, yb) in zip(p, np.roll(p, -1, axis=0)):  # loop over the few edges only
            crosses = (ya > y) != (yb > y)
            with np.errstate(divide="ignore", invalid="ignore"):
                xc = xa + (y - ya) * (xb - xa) / (yb - ya)
            inside ^= crosses & (x < xc)
        return inside


@dataclass(frozen=True)
class SceneObject:
    """A piece of furniture, as ground truth for tests and reports.

    footprint: (xmin, ymin, xmax, ymax) metres of its horizontal extent (for a disk, its bounding box).
    shape: "box" or "disk" (the footprint's shape).
    underside: height above the floor (m) of the lowest part whose projection covers the whole
        footprint (a table's top, a bed's frame): a robot taller than this cannot pass over any of it.
    height: top of the object above the floor, m.
    """

    name: str
    kind: str
    room: str
    footprint: tuple[float, float, float, float]
    shape: str
    underside: float
    height: float


@dataclass(frozen=True, eq=False)
class Scene:
    """An indoor environment as a triangle mesh.

    mesh: trimesh.Trimesh, z up, metres, floor at z = floor_z.
    rooms: the rooms (empty for external meshes and maps, whose rooms are not known).
    objects: furniture records (generated scenes only).
    meta: kind, seed, generator parameters, area_m2 (gross floor area), n_rooms, source, ...
    """

    name: str
    mesh: "trimesh.Trimesh"
    floor_z: float = 0.0
    rooms: tuple[Room, ...] = ()
    meta: dict[str, Any] = field(default_factory=dict)
    objects: tuple[SceneObject, ...] = ()

    @property
    def kind(self) -> str:
        return str(self.meta.get("kind", "mesh"))

    @property
    def area_m2(self) -> float:
        return float(self.meta.get("area_m2", float("nan")))

    def room(self, name: str) -> Room:
        for r in self.rooms:
            if r.name == name:
                return r
        from ..errors import InputError

        raise InputError(f"scene {self.name!r} has no room {name!r}")
