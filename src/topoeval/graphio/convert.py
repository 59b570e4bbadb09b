"""Converting a system's output to another graph format, with the trajectory it holds as TUM."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import TopoevalError
from ..graph import Frame
from ..trajectory import write_tum
from . import detect_format, formats, load_graph, save_graph
from .readers import check_options, read_trajectory


@dataclass(frozen=True)
class Conversion:
    """What `convert_graph` read and wrote."""

    source: Path
    from_format: str
    output: Path | None = None
    to_format: str | None = None
    vertices: int = 0
    edges: int = 0
    trajectory_out: Path | None = None
    poses: int = 0
    meta: dict = field(default_factory=dict)


def convert_graph(
    source: str | os.PathLike,
    output: str | os.PathLike | None = None,
    *,
    from_format: str | None = None,
    to_format: str = "topoeval",
    options: dict[str, Any] | None = None,
    trajectory_out: str | os.PathLike | None = None,
    trajectory_options: dict[str, Any] | None = None,
    frame: Frame | None = None,
) -> Conversion:
    """Read `source` (format detected from its content unless given) and write the graph to `output`
    in `to_format`, and the file's trajectory to `trajectory_out` as TUM. `options` go to the reader,
    `trajectory_options` to the trajectory reader; `frame` overrides the graph's frame."""
    source = Path(source)
    if output is None and trajectory_out is None:
        raise TopoevalError("nothing to write: give an output graph file, a trajectory file, or both")
    fmt = from_format or detect_format(source)
    if fmt not in formats():
        raise TopoevalError(f"unknown graph format {fmt!r}; known: {', '.join(sorted(formats()))}")
    if to_format not in formats():
        raise TopoevalError(f"unknown graph format {to_format!r}; known: {', '.join(sorted(formats()))}")
    options = dict(options or {})
    check_options(fmt, options)
    if trajectory_options and trajectory_out is None:
        raise TopoevalError(f"option {', '.join(sorted(trajectory_options))} needs a trajectory file to write")
    result: dict[str, Any] = {"source": source, "from_format": fmt}
    if output is not None:
        graph = load_graph(source, fmt, **options)
        if frame is not None:
            graph = graph.replace(frame=frame)
        result.update(output=save_graph(graph, output, to_format), to_format=to_format,
                      vertices=graph.num_vertices, edges=graph.num_edges, meta=dict(graph.meta))
    if trajectory_out is not None:
        traj = read_trajectory(source, fmt, **(trajectory_options or {}))
        write_tum(traj, trajectory_out)
        result.update(trajectory_out=Path(trajectory_out), poses=len(traj))
    return Conversion(**result)


__all__ = ["Conversion", "convert_graph"]
