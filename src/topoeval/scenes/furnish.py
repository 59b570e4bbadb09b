"""Putting furniture into rooms: what each kind of room holds, and where it may stand.

Pieces go against a wall, into a corner or near the middle; a piece is kept only if it stays clear
of every door's approach and the room's floor stays one connected region for a robot of radius
0.18 m with a margin, seen from every door. The check runs on a small raster of the room.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from .furniture import FURNITURE, Local
from .geometry import MeshBuilder
from .layout import Door, Plan, PlanRoom
from .scene import SceneObject

_RES = 0.05
_PASSAGE = 0.34  # clearance the room's free floor must keep (robot radius 0.18 m + the planner's margin)
_DOOR_ZONE = 0.9  # no furniture within this depth in front of a door, m

# room kind -> (item, width range, depth range, placement, probability); a repeated item is tried again
CATALOG: dict[str, list[tuple[str, tuple[float, float], tuple[float, float], str, float]]] = {
    "living": [
        ("sofa", (1.8, 2.4), (0.85, 0.95), "wall", 1.0), ("tv_stand", (1.2, 1.6), (0.4, 0.45), "wall", 0.8),
        ("coffee_table", (0.9, 1.2), (0.5, 0.6), "center", 0.9), ("shelf", (0.8, 1.2), (0.33, 0.38), "wall", 0.8),
        ("sofa", (0.8, 0.9), (0.8, 0.9), "corner", 0.5), ("plant", (0.5, 0.6), (0.5, 0.6), "corner", 0.6),
        ("wall_shelf", (0.8, 1.2), (0.22, 0.26), "wall", 0.6), ("dining_set", (1.2, 1.8), (1.5, 1.6), "center", 0.5),
    ],
    "kitchen": [
        ("counter", (1.8, 3.2), (0.6, 0.62), "corner", 1.0), ("fridge", (0.6, 0.7), (0.65, 0.7), "wall", 1.0),
        ("counter", (1.2, 2.0), (0.6, 0.62), "wall", 0.5), ("round_table", (0.9, 1.1), (0.9, 1.1), "center", 0.5),
        ("island", (1.2, 1.8), (0.9, 1.0), "center", 0.4), ("chair", (0.45, 0.45), (0.45, 0.45), "wall", 0.5),
    ],
    "dining": [
        ("dining_set", (1.4, 2.2), (1.5, 1.6), "center", 1.0), ("shelf", (0.8, 1.2), (0.35, 0.4), "wall", 0.7),
        ("plant", (0.5, 0.6), (0.5, 0.6), "corner", 0.5),
    ],
    "bedroom": [
        ("bed", (1.4, 1.6), (2.0, 2.1), "wall", 1.0), ("nightstand", (0.4, 0.5), (0.35, 0.4), "wall", 0.8),
        ("wardrobe", (1.0, 1.8), (0.58, 0.62), "wall", 0.8), ("nightstand", (0.4, 0.5), (0.35, 0.4), "wall", 0.5),
        ("desk", (1.0, 1.4), (0.6, 0.7), "wall", 0.5), ("chair", (0.45, 0.45), (0.45, 0.45), "wall", 0.4),
        ("shelf", (0.6, 0.9), (0.3, 0.35), "wall", 0.4), ("wall_shelf", (0.6, 1.0), (0.2, 0.25), "wall", 0.4),
    ],
    "bathroom": [
        ("toilet", (0.38, 0.42), (0.65, 0.7), "wall", 1.0), ("vanity", (0.6, 1.0), (0.48, 0.52), "wall", 1.0),
        ("bathtub", (1.6, 1.7), (0.7, 0.75), "corner", 0.5), ("shower", (0.8, 0.9), (0.8, 0.9), "corner", 0.5),
    ],
    "corridor": [
        ("coat_rack", (0.45, 0.5), (0.45, 0.5), "corner", 0.4), ("wall_shelf", (0.8, 1.2), (0.2, 0.25), "wall", 0.4),
        ("bench", (1.0, 1.2), (0.38, 0.42), "wall", 0.3), ("plant", (0.45, 0.5), (0.45, 0.5), "corner", 0.4),
    ],
    "study": [
        ("desk", (1.2, 1.6), (0.65, 0.75), "wall", 1.0), ("chair", (0.45, 0.45), (0.45, 0.45), "center", 0.8),
        ("shelf", (0.8, 1.2), (0.33, 0.38), "wall", 0.8), ("filing_cabinet", (0.45, 0.5), (0.6, 0.62), "wall", 0.5),
        ("plant", (0.45, 0.5), (0.45, 0.5), "corner", 0.5),
    ],
    "office": [
        ("desk", (1.4, 1.8), (0.7, 0.8), "wall", 1.0), ("chair", (0.46, 0.46), (0.46, 0.46), "center", 0.9),
        ("desk", (1.2, 1.6), (0.7, 0.8), "wall", 0.4), ("shelf", (0.8, 1.2), (0.35, 0.4), "wall", 0.7),
        ("filing_cabinet", (0.45, 0.5), (0.6, 0.62), "wall", 0.6), ("plant", (0.45, 0.5), (0.45, 0.5), "corner", 0.4),
    ],
    "open_office": [
        ("desk_pod", (2.8, 4.2), (2.32, 2.32), "center", 1.0), ("desk_pod", (2.8, 4.2), (2.32, 2.32), "center", 0.9),
        ("desk_pod", (2.8, 4.2), (2.32, 2.32), "center", 0.7), ("printer", (0.6, 0.7), (0.5, 0.55), "wall", 0.8),
        ("shelf", (0.8, 1.2), (0.35, 0.4), "wall", 0.8), ("filing_cabinet", (0.45, 0.5), (0.6, 0.62), "wall", 0.7),
        ("plant", (0.5, 0.6), (0.5, 0.6), "corner", 0.7),
    ],
    "meeting": [
        ("dining_set", (2.0, 3.6), (1.9, 2.0), "center", 1.0), ("tv_stand", (1.2, 1.6), (0.4, 0.45), "wall", 0.7),
        ("plant", (0.45, 0.5), (0.45, 0.5), "corner", 0.5),
    ],
    "break_room": [
        ("counter", (1.8, 3.0), (0.6, 0.62), "wall", 1.0), ("fridge", (0.6, 0.7), (0.65, 0.7), "wall", 0.9),
        ("dining_set", (1.2, 1.8), (1.5, 1.6), "center", 0.9), ("round_table", (0.8, 1.0), (0.8, 1.0), "center", 0.5),
    ],
    "restroom": [
        ("vanity", (1.0, 1.6), (0.5, 0.55), "wall", 1.0), ("toilet", (0.38, 0.42), (0.65, 0.7), "wall", 1.0),
        ("toilet", (0.38, 0.42), (0.65, 0.7), "wall", 0.8),
    ],
    "storage": [
        ("shelf", (0.9, 1.2), (0.4, 0.45), "wall", 1.0), ("shelf", (0.9, 1.2), (0.4, 0.45), "wall", 0.9),
        ("shelf", (0.9, 1.2), (0.4, 0.45), "wall", 0.7), ("filing_cabinet", (0.45, 0.5), (0.6, 0.62), "wall", 0.6),
    ],
    "reception": [
        ("reception_desk", (1.8, 2.4), (0.7, 0.8), "center", 1.0), ("bench", (1.2, 1.6), (0.4, 0.45), "wall", 0.8),
        ("plant", (0.5, 0.6), (0.5, 0.6), "corner", 0.8),
    ],
}


def _door_geometry(door: Door, room: PlanRoom, box: tuple[float, float, float, float]):
    """The door's side of the room ('n', 's', 'e', 'w') and a point 0.5 m inside the room in front of it."""
    x0, y0, x1, y1 = box
    m = (door.lo + door.hi) / 2
    if door.orient == "v":
        side = "w" if abs(door.c - room.box[0]) < 1e-6 else "e"
        return side, ((x0 + 0.5, m) if side == "w" else (x1 - 0.5, m))
    side = "s" if abs(door.c - room.box[1]) < 1e-6 else "n"
    return side, ((m, y0 + 0.5) if side == "s" else (m, y1 - 0.5))


