"""Furniture with real heights and shapes, built from boxes and cylinders.

Each builder draws one item in its local frame — footprint ``[0, w] x [0, d]`` metres, back against
``v = d`` (the wall side), floor at z = 0 — and returns ``(underside, height)``: the height of the lowest
part covering the whole footprint, and the top (see `SceneObject`). `FURNITURE` is the registry keyed
by name; `Local` turns the local frame into the world by quarter turns (no mirroring, so faces keep
their outward winding).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from .geometry import MeshBuilder


class Local:
    """Draws into a MeshBuilder through an item's local frame; `back` is the world side the item's back faces."""

    def __init__(self, mb: MeshBuilder, footprint: tuple[float, float, float, float], back: str, z0: float = 0.0):
        self.mb, self.fp, self.back, self.z0 = mb, footprint, back, z0
        self.records: list[tuple[str, tuple[float, float, float, float], str, float, float]] = []

    def record(self, kind: str, u0, v0, u1, v1, shape: str, underside: float, height: float) -> None:
        """Note a piece of a group (a chair of a dining set) with its own world footprint."""
        xa, ya = self._xy(u0, v0)
        xb, yb = self._xy(u1, v1)
        self.records.append((kind, (min(xa, xb), min(ya, yb), max(xa, xb), max(ya, yb)), shape, underside, height))

    def _xy(self, u: float, v: float) -> tuple[float, float]:
        x0, y0, x1, y1 = self.fp
        return {
            "n": (x0 + u, y0 + v), "s": (x1 - u, y1 - v),
            "e": (x0 + v, y1 - u), "w": (x1 - v, y0 + u),
        }[self.back]

    def box(self, u0, v0, z0, u1, v1, z1, color: str) -> None:
        xa, ya = self._xy(u0, v0)
        xb, yb = self._xy(u1, v1)
        self.mb.box((min(xa, xb), min(ya, yb), self.z0 + z0), (max(xa, xb), max(ya, yb), self.z0 + z1), color)

    def cylinder(self, u, v, r, z0, z1, color: str) -> None:
        x, y = self._xy(u, v)
        self.mb.cylinder(x, y, r, self.z0 + z0, self.z0 + z1, color)


Builder = Callable[[Local, float, float, np.random.Generator], tuple[float, float]]
FURNITURE: dict[str, tuple[Builder, str]] = {}


def register(name: str, shape: str = "box"):
    def deco(fn: Builder) -> Builder:
        FURNITURE[name] = (fn, shape)
        return fn
    return deco


def _legs(L: Local, w, d, inset, size, top_z, color="wood") -> None:
    for u in (inset, w - inset - size):
        for v in (inset, d - inset - size):
            L.box(u, v, 0.0, u + size, v + size, top_z, color)


@register("table")
def table(L: Local, w, d, rng):
    top = float(rng.uniform(0.72, 0.76))
    overhang = min(0.08, w / 6, d / 6)  # the top reaches past the legs: its whole footprint blocks a robot
    _legs(L, w, d, overhang, 0.05, top - 0.04)
    L.box(0, 0, top - 0.04, w, d, top, "light_wood")
    return top - 0.04, top


@register("coffee_table")
def coffee_table(L: Local, w, d, rng):
    _legs(L, w, d, 0.05, 0.04, 0.40)
    L.box(0, 0, 0.40, w, d, 0.44, "wood")
    return 0.40, 0.44


@register("round_table", shape="disk")
def round_table(L: Local, w, d, rng):
    r = min(w, d) / 2
    L.cylinder(w / 2, d / 2, 0.25, 0.0, 0.03, "metal")
    L.cylinder(w / 2, d / 2, 0.05, 0.03, 0.71, "metal")
    L.cylinder(w / 2, d / 2, r, 0.71, 0.75, "light_wood")
    return 0.71, 0.75


@register("chair")
def chair(L: Local, w, d, rng):
    seat = 0.45
    _legs(L, w, d, 0.02, 0.03, seat - 0.03, "metal")
    L.box(0, 0, seat - 0.03, w, d, seat, "fabric")
    L.box(0.02, d - 0.04, seat, w - 0.02, d - 0.01, 0.9, "fabric")
    return seat - 0.03, 0.9


@register("desk")
def desk(L: Local, w, d, rng):
    top = 0.75
    L.box(0, 0, top - 0.03, w, d, top, "light_wood")
    L.box(0.02, 0.05, 0, 0.05, d - 0.02, top - 0.03, "panel")  # side panels
    L.box(w - 0.05, 0.05, 0, w - 0.02, d - 0.02, top - 0.03, "panel")
    L.box(0.05, d - 0.05, 0.3, w - 0.05, d - 0.03, top - 0.03, "panel")  # modesty panel
    return top - 0.03, top


@register("bed")
def bed(L: Local, w, d, rng):
    _legs(L, w, d - 0.06, 0.03, 0.06, 0.1)
    L.box(0, 0, 0.1, w, d - 0.06, 0.32, "wood")  # frame
    L.box(0.03, 0.03, 0.32, w - 0.03, d - 0.09, 0.55, "bedding")  # mattress
    L.box(0, d - 0.06, 0.0, w, d, 1.0, "wood")  # headboard
    return 0.1, 1.0


@register("nightstand")
def nightstand(L: Local, w, d, rng):
    L.box(0, 0, 0.0, w, d, 0.55, "wood")
    return 0.0, 0.55


@register("sofa")
def sofa(L: Local, w, d, rng):
    _legs(L, w, d, 0.04, 0.05, 0.1, "dark")
    L.box(0, 0, 0.1, w, d, 0.42, "fabric")
    L.box(0, d - 0.2, 0.42, w, d, 0.85, "fabric")  # back
    L.box(0, 0, 0.42, 0.2, d - 0.2, 0.62, "fabric")  # arms
    L.box(w - 0.2, 0, 0.42, w, d - 0.2, 0.62, "fabric")
    return 0.1, 0.85


@register("tv_stand")
def tv_stand(L: Local, w, d, rng):
    _legs(L, w, d, 0.03, 0.04, 0.1, "metal")
    L.box(0, 0, 0.1, w, d, 0.5, "dark")
    L.box(w * 0.15, d / 2 - 0.03, 0.5, w * 0.85, d / 2 + 0.03, 1.15, "dark")  # screen
    return 0.1, 1.15


@register("shelf")
def shelf(L: Local, w, d, rng):
    h = float(rng.uniform(1.8, 2.0))
    L.box(0, 0, 0, 0.02, d, h, "wood")
    L.box(w - 0.02, 0, 0, w, d, h, "wood")
    L.box(0.02, d - 0.01, 0, w - 0.02, d, h, "wood")
    for z in np.linspace(0.05, h - 0.02, 6):
        L.box(0.02, 0, z, w - 0.02, d - 0.01, z + 0.02, "light_wood")
    return 0.05, h


@register("wardrobe")
def wardrobe(L: Local, w, d, rng):
    L.box(0, 0, 0, w, d, 2.1, "white")
    return 0.0, 2.1


@register("counter")
def counter(L: Local, w, d, rng):
    L.box(0, 0.07, 0, w, d, 0.1, "dark")  # toe kick, set back from the front
    L.box(0, 0.03, 0.1, w, d, 0.86, "white")
    L.box(0, 0, 0.86, w, d, 0.9, "stone")  # the worktop overhangs the cabinets
    L.box(0, d - 0.35, 1.45, w, d, 2.15, "white")  # wall cabinets, above any robot
    return 0.86, 2.15


@register("island")
def island(L: Local, w, d, rng):
    L.box(0, 0.3, 0, w, d, 0.9, "white")
    L.box(0, 0, 0.9, w, d, 0.94, "stone")  # breakfast overhang at 0.9 m: a 0.88 m robot fits under it
    return 0.9, 0.94


@register("fridge")
def fridge(L: Local, w, d, rng):
    L.box(0, 0, 0, w, d, 1.85, "white")
    return 0.0, 1.85


@register("toilet")
def toilet(L: Local, w, d, rng):
    L.box(0.03, 0, 0, w - 0.03, d - 0.18, 0.42, "white")
    L.box(0, d - 0.18, 0, w, d, 0.8, "white")
    return 0.42, 0.8


@register("vanity")
def vanity(L: Local, w, d, rng):
    L.box(0, 0.02, 0, w, d, 0.82, "wood")
    L.box(0, 0, 0.82, w, d, 0.86, "stone")
    L.box(0.1, d - 0.03, 1.2, w - 0.1, d, 1.9, "metal")  # mirror
    return 0.82, 1.9


@register("bathtub")
def bathtub(L: Local, w, d, rng):
    L.box(0, 0, 0, w, d, 0.55, "white")
    return 0.0, 0.55


@register("shower")
def shower(L: Local, w, d, rng):
    L.box(0, 0, 0, w, d, 0.08, "white")
    L.box(0, 0, 0.08, w, 0.01, 2.0, "metal")  # 1 cm glass, thinner than a map cell
    L.box(0, 0.01, 0.08, 0.01, d, 2.0, "metal")
    return 0.0, 2.0


@register("plant", shape="disk")
def plant(L: Local, w, d, rng):
    r = min(w, d) / 2
    L.cylinder(w / 2, d / 2, r * 0.6, 0.0, 0.4, "stone")
    L.cylinder(w / 2, d / 2, r, 0.4, float(rng.uniform(1.0, 1.5)), "plant")
    return 0.4, 1.5


@register("coat_rack", shape="disk")
def coat_rack(L: Local, w, d, rng):
    L.cylinder(w / 2, d / 2, 0.2, 0.0, 0.02, "dark")  # base below the band
    L.cylinder(w / 2, d / 2, 0.02, 0.02, 1.75, "dark")  # a pole thinner than a cell
    L.cylinder(w / 2, d / 2, min(w, d) / 2, 1.65, 1.75, "dark")
    return 1.65, 1.75


@register("wall_shelf")
def wall_shelf(L: Local, w, d, rng):
    L.box(0, 0, 1.0, w, d, 1.03, "light_wood")  # above the robot: not an obstacle
    return 1.0, 1.03


@register("filing_cabinet")
def filing_cabinet(L: Local, w, d, rng):
    L.box(0, 0, 0, w, d, 1.3, "metal")
    return 0.0, 1.3


@register("reception_desk")
def reception_desk(L: Local, w, d, rng):
    L.box(0, 0, 0, w, 0.05, 1.1, "wood")
    L.box(0, 0.05, 0.7, w, d, 0.74, "light_wood")
    L.box(0, 0.05, 0, 0.05, d, 0.7, "wood")
    L.box(w - 0.05, 0.05, 0, w, d, 0.7, "wood")
    return 0.7, 1.1


@register("bench")
def bench(L: Local, w, d, rng):
    _legs(L, w, d, 0.03, 0.05, 0.42, "metal")
    L.box(0, 0, 0.42, w, d, 0.46, "wood")
    return 0.42, 0.46


@register("printer")
def printer(L: Local, w, d, rng):
    L.box(0, 0, 0, w, d, 1.0, "panel")
    return 0.0, 1.0


# --- groups: several pieces drawn as one placed item --------------------------------------
class _Part(Local):
    """A sub-frame of a Local: a part's footprint [0, w] x [0, d] placed at (du, dv), turned 180° when `flip`."""

    def __init__(self, parent: Local, du: float, dv: float, w: float, d: float, flip: bool = False):
        self.parent, self.du, self.dv, self.w, self.d, self.flip = parent, du, dv, w, d, flip

    def box(self, u0, v0, z0, u1, v1, z1, color):
        if self.flip:
            u0, u1, v0, v1 = self.w - u1, self.w - u0, self.d - v1, self.d - v0
        self.parent.box(u0 + self.du, v0 + self.dv, z0, u1 + self.du, v1 + self.dv, z1, color)

    def cylinder(self, u, v, r, z0, z1, color):
        if self.flip:
            u, v = self.w - u, self.d - v
        self.parent.cylinder(u + self.du, v + self.dv, r, z0, z1, color)

    def record(self, kind, u0, v0, u1, v1, shape, underside, height):
        if self.flip:
            u0, u1, v0, v1 = self.w - u1, self.w - u0, self.d - v1, self.d - v0
        self.parent.record(kind, u0 + self.du, v0 + self.dv, u1 + self.du, v1 + self.dv, shape, underside, height)


