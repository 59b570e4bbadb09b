"""Procedural indoor scenes: houses, apartments and office floors, deterministic from a seed.

A generator draws a floor plan (rooms tiling a rectangle, doors forming a connected layout with
loops), then `build_scene` turns it into a mesh: floor slabs, walls with door openings and lintels,
ceilings, furniture. `GENERATORS` is the registry keyed by kind.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import InputError, TopoevalError
from .furnish import furnish
from .geometry import MeshBuilder
from .layout import Door, Plan, PlanRoom, bsp, connect, partition, place_door, shared_edge, snap, wall_boxes
from .scene import Room, Scene

GENERATOR_VERSION = 1

PlanFn = Callable[[np.random.Generator, float], "Plan | None"]


@dataclass(frozen=True)
class Generator:
    kind: str
    plan: PlanFn
    area_range: tuple[float, float]  # m², the area drawn when none is given
    description: str
    catalog: dict | None = None  # furniture per room kind (furnish.CATALOG when None)


GENERATORS: dict[str, Generator] = {}


def register_generator(kind: str, area_range: tuple[float, float], description: str, catalog: dict | None = None):
    def deco(fn: PlanFn) -> PlanFn:
        GENERATORS[kind] = Generator(kind, fn, area_range, description, catalog)
        return fn
    return deco


def _dims(rng: np.random.Generator, area: float, aspect: tuple[float, float]) -> tuple[float, float]:
    a = rng.uniform(*aspect)
    w = snap(math.sqrt(area * a), 0.1)
    return w, snap(area / w, 0.1)


def _residential_kinds(rooms: list[PlanRoom], rng: np.random.Generator, *, baths: int, study: bool, dining: bool) -> list[PlanRoom]:
    """Living room the largest, kitchen the largest next to it, bathrooms the smallest, bedrooms the rest."""
    idx = [i for i, r in enumerate(rooms) if r.kind == ""]
    kinds = {i: "bedroom" for i in idx}
    by_area = sorted(idx, key=lambda i: -rooms[i].area)
    living = by_area[0]
    kinds[living] = "living"
    near = [i for i in by_area[1:] if shared_edge(rooms[i].box, rooms[living].box)]
    kitchen = (near or by_area[1:])[0] if len(by_area) > 1 else None
    if kitchen is not None:
        kinds[kitchen] = "kitchen"
    rest = [i for i in sorted(idx, key=lambda i: rooms[i].area) if kinds[i] == "bedroom"]
    for i in rest[:baths]:
        kinds[i] = "bathroom"
    rest = rest[baths:]
    if dining and kitchen is not None:
        near_k = [i for i in rest if shared_edge(rooms[i].box, rooms[kitchen].box)]
        if near_k:
            kinds[near_k[-1]] = "dining"
            rest.remove(near_k[-1])
    if study and len(rest) > 1:
        kinds[rest[int(rng.integers(len(rest)))]] = "study"
    counts: dict[str, int] = {}
    out = []
    for i, r in enumerate(rooms):
        k = kinds.get(i, r.kind)
        counts[k] = counts.get(k, 0) + 1
        out.append(PlanRoom(f"{k}-{counts[k]}", k, r.box))
    return out


def _residential_width(a: str, b: str) -> float:
    return 0.9  # m: wide enough for the 0.36 m robot with its planning margin


_OPEN_HOME = frozenset({frozenset({"living", "kitchen"}), frozenset({"living", "dining"}), frozenset({"corridor"})})


@register_generator("house", (90.0, 320.0), "a house: a central hallway, living room, kitchen, bedrooms, bathrooms")
def house_plan(rng: np.random.Generator, area: float) -> Plan | None:
    w, d = _dims(rng, area, (1.15, 1.7))
    hall = snap(rng.uniform(1.3, 1.6), 0.1)
    y_h = snap(d * rng.uniform(0.42, 0.58), 0.1)
    target, min_side = area / (5.0 + area / 40.0) * rng.uniform(0.9, 1.1), 2.4
    halls: list[tuple[float, float, float, float]] = []
    blocks = []
    if w > 14.0:  # a cross hallway splits a long house
        x_h = snap(w * rng.uniform(0.4, 0.6), 0.1)
        halls += [(0, y_h, x_h, y_h + hall), (x_h, y_h, x_h + hall, y_h + hall), (x_h + hall, y_h, w, y_h + hall),
                  (x_h, 0, x_h + hall, y_h), (x_h, y_h + hall, x_h + hall, d)]
        blocks = [(0, 0, x_h, y_h), (x_h + hall, 0, w, y_h), (0, y_h + hall, x_h, d), (x_h + hall, y_h + hall, w, d)]
    else:
        halls.append((0, y_h, w, y_h + hall))
        blocks = [(0, 0, w, y_h), (0, y_h + hall, w, d)]
    leaves = [b for blk in blocks for b in bsp(rng, blk, target_area=target, min_side=min_side)]
    if rng.random() < 0.5:  # an L-shaped house: drop a small corner room
        corners = [b for b in leaves if (b[0] == 0 or abs(b[2] - w) < 1e-6) and (b[1] == 0 or abs(b[3] - d) < 1e-6)]
        small = [b for b in corners if (b[2] - b[0]) * (b[3] - b[1]) < 0.15 * w * d]
        if small and len(leaves) > 5:
            leaves.remove(small[int(rng.integers(len(small)))])
    rooms = [PlanRoom("", "corridor", b) for b in halls] + [PlanRoom("", "", b) for b in leaves]
    n = len(leaves)
    rooms = _residential_kinds(rooms, rng, baths=1 if n < 7 else 2, study=n >= 7, dining=n >= 8)
    doors = connect(rng, rooms, wall_t=0.1, door_width=_residential_width, n_loops=2 if n < 8 else 3,
                    open_kinds=_OPEN_HOME)
    if doors is None:
        return None
    return Plan(tuple(rooms), tuple(doors), wall_thickness=0.1, wall_height=snap(rng.uniform(2.5, 2.8), 0.05))


@register_generator("apartment", (40.0, 130.0), "an apartment: a hall, living room, kitchen, bedrooms, a bathroom")
def apartment_plan(rng: np.random.Generator, area: float) -> Plan | None:
    w, d = _dims(rng, area, (1.2, 1.6))
    target, min_side = area / (2.5 + area / 30.0) * rng.uniform(0.9, 1.1), 2.2
    if area >= 60.0:  # a short hall along one side leads to the rooms
        hall = snap(rng.uniform(1.2, 1.4), 0.1)
        y_h = snap(d * rng.uniform(0.4, 0.6), 0.1)
        x_e = snap(w * rng.uniform(0.55, 0.7), 0.1)
        halls = [(0, y_h, x_e, y_h + hall)]
        blocks = [(0, 0, x_e, y_h), (0, y_h + hall, x_e, d), (x_e, 0, w, d)]
    else:
        halls, blocks = [], [(0, 0, w, d)]
    leaves = [b for blk in blocks for b in bsp(rng, blk, target_area=target, min_side=min_side)]
    rooms = [PlanRoom("", "corridor", b) for b in halls] + [PlanRoom("", "", b) for b in leaves]
    n = len(leaves)
    rooms = _residential_kinds(rooms, rng, baths=1 if area < 100 else 2, study=n >= 6, dining=False)
    doors = connect(rng, rooms, wall_t=0.1, door_width=_residential_width, n_loops=1, open_kinds=_OPEN_HOME)
    if doors is None:
        return None
    return Plan(tuple(rooms), tuple(doors), wall_thickness=0.1, wall_height=snap(rng.uniform(2.5, 2.7), 0.05))


def _office_width(a: str, b: str) -> float:
    return 1.2 if "open_office" in (a, b) else 1.0


def _band(rng, box, along_x: bool, first_min: float = 0.0, last_min: float = 0.0) -> list[tuple]:
    """Split a band of offices into rooms 3 to 4.5 m wide, keeping the end rooms at least `first_min` / `last_min` long."""
    a, b = (box[0], box[2]) if along_x else (box[1], box[3])
    cuts = partition(rng, a, b, lo_w=3.0, hi_w=4.5)
    while len(cuts) > 2 and cuts[1] - a < first_min:
        cuts.pop(1)
    while len(cuts) > 2 and b - cuts[-2] < last_min:
        cuts.pop(-2)
    return [(c0, box[1], c1, box[3]) if along_x else (box[0], c0, box[2], c1) for c0, c1 in zip(cuts, cuts[1:])]


def _merge_open(rng, boxes: list[tuple]) -> list[tuple[str, tuple]]:
    """Merge a run of 2-3 neighbouring offices into an open-plan office (it gets two doors: a loop)."""
    out = [("office", b) for b in boxes]
    if len(boxes) >= 4 and rng.random() < 0.8:
        k = int(rng.integers(2, 4))
        s = int(rng.integers(0, len(boxes) - k + 1))
        run = boxes[s:s + k]
        merged = (run[0][0], run[0][1], run[-1][2], run[-1][3])
        out = out[:s] + [("open_office", merged)] + out[s + k:]
    return out


@register_generator("office", (120.0, 650.0), "an office floor: corridors (a ring when deep enough), offices, open-plan areas")
def office_plan(rng: np.random.Generator, area: float) -> Plan | None:
    c = snap(rng.uniform(1.6, 2.0), 0.1)
    ring = area >= 280.0
    w, d = _dims(rng, area, (1.2, 1.7) if ring else (1.8, 2.6))
    rooms: list[tuple[str, tuple]] = []
    if ring and d >= 2 * c + 2 * 3.6 + 3.0:
        do = snap(min(rng.uniform(3.6, 4.8), (d - 2 * c - 3.0) / 2), 0.1)
        corr = [(do, do, w - do, do + c), (do, d - do - c, w - do, d - do),
                (do, do + c, do + c, d - do - c), (w - do - c, do + c, w - do, d - do - c)]
        rooms += [("corridor", b) for b in corr]
        for band, ax, fm, lm in (((0, 0, w, do), True, do + 1.8, do + 1.8), ((0, d - do, w, d), True, do + 1.8, do + 1.8),
                                 ((0, do, do, d - do), False, c + 1.8, c + 1.8), ((w - do, do, w, d - do), False, c + 1.8, c + 1.8)):
            rooms += _merge_open(rng, _band(rng, band, ax, fm, lm))
        core = (do + c, do + c, w - do - c, d - do - c)
        core_kinds = ["meeting", "restroom", "break_room", "storage", "restroom", "meeting"]
        for k, b in enumerate(_band(rng, core, core[2] - core[0] >= core[3] - core[1])):
            rooms.append((core_kinds[k % len(core_kinds)], b))
    else:
        ds = snap(rng.uniform(3.5, 4.8), 0.1)
        if d - ds - c < 3.0:
            ds = snap(d - c - 3.0, 0.1)
        if ds < 3.0:
            return None
        rooms.append(("corridor", (0, ds, w, ds + c)))
        rooms += _merge_open(rng, _band(rng, (0, 0, w, ds), True))
        rooms += _band_kinds(_band(rng, (0, ds + c, w, d), True))
    plan_rooms = _office_names(rng, rooms)
    doors = connect(rng, plan_rooms, wall_t=0.1, door_width=_office_width, n_loops=2,
                    open_kinds=frozenset({frozenset({"corridor"})}))
    if doors is None:
        return None
    doors += _second_doors(rng, plan_rooms, doors)
    return Plan(tuple(plan_rooms), tuple(doors), wall_thickness=0.1, wall_height=snap(rng.uniform(2.8, 3.0), 0.05),
                door_height=2.1)


def _band_kinds(boxes: list[tuple]) -> list[tuple[str, tuple]]:
    kinds = ["reception", "meeting", "restroom", "break_room", "storage"]
    out = [("office", b) for b in boxes]
    for k, i in enumerate(np.argsort([-(b[2] - b[0]) for b in boxes])[: min(len(kinds), max(len(boxes) - 2, 1))]):
        out[int(i)] = (kinds[k], boxes[int(i)])
    return out


def _office_names(rng, rooms: list[tuple[str, tuple]]) -> list[PlanRoom]:
    kinds = [k for k, _ in rooms]
    if "restroom" not in kinds:  # every floor has one: the smallest office becomes it
        offices = [i for i, (k, _) in enumerate(rooms) if k == "office"]
        if offices:
            i = min(offices, key=lambda i: (rooms[i][1][2] - rooms[i][1][0]) * (rooms[i][1][3] - rooms[i][1][1]))
            rooms[i] = ("restroom", rooms[i][1])
    counts: dict[str, int] = {}
    out = []
    for k, b in rooms:
        counts[k] = counts.get(k, 0) + 1
        out.append(PlanRoom(f"{k}-{counts[k]}", k, tuple(round(v, 6) for v in b)))
    return out


def _second_doors(rng, rooms: list[PlanRoom], doors: list[Door]) -> list[Door]:
    """Open-plan offices get a second door to their corridor, in the half of the wall the first one left free."""
    extra = []
    by_name = {r.name: r for r in rooms}
    for d in doors:
        a, b = (by_name[n] for n in d.rooms)
        if {a.kind, b.kind} != {"open_office", "corridor"}:
            continue
        e = shared_edge(a.box, b.box)
        mid = (e[2] + e[3]) / 2
        half = (e[0], e[1], e[2], mid) if d.center[0 if d.orient == "h" else 1] > mid else (e[0], e[1], mid, e[3])
        d2 = place_door(rng, half, 1.2, d.rooms, 0.1)
        if d2 is not None and (d2.hi < d.lo - 0.3 or d2.lo > d.hi + 0.3):
            extra.append(d2)
    return extra


def build_scene(plan: Plan, rng: np.random.Generator, *, name: str, meta: dict, ceiling: bool = True,
                catalog: dict | None = None) -> Scene:
    """The mesh of a floor plan: floor slabs under every room and wall, walls, lintels, ceilings, furniture."""
    mb = MeshBuilder()
    t, h = plan.wall_thickness, plan.wall_height
    for r in plan.rooms:
        x0, y0, x1, y1 = r.box
        mb.box((x0 - t / 2, y0 - t / 2, -0.05), (x1 + t / 2, y1 + t / 2, 0.0), "floor")
        if ceiling:
            mb.box((x0 - t / 2, y0 - t / 2, h), (x1 + t / 2, y1 + t / 2, h + 0.05), "ceiling")
    walls, lintels = wall_boxes(plan)
    for lo, hi in walls:
        mb.box(lo, hi, "wall")
    for lo, hi in lintels:
        mb.box(lo, hi, "lintel")
    objects = []
    for r in plan.rooms:
        objects += furnish(rng, plan, r, mb, catalog=catalog)
    rooms = tuple(Room.from_box(r.name, r.kind, plan.interior(r)) for r in plan.rooms)
    xs = [v for r in plan.rooms for v in (r.box[0], r.box[2])]
    ys = [v for r in plan.rooms for v in (r.box[1], r.box[3])]
    n_links = len(plan.doors)
    meta = {
        **meta,
        "area_m2": round(sum(r.area for r in plan.rooms), 2),
        "n_rooms": sum(r.kind != "corridor" for r in plan.rooms),
        "n_spaces": len(plan.rooms),
        "n_doors": sum(not d.open for d in plan.doors),
        "n_loops": n_links - len(plan.rooms) + 1,  # independent cycles of the room graph
        "n_objects": len(objects),
        "size_m": (round(max(xs) - min(xs), 2), round(max(ys) - min(ys), 2)),
        "wall_height": h,
        "wall_thickness": t,
        "doors": [(d.rooms[0], d.rooms[1], round(d.width, 3), d.open) for d in plan.doors],
    }
    return Scene(name, mb.to_trimesh(), 0.0, rooms, meta, tuple(objects))


def generate(kind: str, seed: int, *, name: str | None = None, area_m2: float | None = None, ceiling: bool = True) -> Scene:
    """A procedural scene of `kind` ("house", "apartment", "office"), deterministic from `seed`.

    area_m2: gross floor area to aim for (the result is within a few percent); drawn from the
    generator's range when None.
    """
    gen = GENERATORS.get(kind)
    if gen is None:
        raise InputError(f"unknown scene kind {kind!r} (known: {', '.join(sorted(GENERATORS))})")
    try:
        seed = int(seed)
    except (TypeError, ValueError):
        raise InputError(f"scene seed must be an integer, got {seed!r}") from None
    rng = np.random.default_rng(np.random.SeedSequence([seed & 0xFFFFFFFF, zlib.crc32(kind.encode())]))
    area = float(area_m2) if area_m2 is not None else float(snap(rng.uniform(*gen.area_range), 1.0))
    if not 20.0 <= area <= 5000.0:
        raise InputError(f"area_m2 must be between 20 and 5000 m², got {area}")
    for _ in range(50):
        plan = gen.plan(rng, area)
        if plan is not None:
            break
    else:
        raise TopoevalError(f"could not lay out a {kind} of {area} m² from seed {seed}")
    meta = {"kind": kind, "seed": seed, "target_area_m2": area, "generator_version": GENERATOR_VERSION}
    return build_scene(plan, rng, name=name or f"{kind}:{seed}", meta=meta, ceiling=ceiling, catalog=gen.catalog)


from . import mansion  # noqa: E402,F401  (registers the "mansion" kind)
