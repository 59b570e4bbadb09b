"""Large cluttered homes ("mansion"): 50-1000 m², about 5-30 rooms, a grid of long hallways with loops.

The scenes of suite-v2, sized like the Matterport3D houses: from 180 m² hallways form rings (two
parallel hallways joined at both ends, more rings from 350 m² and 650 m²; one hallway below 180 m²)
with rooms in bands along the outer walls and in the blocks between hallways; bathrooms, closets and laundries get 0.7 m doors, bedrooms and
studies 0.8 m; extra doors between rooms close more loops. Rooms hold more furniture than in
suite-v1 (`CATALOG_V2`): console tables in hallways, armchairs, side tables, dressers, more shelves.
"""

from __future__ import annotations

import numpy as np

from .furnish import CATALOG
from .generators import _dims, register_generator
from .layout import Plan, PlanRoom, bsp, connect, shared_edge, snap

_MIN_BLOCK = 2.6  # m: the narrowest band of rooms beside a hallway
_LEAF = frozenset({"bathroom", "closet", "laundry", "storage"})
_OPEN = frozenset({frozenset({"living", "kitchen"}), frozenset({"living", "dining"}), frozenset({"kitchen", "dining"}),
                   frozenset({"family", "kitchen"}), frozenset({"corridor"})})

_EXTRA: dict[str, list] = {
    "living": [("sofa", (0.8, 0.9), (0.8, 0.9), "wall", 0.7), ("table", (0.5, 0.6), (0.5, 0.6), "corner", 0.7),
               ("shelf", (0.8, 1.2), (0.33, 0.38), "wall", 0.6), ("coffee_table", (0.5, 0.7), (0.5, 0.6), "center", 0.5)],
    "kitchen": [("table", (1.0, 1.4), (0.7, 0.9), "center", 0.5), ("shelf", (0.6, 0.9), (0.33, 0.38), "wall", 0.5),
                ("chair", (0.45, 0.45), (0.45, 0.45), "center", 0.5)],
    "dining": [("table", (0.9, 1.2), (0.4, 0.45), "wall", 0.6), ("chair", (0.45, 0.45), (0.45, 0.45), "wall", 0.6)],
    "bedroom": [("nightstand", (0.8, 1.2), (0.45, 0.5), "wall", 0.7), ("sofa", (0.8, 0.9), (0.8, 0.9), "corner", 0.4),
                ("table", (0.5, 0.6), (0.5, 0.6), "corner", 0.5), ("shelf", (0.6, 0.9), (0.3, 0.35), "wall", 0.4)],
    "corridor": [("table", (0.9, 1.4), (0.35, 0.4), "wall", 0.6), ("shelf", (0.8, 1.0), (0.3, 0.33), "wall", 0.4),
                 ("plant", (0.45, 0.5), (0.45, 0.5), "corner", 0.5), ("table", (0.9, 1.2), (0.35, 0.4), "wall", 0.4)],
    "study": [("sofa", (0.8, 0.9), (0.8, 0.9), "corner", 0.5), ("table", (0.5, 0.6), (0.5, 0.6), "corner", 0.5)],
}
_NEW_KINDS: dict[str, list] = {
    "family": CATALOG["living"] + [("table", (1.0, 1.6), (0.8, 0.9), "center", 0.6),
                                   ("sofa", (0.8, 0.9), (0.8, 0.9), "corner", 0.6)],
    "library": [("shelf", (0.9, 1.2), (0.33, 0.38), "wall", 1.0), ("shelf", (0.9, 1.2), (0.33, 0.38), "wall", 1.0),
                ("shelf", (0.9, 1.2), (0.33, 0.38), "wall", 0.8), ("table", (1.2, 1.8), (0.8, 0.9), "center", 1.0),
                ("sofa", (0.8, 0.9), (0.8, 0.9), "corner", 0.7), ("chair", (0.45, 0.45), (0.45, 0.45), "center", 0.7),
                ("plant", (0.45, 0.5), (0.45, 0.5), "corner", 0.5)],
    "laundry": [("counter", (1.2, 1.8), (0.6, 0.62), "wall", 1.0), ("filing_cabinet", (0.6, 0.65), (0.6, 0.65), "wall", 0.8),
                ("shelf", (0.6, 0.9), (0.33, 0.38), "wall", 0.7)],
    "closet": [("shelf", (0.8, 1.2), (0.4, 0.45), "wall", 1.0), ("shelf", (0.8, 1.2), (0.4, 0.45), "wall", 0.8),
               ("wardrobe", (0.8, 1.2), (0.55, 0.6), "wall", 0.5)],
}
CATALOG_V2: dict[str, list] = {**{k: v + _EXTRA.get(k, []) for k, v in CATALOG.items()}, **_NEW_KINDS}


