"""Mappers defined outside the package, as a user's own would be (loaded by dotted path)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from topoeval.graph import TopoGraph
from topoeval.mappers import Mapper, MapperFrame
from topoeval.mappers.base import param


@dataclass(frozen=True)
class BreadcrumbParams:
    spacing: float = param(1.0, "metres of travel between vertices")
    fail_if_start_x_below: float | None = param(None, "raise on the first frame when its x is below this")


class Breadcrumbs(Mapper):
    """A vertex every `spacing` metres at the pose in use, linked to the previous one."""

    name = "breadcrumbs"
    description = "a vertex per metre of travel, chained"
    Params = BreadcrumbParams

    def __init__(self, params=None, **kw):
        super().__init__(params, **kw)
        self.vertices: list[dict] = []
        self.last = None

    def update(self, frame: MapperFrame) -> None:
        x, y, _, z = frame.planar()
        limit = self.params.fail_if_start_x_below
        if not self.vertices and limit is not None and x < limit:
            raise RuntimeError(f"refusing a start at x = {x:.2f}")
        if self.last is None or np.hypot(x - self.last[0], y - self.last[1]) >= self.params.spacing:
            self.vertices.append({"id": len(self.vertices), "position": [x, y, z], "t": frame.timestamp})
            self.last = (x, y)

    def graph(self) -> TopoGraph:
        edges = [(i, i + 1) for i in range(len(self.vertices) - 1)]
        return TopoGraph.from_lists(self.vertices, edges)