def _piece(L: Local, kind: str, du: float, dv: float, w: float, d: float, rng, flip: bool = False) -> None:
    """Draw registered item `kind` as a piece of a group and record it."""
    fn, shape = FURNITURE[kind]
    part = _Part(L, du, dv, w, d, flip)
    under, top = fn(part, w, d, rng)
    part.record(kind, 0.0, 0.0, w, d, shape, under, top)


@register("dining_set")
def dining_set(L: Local, w, d, rng):
    """A table with chairs along its long sides, tucked 0.1 m under the top."""
    c = 0.45
    td = d - 2 * (c - 0.1)
    _piece(L, "table", 0.0, c - 0.1, w, td, rng)
    n = max(1, int((w - 0.2) // 0.6))
    for k in range(n):
        u = (w - n * 0.6) / 2 + k * 0.6 + 0.075
        _piece(L, "chair", u, 0.0, c, c, rng, flip=True)  # backrest away from the table
        _piece(L, "chair", u, d - c, c, c, rng)
    return float("nan"), 0.9


@register("desk_pod")
def desk_pod(L: Local, w, d, rng):
    """Two facing rows of desks split by a 1.2 m high, 4 cm thin partition, a chair at each desk."""
    dd, c = 0.75, 0.46
    mid = d / 2
    n = max(1, int(w // 1.4))
    dw = w / n
    for k in range(n):
        u = k * dw
        _piece(L, "desk", u, mid - dd, dw, dd, rng)  # back (modesty panel) to the partition
        _piece(L, "desk", u, mid, dw, dd, rng, flip=True)
        cu = u + dw / 2 - c / 2
        _piece(L, "chair", cu, mid - dd - c + 0.05, c, c, rng, flip=True)
        _piece(L, "chair", cu, mid + dd - 0.05, c, c, rng)
    L.box(0, mid - 0.02, 0, w, mid + 0.02, 1.2, "panel")
    L.record("partition", 0, mid - 0.02, w, mid + 0.02, "box", 0.0, 1.2)
    return float("nan"), 1.2