class _RoomRaster:
    """A 5 cm raster of one room and the openings of its doors, for the connectivity check."""

    def __init__(self, box, doors: list[tuple[str, Door, tuple[float, float]]]):
        self.box = box
        x0, y0, x1, y1 = box
        self.x0, self.y0 = x0 - 0.5, y0 - 0.5
        w = int(np.ceil((x1 - x0 + 1.0) / _RES))
        h = int(np.ceil((y1 - y0 + 1.0) / _RES))
        self.cx = self.x0 + (np.arange(w) + 0.5) * _RES
        self.cy = self.y0 + (np.arange(h) + 0.5) * _RES
        X, Y = np.meshgrid(self.cx, self.cy)
        self.X, self.Y = X, Y
        open_ = (X > x0) & (X < x1) & (Y > y0) & (Y < y1)
        for side, d, _ in doors:
            if side in "we":
                out = (X < x0) if side == "w" else (X > x1)
                open_ |= out & (Y > d.lo) & (Y < d.hi)
            else:
                out = (Y < y0) if side == "s" else (Y > y1)
                open_ |= out & (X > d.lo) & (X < d.hi)
        self.blocked = ~open_
        self.points = [self.cell(p) for _, _, p in doors]

    def cell(self, p):
        return (min(int((p[1] - self.y0) / _RES), len(self.cy) - 1), min(int((p[0] - self.x0) / _RES), len(self.cx) - 1))

    def mask(self, fp):
        h = _RES / 2
        return (self.X > fp[0] - h) & (self.X < fp[2] + h) & (self.Y > fp[1] - h) & (self.Y < fp[3] + h)

    def connected_with(self, blocked: np.ndarray) -> bool:
        clear = ndimage.distance_transform_edt(~blocked) * _RES >= _PASSAGE
        if not self.points:
            return bool(clear.any())
        labels, _ = ndimage.label(clear)
        seen = {int(labels[p]) for p in self.points}
        return 0 not in seen and len(seen) == 1


