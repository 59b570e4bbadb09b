"""PRISM-TopoMap's graph.json.

``{"vertices": [{"pose_for_visualization": [x, y, theta], "descriptor": [...]}, ...],
"edges": [[[j, [dx, dy, dtheta]], ...] for each vertex i]}``: vertex i sits at its global pose
(metres, radians, in the method's odometry frame); ``edges[i]`` is vertex i's adjacency list, each
entry the neighbour's index and the relative pose from i to it (stored in both directions).
PRISM-TopoMap saves it inside a folder, next to each vertex's local grid; the folder may be given.
topoeval keeps a vertex's anchor time in an extension field ``"timestamp"`` (seconds) that
PRISM-TopoMap itself neither writes nor reads.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_write_text
from ..errors import FormatError, TopoevalError
from ..graph import TopoGraph
from . import GraphFormat, register
from ._jsonstream import read_object
from ._loss import warn_dropped_attributes
from .readers import ReaderInfo, declare, read_head

FILE_NAME = "graph.json"


def _sniff(head: bytes) -> bool:
    return head.lstrip()[:1] == b"{" and b'"pose_for_visualization"' in head


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def load_prism(path: str | os.PathLike) -> TopoGraph:
    """A PRISM-TopoMap graph.json (or the folder holding it) as a `TopoGraph`.

    Vertex ids are the indices 0..N-1; positions (x, y, 0); vertex attribute "theta" (rad) is the
    heading of the vertex's pose; edge weights are the planar lengths of the stored relative poses.
    """
    path = Path(path)
    if path.is_dir():
        path = path / FILE_NAME
    if not path.is_file():
        raise TopoevalError(f"{path}: PRISM-TopoMap graph file not found")
    source = str(path)
    poses: list[list[float]] = []
    times: list[float] = []
    adjacency: list[list[tuple[int, float]]] = []

    def vertex(item: Any) -> None:
        k = len(poses)
        p = item.get("pose_for_visualization") if isinstance(item, dict) else None
        if not (isinstance(p, list) and len(p) == 3 and all(_number(c) for c in p)):
            raise FormatError(f"{source}: vertex #{k} needs 'pose_for_visualization' [x, y, theta]")
        poses.append([float(c) for c in p])
        t = item.get("timestamp")
        if t is not None and not _number(t):
            raise FormatError(f"{source}: vertex #{k}: 'timestamp' must be a number")
        times.append(math.nan if t is None else float(t))

    def neighbours(item: Any) -> None:
        i = len(adjacency)
        if not isinstance(item, list):
            raise FormatError(f"{source}: edges[{i}] must be a list of [j, [dx, dy, dtheta]]")
        row = []
        for entry in item:
            if not (isinstance(entry, list) and len(entry) == 2 and isinstance(entry[0], int)
                    and not isinstance(entry[0], bool) and isinstance(entry[1], list) and len(entry[1]) == 3
                    and all(_number(c) for c in entry[1])):
                raise FormatError(f"{source}: edges[{i}] has an entry that is not [j, [dx, dy, dtheta]]: {entry!r:.80}")
            row.append((entry[0], math.hypot(entry[1][0], entry[1][1])))
        adjacency.append(row)

    header = read_object(path, {"vertices": vertex, "edges": neighbours})
    if "vertices" not in header["__keys__"]:
        raise FormatError(f"{source}: not a PRISM-TopoMap graph (no 'vertices')")
    n = len(poses)
    if len(adjacency) > n:
        raise FormatError(f"{source}: {len(adjacency)} adjacency lists for {n} vertices")
    edges, weights = [], []
    for i, row in enumerate(adjacency):
        for j, length in row:
            if not 0 <= j < n:
                raise FormatError(f"{source}: edges[{i}] refers to vertex {j}, outside 0..{n - 1}")
            if i < j or not any(k == i for k, _ in adjacency[j]):
                # each edge is listed from both ends: keep it once, from its lower end when it can
                edges.append((i, j))
                weights.append(length)
    a = np.array(poses, float).reshape(n, 3)
    pos = np.column_stack([a[:, :2], np.zeros(n)])
    meta = {"source": source, "source_format": "prism"}
    return TopoGraph(tuple(range(n)), pos, np.array(times, float).reshape(n), np.array(edges, np.int64).reshape(-1, 2),
                     np.array(weights, float), "estimate", tuple({"theta": float(t)} for t in a[:, 2]), (), meta)


def save_prism(graph: TopoGraph, path: Path) -> None:
    """Write graph.json (no descriptors: topoeval has none); relative poses from positions and "theta",
    anchor times in the extension field "timestamp". Other attributes and edge weights are dropped with a
    `LossWarning`."""
    import json

    warn_dropped_attributes(graph, path, "prism", kept=("theta",))
    n = graph.num_vertices
    theta = np.array([float(a.get("theta", 0.0)) for a in graph.vertex_attrs]) if n else np.zeros(0)
    adjacency: list[list] = [[] for _ in range(n)]
    for u, v in graph.edges.tolist():
        for a, b in ((u, v), (v, u)):
            d = graph.positions[b, :2] - graph.positions[a, :2]
            c, s = math.cos(theta[a]), math.sin(theta[a])
            rel = [c * d[0] + s * d[1], -s * d[0] + c * d[1], theta[b] - theta[a]]
            adjacency[a].append([b, [float(x) for x in rel]])
    vertices = [{"pose_for_visualization": [float(graph.positions[i, 0]), float(graph.positions[i, 1]), float(theta[i])]}
                for i in range(n)]
    for i, t in enumerate(graph.anchor_times.tolist()):
        if math.isfinite(t):
            vertices[i]["timestamp"] = t
    if path.is_dir():
        path = path / FILE_NAME
    atomic_write_text(path, json.dumps({"vertices": vertices, "edges": adjacency}) + "\n")


FORMAT = register(GraphFormat(
    name="prism", description="PRISM-TopoMap graph.json (vertices with pose_for_visualization, adjacency lists)",
    kind="file", sniff=_sniff, load=load_prism, save=save_prism,
))
declare(ReaderInfo(format="prism", sniff_folder=lambda p: (p / FILE_NAME).is_file()
                   and _sniff(read_head(p / FILE_NAME, 65536, "graph file"))))