def _door_width(a: str, b: str) -> float:
    kinds = {a, b}
    if kinds & _LEAF:
        return 0.7
    if kinds & {"bedroom", "study", "library"}:
        return 0.8
    return 0.9


def _lines(rng: np.random.Generator, extent: float, n: int, c: float) -> list[float] | None:
    """Start positions of up to `n` hallways of width `c` across [0, extent]: a band of rooms 2.6-4.8 m
    deep on both outer sides (where two bands leave no room, one hallway runs along an outer wall),
    blocks at least 3 m deep between hallways; None when not even one hallway fits."""
    tol = 0.05 + 1e-6  # snapping to 0.1 m moves a line by up to half a step
    for k in range(n, 0, -1):
        for sides in (2, 1) if k > 1 else (2,):
            room_for_bands = extent - k * c - (k - 1) * 3.0
            if room_for_bands < sides * _MIN_BLOCK:
                continue
            hi = min(4.8, room_for_bands / sides)
            band = [float(rng.uniform(max(_MIN_BLOCK, hi - 1.2), hi)) for _ in range(2)]
            if sides == 1:
                band[int(rng.integers(2))] = 0.0
            inner = (extent - sum(band) - k * c) / max(k - 1, 1)
            xs = [snap(band[0], 0.1)]
            for _ in range(k - 1):
                xs.append(snap(xs[-1] + c + inner * rng.uniform(0.9, 1.1), 0.1))
            if k > 1:
                xs[-1] = snap(extent - c - band[1], 0.1)
            outer = [xs[0], extent - xs[-1] - c]
            if all(b - (a + c) >= _MIN_BLOCK - tol for a, b in zip(xs, xs[1:])) \
                    and all(o < 1e-6 or o >= _MIN_BLOCK - tol for o in outer):
                return xs
    return None


def _cells(edges: list[float]) -> list[tuple[float, float]]:
    e = sorted(set(round(v, 6) for v in edges))
    return list(zip(e, e[1:]))


def _hallways(w: float, d: float, xs: list[float], ys: list[float], c: float):
    """Hallway pieces (split where hallways cross) and the blocks of rooms left between them."""
    x_span = (xs[0], xs[-1] + c) if len(xs) > 1 else (0.0, w)
    y_span = (ys[0], ys[-1] + c) if len(ys) > 1 else (0.0, d)
    rects = [(x_span[0], y, x_span[1], y + c) for y in ys] + [(x, y_span[0], x + c, y_span[1]) for x in xs]
    cols = _cells([0.0, w] + [v for r in rects for v in (r[0], r[2])])
    rows = _cells([0.0, d] + [v for r in rects for v in (r[1], r[3])])

    def hall(x0, y0, x1, y1) -> bool:
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        return any(r[0] < cx < r[2] and r[1] < cy < r[3] for r in rects)

    pieces, free = [], {}
    for j, (y0, y1) in enumerate(rows):
        for i, (x0, x1) in enumerate(cols):
            (pieces.append((x0, y0, x1, y1)) if hall(x0, y0, x1, y1) else free.__setitem__((i, j), True))
    pieces = _merge_runs(pieces, xs, ys, c)
    blocks = []
    for j, (y0, y1) in enumerate(rows):  # runs of free cells in a row, then stacked where their columns match
        i = 0
        while i < len(cols):
            if (i, j) not in free:
                i += 1
                continue
            k = i
            while (k + 1, j) in free:
                k += 1
            blocks.append([cols[i][0], y0, cols[k][1], y1])
            for q in range(i, k + 1):
                del free[(q, j)]
            i = k + 1
    merged = True
    while merged:
        merged = False
        for a in blocks:
            for b in blocks:
                if a is not b and abs(a[0] - b[0]) < 1e-6 and abs(a[2] - b[2]) < 1e-6 and abs(a[3] - b[1]) < 1e-6:
                    a[3] = b[3]
                    blocks.remove(b)
                    merged = True
                    break
            if merged:
                break
    return pieces, [tuple(b) for b in blocks]