def _footprint(rng, box, w, d, placement):
    """A candidate (footprint, back side) inside the room box, or None."""
    x0, y0, x1, y1 = box
    g = 0.02
    if placement == "center":
        back = "n" if rng.random() < 0.5 else "e"
        fw, fd = (w, d) if back == "n" else (d, w)
        cx = (x0 + x1) / 2 + rng.uniform(-0.25, 0.25) * max(x1 - x0 - fw, 0)
        cy = (y0 + y1) / 2 + rng.uniform(-0.25, 0.25) * max(y1 - y0 - fd, 0)
        fp = (cx - fw / 2, cy - fd / 2, cx + fw / 2, cy + fd / 2)
    else:
        back = "nsew"[int(rng.integers(4))]
        along = (x0 + g, x1 - g) if back in "ns" else (y0 + g, y1 - g)
        span = along[1] - along[0] - w
        if span < 0:
            return None
        if placement == "corner":
            a = along[0] if rng.random() < 0.5 else along[0] + span
        else:
            a = along[0] + rng.uniform(0, span)
        fp = {
            "n": (a, y1 - g - d, a + w, y1 - g), "s": (a, y0 + g, a + w, y0 + g + d),
            "e": (x1 - g - d, a, x1 - g, a + w), "w": (x0 + g, a, x0 + g + d, a + w),
        }[back]
    fp = tuple(round(v, 4) for v in fp)
    if fp[0] < x0 or fp[1] < y0 or fp[2] > x1 or fp[3] > y1:
        return None
    return fp, back


def _overlaps(a, b, gap=0.0) -> bool:
    return a[0] < b[2] + gap and b[0] < a[2] + gap and a[1] < b[3] + gap and b[1] < a[3] + gap


def furnish(rng: np.random.Generator, plan: Plan, room: PlanRoom, mb: MeshBuilder, *, attempts: int = 12,
            catalog: dict | None = None) -> list[SceneObject]:
    """Place the catalogue's pieces for this room's kind into `mb` (`catalog`: CATALOG by default); returns their records."""
    box = plan.interior(room)
    doors = []
    for d in plan.doors_of(room.name):
        side, point = _door_geometry(d, room, box)
        doors.append((side, d, point))
    zones = []
    for side, d, _ in doors:
        lo, hi = d.lo - 0.15, d.hi + 0.15
        x0, y0, x1, y1 = box
        zones.append({
            "w": (x0, lo, x0 + _DOOR_ZONE, hi), "e": (x1 - _DOOR_ZONE, lo, x1, hi),
            "s": (lo, y0, hi, y0 + _DOOR_ZONE), "n": (lo, y1 - _DOOR_ZONE, hi, y1),
        }[side])
    raster = _RoomRaster(box, doors)
    blocked = raster.blocked.copy()
    placed: list[tuple[float, float, float, float]] = []
    objects: list[SceneObject] = []
    for item, (w0, w1), (d0, d1), placement, prob in (CATALOG if catalog is None else catalog).get(room.kind, []):
        if rng.random() > prob:
            continue
        w, d = round(float(rng.uniform(w0, w1)), 2), round(float(rng.uniform(d0, d1)), 2)
        for _ in range(attempts):
            cand = _footprint(rng, box, w, d, placement)
            if cand is None:
                continue
            fp, back = cand
            if any(_overlaps(fp, z) for z in zones) or any(_overlaps(fp, p, 0.05) for p in placed):
                continue
            trial = blocked | raster.mask(fp)
            if not raster.connected_with(trial):
                continue
            fn, shape = FURNITURE[item]
            local = Local(mb, fp, back)
            under, top = fn(local, w, d, rng)
            blocked = trial
            placed.append(fp)
            pieces = local.records or [(item, fp, shape, under, top)]
            for kind, pfp, pshape, punder, ptop in pieces:
                objects.append(SceneObject(f"{room.name}/{kind}-{len(objects)}", kind, room.name, pfp, pshape,
                                           float(punder), float(ptop)))
            break
    return objects
