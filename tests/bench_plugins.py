"""Mappers that misbehave the way a machine does: a worker that dies, a disk that fills up.

Loaded by dotted path ("bench_plugins:Killer") by the bench tests, in their worker processes too.
"""

from __future__ import annotations

import os
import signal
from dataclasses import dataclass
from pathlib import Path

from topoeval.graph import TopoGraph
from topoeval.mappers import Mapper, MapperFrame
from topoeval.mappers.base import param


class _OneVertex(Mapper):
    """One vertex where the episode starts; `first_frame` is where a subclass misbehaves."""

    def __init__(self, params=None, **kw):
        super().__init__(params, **kw)
        self.first = None

    def update(self, frame: MapperFrame) -> None:
        if self.first is None:
            x, y, _, z = frame.planar()
            self.first_frame(x)
            self.first = {"id": 0, "position": [x, y, z], "t": frame.timestamp}

    def first_frame(self, x: float) -> None:
        pass

    def graph(self) -> TopoGraph:
        return TopoGraph.from_lists([self.first], [])


@dataclass(frozen=True)
class KillerParams:
    kill_if_start_x_below: float = param(float("inf"), "SIGKILL its own process on a first frame with x below this")


class Killer(_OneVertex):
    """One vertex at the start; kills the process it runs in when the episode starts left of a line."""

    name = "killer"
    description = "dies with SIGKILL on chosen episodes"
    Params = KillerParams

    def first_frame(self, x: float) -> None:
        if x < self.params.kill_if_start_x_below:
            os.kill(os.getpid(), signal.SIGKILL)


@dataclass(frozen=True)
class FillerParams:
    fill: str = param("", "a file to grow until the disk is full (once: a marker file beside it says it was done)")


class Filler(_OneVertex):
    """One vertex at the start; fills the disk holding `fill` on its first frame, the first time only."""

    name = "filler"
    description = "fills a disk"
    Params = FillerParams

    def first_frame(self, x: float) -> None:
        marker = Path(self.params.fill + ".done")
        if self.params.fill and not marker.exists():
            marker.touch()
            try:
                with open(self.params.fill, "wb") as fh:
                    while True:
                        fh.write(b"\0" * 65536)
                        fh.flush()
            except OSError:
                pass