def _merge_runs(pieces, xs, ys, c):
    """Join hallway cells between crossings into one piece per stretch (a crossing stays its own piece)."""
    def crossing(p):
        return any(abs(p[0] - x) < 1e-6 for x in xs) and any(abs(p[1] - y) < 1e-6 for y in ys)
    out = [list(p) for p in pieces]
    merged = True
    while merged:
        merged = False
        for a in out:
            for b in out:
                if a is b or crossing(a) or crossing(b):
                    continue
                if abs(a[1] - b[1]) < 1e-6 and abs(a[3] - b[3]) < 1e-6 and abs(a[2] - b[0]) < 1e-6:
                    a[2] = b[2]
                elif abs(a[0] - b[0]) < 1e-6 and abs(a[2] - b[2]) < 1e-6 and abs(a[3] - b[1]) < 1e-6:
                    a[3] = b[3]
                else:
                    continue
                out.remove(b)
                merged = True
                break
            if merged:
                break
    return [tuple(p) for p in out]


def _kinds(rooms: list[PlanRoom], rng: np.random.Generator) -> list[PlanRoom]:
    """Living room the largest, kitchen beside it, then dining, family room, library, study, laundry,
    closets (the smallest), bathrooms (about one per four rooms), bedrooms the rest."""
    idx = [i for i, r in enumerate(rooms) if r.kind == ""]
    n = len(idx)
    kinds = {i: "bedroom" for i in idx}
    by_area = sorted(idx, key=lambda i: -rooms[i].area)
    living = by_area[0]
    kinds[living] = "living"

    def next_to(k: int, pool: list[int]) -> list[int]:
        return [i for i in pool if shared_edge(rooms[i].box, rooms[k].box)]

    pool = by_area[1:]
    kitchen = (next_to(living, pool) or pool or [None])[0]
    if kitchen is not None:
        kinds[kitchen] = "kitchen"
        pool.remove(kitchen)
    small = sorted(pool, key=lambda i: rooms[i].area)
    for i in [i for i in small if rooms[i].area < 7.5][: n // 8]:
        kinds[i] = "closet"
    rest = [i for i in small if kinds[i] == "bedroom"]
    for i in rest[: max(1, n // 4)]:
        kinds[i] = "bathroom"
    rest = [i for i in pool if kinds[i] == "bedroom"]  # largest first
    if kitchen is not None and n >= 7:
        near = next_to(kitchen, rest)
        if near:
            kinds[near[0]] = "dining"
            rest.remove(near[0])
    for kind, need in (("family", 10), ("library", 14), ("laundry", 9), ("study", 6)):
        if n >= need and len(rest) > 2:
            k = rest[int(rng.integers(min(len(rest), 4)))] if kind != "laundry" else rest[-1]
            kinds[k] = kind
            rest.remove(k)
    counts: dict[str, int] = {}
    out = []
    for i, r in enumerate(rooms):
        k = kinds.get(i, r.kind)
        counts[k] = counts.get(k, 0) + 1
        out.append(PlanRoom(f"{k}-{counts[k]}", k, tuple(round(v, 6) for v in r.box)))
    return out


@register_generator("mansion", (50.0, 1000.0),
                    "a large cluttered home: rings of long hallways, about 5-30 rooms, narrow doors", CATALOG_V2)
def mansion_plan(rng: np.random.Generator, area: float) -> Plan | None:
    w, d = _dims(rng, area, (1.2, 1.8))
    c = snap(rng.uniform(1.1, 1.5), 0.1)
    n_rooms = 5 + 22 * min(max((area - 50.0) / 950.0, 0.0), 1.0)  # 5 rooms at 50 m², about 30 at 1000 m²
    if area < 180.0:  # one hallway along the house; rooms close the loops
        xs, ys = [], [snap(d * rng.uniform(0.4, 0.6) - c / 2, 0.1)]
    else:
        nv = 2 if area < 350.0 else (3 if area < 650.0 else 4)
        nh = 2 if area < 650.0 else 3
        xs, ys = _lines(rng, w, nv, c), _lines(rng, d, nh, c)
        if xs is None or ys is None:
            return None
    pieces, blocks = _hallways(w, d, xs, ys, c)
    hall_area = sum((p[2] - p[0]) * (p[3] - p[1]) for p in pieces)
    target = 1.35 * (w * d - hall_area) / n_rooms * rng.uniform(0.9, 1.1)  # bsp overshoots the count by about a third
    leaves = [b for blk in blocks for b in bsp(rng, blk, target_area=target, min_side=2.2)]
    rooms = [PlanRoom("", "corridor", p) for p in pieces] + [PlanRoom("", "", b) for b in leaves]
    rooms = _kinds(rooms, rng)
    doors = connect(rng, rooms, wall_t=0.1, door_width=_door_width, n_loops=2 + int(area >= 90.0) + int(area // 250),
                    leaf_kinds=_LEAF, open_kinds=_OPEN)
    if doors is None:
        return None
    return Plan(tuple(rooms), tuple(doors), wall_thickness=0.1, wall_height=snap(rng.uniform(2.5, 2.9), 0.05))

