"""Floor plans: rectangular rooms that tile a footprint, doors between them, and the walls they leave.

Coordinates are metres on the wall centre lines: a room's box runs from wall centre to wall centre,
its clear floor is the box shrunk by half a wall thickness. A `Door` is an opening in the wall
between two rooms; an open connection (``door.open``) removes the shared wall altogether (a corridor
turning a corner, a kitchen open to the living room).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

Box = tuple[float, float, float, float]  # (x0, y0, x1, y1)

_EPS = 1e-6
DOOR_END_MARGIN = 0.3  # clear wall between a door and the wall's end, m


def snap(x: float, step: float = 0.05) -> float:
    return round(round(x / step) * step, 6)


@dataclass(frozen=True)
class Door:
    """An opening in the wall line ``x = c`` (orient "v") or ``y = c`` (orient "h"), from `lo` to `hi` along it."""

    orient: str
    c: float
    lo: float
    hi: float
    rooms: tuple[str, str]
    open: bool = False

    @property
    def width(self) -> float:
        return self.hi - self.lo

    @property
    def center(self) -> tuple[float, float]:
        m = (self.lo + self.hi) / 2
        return (self.c, m) if self.orient == "v" else (m, self.c)


@dataclass(frozen=True)
class PlanRoom:
    name: str
    kind: str
    box: Box

    @property
    def area(self) -> float:
        x0, y0, x1, y1 = self.box
        return (x1 - x0) * (y1 - y0)


@dataclass(frozen=True)
class Plan:
    rooms: tuple[PlanRoom, ...]
    doors: tuple[Door, ...]
    wall_thickness: float = 0.1
    wall_height: float = 2.6
    door_height: float = 2.05

    def interior(self, room: PlanRoom) -> Box:
        h = self.wall_thickness / 2
        x0, y0, x1, y1 = room.box
        return (x0 + h, y0 + h, x1 - h, y1 - h)

    def doors_of(self, name: str) -> list[Door]:
        return [d for d in self.doors if name in d.rooms]


def shared_edge(a: Box, b: Box) -> tuple[str, float, float, float] | None:
    """The wall segment two boxes share: (orient, c, lo, hi), or None when they only touch at a corner or not at all."""
    for ca, cb in ((a[2], b[0]), (a[0], b[2])):
        if abs(ca - cb) < _EPS:
            lo, hi = max(a[1], b[1]), min(a[3], b[3])
            if hi - lo > _EPS:
                return "v", ca, lo, hi
    for ca, cb in ((a[3], b[1]), (a[1], b[3])):
        if abs(ca - cb) < _EPS:
            lo, hi = max(a[0], b[0]), min(a[2], b[2])
            if hi - lo > _EPS:
                return "h", ca, lo, hi
    return None


def bsp(rng: np.random.Generator, box: Box, *, target_area: float, min_side: float) -> list[Box]:
    """Split a box recursively, across its longer side, until pieces are near `target_area` (m²)."""
    leaves: list[Box] = []
    stack = [box]
    while stack:
        b = stack.pop()
        w, h = b[2] - b[0], b[3] - b[1]
        if w * h <= target_area * rng.uniform(0.8, 1.35) or max(w, h) < 2 * min_side:
            leaves.append(b)
            continue
        across_x = w >= h if abs(w - h) > 0.25 * max(w, h) else bool(rng.random() < 0.5)
        if across_x and w < 2 * min_side:
            across_x = False
        if not across_x and h < 2 * min_side:
            across_x = True
        lo, hi = (b[0], b[2]) if across_x else (b[1], b[3])
        cut = snap(lo + (hi - lo) * rng.uniform(0.35, 0.65), 0.1)
        cut = min(max(cut, lo + min_side), hi - min_side)
        if across_x:
            stack += [(b[0], b[1], cut, b[3]), (cut, b[1], b[2], b[3])]
        else:
            stack += [(b[0], b[1], b[2], cut), (b[0], cut, b[2], b[3])]
    return leaves


def partition(rng: np.random.Generator, a: float, b: float, *, lo_w: float, hi_w: float) -> list[float]:
    """Cut [a, b] into pieces between `lo_w` and `hi_w` long (the last one may be up to ``lo_w + hi_w``); returns the cuts."""
    cuts = [a]
    while b - cuts[-1] > hi_w + lo_w * 0.999:
        cuts.append(snap(cuts[-1] + rng.uniform(lo_w, hi_w), 0.1))
    if b - cuts[-1] > hi_w and b - cuts[-1] >= 2 * lo_w:
        cuts.append(snap((cuts[-1] + b) / 2, 0.1))
    cuts.append(b)
    return cuts


def place_door(rng: np.random.Generator, edge: tuple[str, float, float, float], width: float,
               rooms: tuple[str, str], wall_t: float, open_: bool = False) -> Door | None:
    """A door of `width` at a random spot of a shared wall segment, or None when it does not fit."""
    orient, c, lo, hi = edge
    if open_:
        return Door(orient, c, lo, hi, rooms, True)
    m = DOOR_END_MARGIN + wall_t / 2
    room_left = hi - lo - 2 * m - width
    if room_left < 0:
        return None
    start = snap(lo + m + rng.uniform(0, room_left), 0.05)
    start = min(max(start, lo + m), hi - m - width)
    return Door(orient, c, round(start, 6), round(start + width, 6), rooms)


def connect(
    rng: np.random.Generator,
    rooms: list[PlanRoom],
    *,
    wall_t: float,
    door_width,
    n_loops: int,
    leaf_kinds: frozenset[str] = frozenset({"bathroom", "restroom", "storage"}),
    open_kinds: frozenset[frozenset[str]] = frozenset(),
    hub_kinds: frozenset[str] = frozenset({"corridor"}),
) -> list[Door] | None:
    """Doors that connect every room: a random spanning tree of the adjacency, plus `n_loops` extra doors.

    door_width(kind_a, kind_b) -> metres. Rooms of `leaf_kinds` join the tree last (a bathroom is
    not a passage); pairs of kinds in `open_kinds` get an open connection (no wall); doors to rooms
    of `hub_kinds` are preferred. Returns None when the rooms cannot all be connected.
    """
    n = len(rooms)
    edges = []
    for i in range(n):
        for j in range(i + 1, n):
            e = shared_edge(rooms[i].box, rooms[j].box)
            if e is None:
                continue
            kinds = frozenset((rooms[i].kind, rooms[j].kind))
            opened = kinds in open_kinds and e[3] - e[2] >= 1.2  # a sliver of shared wall stays a wall
            w = door_width(rooms[i].kind, rooms[j].kind)
            if not opened and e[3] - e[2] < w + 2 * DOOR_END_MARGIN + wall_t:
                continue
            weight = rng.random()
            if kinds & hub_kinds:
                weight -= 1.0
            if opened:
                weight -= 2.0
            if kinds & leaf_kinds:
                weight += 10.0
            edges.append((weight, i, j, e, opened, w))
    edges.sort(key=lambda t: t[0])
    parent = list(range(n))

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    chosen, rest = [], []
    for t in edges:
        ra, rb = find(t[1]), find(t[2])
        if ra != rb:
            parent[ra] = rb
            chosen.append(t)
        elif t[4]:
            chosen.append(t)  # open connections always stay open
        else:
            rest.append(t)
    if len({find(i) for i in range(n)}) > 1:
        return None
    loops = [t for t in rest if not (frozenset((rooms[t[1]].kind, rooms[t[2]].kind)) & leaf_kinds)]
    order = rng.permutation(len(loops))
    chosen += [loops[k] for k in order[:n_loops]]
    doors = []
    for _, i, j, e, opened, w in chosen:
        d = place_door(rng, e, w, (rooms[i].name, rooms[j].name), wall_t, opened)
        if d is not None:
            doors.append(d)
    return doors


def _subtract(intervals: list[tuple[float, float]], cut: tuple[float, float]) -> list[tuple[float, float]]:
    out = []
    for a, b in intervals:
        if cut[1] <= a + _EPS or cut[0] >= b - _EPS:
            out.append((a, b))
            continue
        if cut[0] > a + _EPS:
            out.append((a, cut[0]))
        if cut[1] < b - _EPS:
            out.append((cut[1], b))
    return out


def wall_boxes(plan: Plan) -> tuple[list[tuple[tuple, tuple]], list[tuple[tuple, tuple]]]:
    """3D boxes ((lo), (hi)) of the walls and of the lintels over the doors."""
    t, hgt = plan.wall_thickness, plan.wall_height
    lines: dict[tuple[str, float], list[tuple[float, float]]] = {}
    for r in plan.rooms:
        x0, y0, x1, y1 = r.box
        for key, iv in ((("h", y0), (x0, x1)), (("h", y1), (x0, x1)), (("v", x0), (y0, y1)), (("v", x1), (y0, y1))):
            lines.setdefault((key[0], round(key[1], 6)), []).append(iv)
    walls, lintels = [], []
    for (orient, c), ivs in sorted(lines.items()):
        ivs.sort()
        merged = [list(ivs[0])]
        for a, b in ivs[1:]:
            if a <= merged[-1][1] + _EPS:
                merged[-1][1] = max(merged[-1][1], b)
            else:
                merged.append([a, b])
        pieces = [(a, b) for a, b in merged]
        door_ends = set()
        for d in plan.doors:
            if d.orient == orient and abs(d.c - c) < _EPS:
                pieces = _subtract(pieces, (d.lo, d.hi))
                if not d.open:
                    door_ends |= {round(d.lo, 6), round(d.hi, 6)}
                    lintels.append((orient, c, d.lo, d.hi))
        for a, b in pieces:
            a2 = a if round(a, 6) in door_ends else a - t / 2
            b2 = b if round(b, 6) in door_ends else b + t / 2
            if b2 - a2 < _EPS:
                continue
            walls.append(_line_box(orient, c, a2, b2, t, 0.0, hgt))
    lintel_boxes = [_line_box(o, c, a, b, t, plan.door_height, hgt) for o, c, a, b in lintels]
    return walls, lintel_boxes


def _line_box(orient: str, c: float, a: float, b: float, t: float, z0: float, z1: float):
    if orient == "v":
        return (c - t / 2, a, z0), (c + t / 2, b, z1)
    return (a, c - t / 2, z0), (b, c + t / 2, z1)
