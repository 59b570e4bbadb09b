"""Matterport3D simulator connectivity graphs (the R2R navigation graph, ``<scan>_connectivity.json``).

A JSON list of viewpoints: ``{"image_id", "pose": 16 numbers (row-major 4x4 camera-to-world, metres,
z up), "included": bool, "visible": [...], "unobstructed": [bool per viewpoint], "height": camera
height above the floor}``. ``unobstructed[j]`` of viewpoint i is the edge i-j. Viewpoints that are
not included are dropped with their edges. The poses are the scan's true ones: frame ground_truth.
"""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .._io import atomic_write_text
from ..errors import FormatError, TopoevalError
from ..graph import TopoGraph
from ._loss import LossWarning, warn_dropped_attributes, warn_dropped_times
from . import GraphFormat, register
from ._jsonstream import read_array
from .readers import ReaderInfo, declare

Position = Literal["floor", "camera"]
RIGID_TOLERANCE = 1e-3


def _sniff(head: bytes) -> bool:
    text = head.lstrip()
    return text[:1] == b"[" and b'"image_id"' in head and b'"unobstructed"' in head


def _is_bool_list(v: Any, n: int | None = None) -> bool:
    return isinstance(v, list) and all(isinstance(b, bool) for b in v) and (n is None or len(v) == n)


def rigid_pose(values: Any, *, source: str = "", what: str = "pose") -> np.ndarray:
    """16 numbers (row-major) -> a (4, 4) rigid transform, or `FormatError` when it is not one."""
    where = f"{source}: " if source else ""
    if not (isinstance(values, list) and len(values) == 16
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)):
        raise FormatError(f"{where}{what} must be 16 numbers (a row-major 4x4 matrix)")
    m = np.array(values, float).reshape(4, 4)
    if not np.all(np.isfinite(m)):
        raise FormatError(f"{where}{what} has a NaN or infinite entry")
    r = m[:3, :3]
    if (not np.allclose(m[3], [0, 0, 0, 1], atol=RIGID_TOLERANCE)
            or not np.allclose(r @ r.T, np.eye(3), atol=RIGID_TOLERANCE)
            or abs(np.linalg.det(r) - 1.0) > RIGID_TOLERANCE):
        raise FormatError(f"{where}{what} is not a rigid transform (rotation not orthonormal, or last row not 0 0 0 1)")
    return m


def load_mp3d(path: str | os.PathLike, *, position: Position = "floor") -> TopoGraph:
    """A Matterport3D connectivity JSON as a `TopoGraph` of its included viewpoints.

    Vertex ids are the image_ids; `position="floor"` places each vertex on the floor below the
    camera (camera z minus "height"), `"camera"` at the camera itself. Vertex attribute "height"
    keeps the camera height (metres).
    """
    path = Path(path)
    source = str(path)
    if position not in ("floor", "camera"):
        raise TopoevalError(f"position must be 'floor' or 'camera', got {position!r}")
    ids: list[str] = []
    included: list[bool] = []
    pos: list[np.ndarray] = []
    heights: list[float] = []
    rows: list[np.ndarray] = []

    def viewpoint(item: Any) -> None:
        k = len(ids)
        if not isinstance(item, dict) or not isinstance(item.get("image_id"), str):
            raise FormatError(f"{source}: viewpoint #{k} needs a string 'image_id'")
        vid = item["image_id"]
        m = rigid_pose(item.get("pose"), source=source, what=f"viewpoint {vid!r}: pose")
        height = item.get("height", 0.0)
        if not isinstance(height, (int, float)) or isinstance(height, bool) or not np.isfinite(height):
            raise FormatError(f"{source}: viewpoint {vid!r}: height must be a number")
        if not isinstance(item.get("included", True), bool) or not _is_bool_list(item.get("unobstructed")):
            raise FormatError(f"{source}: viewpoint {vid!r} needs 'included' (bool) and 'unobstructed' (booleans)")
        p = m[:3, 3].copy()
        if position == "floor":
            p[2] -= float(height)
        ids.append(vid)
        included.append(item.get("included", True))
        pos.append(p)
        heights.append(float(height))
        rows.append(np.array(item["unobstructed"], bool))

    read_array(path, viewpoint)
    n = len(ids)
    if len(set(ids)) != n:
        seen: set = set()
        dup = next(i for i in ids if i in seen or seen.add(i))  # type: ignore[func-returns-value]
        raise FormatError(f"{source}: duplicate vertex id {dup!r} (an image_id occurs twice)")
    for vid, row in zip(ids, rows):
        if len(row) != n:
            raise FormatError(f"{source}: viewpoint {vid!r}: 'unobstructed' has {len(row)} entries, not one per viewpoint ({n})")
    keep = np.array(included, bool)
    sel = np.flatnonzero(keep)
    linked = np.array(rows, bool).reshape(n, n)[np.ix_(sel, sel)]
    linked |= linked.T  # an edge listed from either end
    edges = np.argwhere(np.triu(linked, k=1))
    meta = {"source": source, "source_format": "mp3d", "position": position, "excluded_viewpoints": int(n - len(sel))}
    return TopoGraph(tuple(ids[i] for i in sel), np.array(pos, float).reshape(-1, 3)[sel], np.full(len(sel), np.nan),
                     edges.astype(np.int64).reshape(-1, 2), np.full(len(edges), np.nan), "ground_truth",
                     tuple({"height": heights[i]} for i in sel), (), meta)


def save_mp3d(graph: TopoGraph, path: Path) -> None:
    """Write a connectivity JSON: one viewpoint per vertex (identity rotation), every edge unobstructed.

    The format holds ground-truth poses only: a graph in the estimate frame is written with a
    `LossWarning` (its positions are read back as ground truth), anchor times, other attributes and edge weights are dropped with one."""
    if graph.frame != "ground_truth" and graph.num_vertices:
        warnings.warn(f"{path}: mp3d holds ground-truth poses, but this graph is in the method's estimate frame: its "
                      f"positions are written as they are and read back as ground truth, where they need not lie on "
                      f"the scene's map (convert with --frame ground_truth to say they are)", LossWarning, stacklevel=2)
    warn_dropped_times(graph, path, "mp3d")
    warn_dropped_attributes(graph, path, "mp3d", kept=("height",))
    n = graph.num_vertices
    adj = np.zeros((n, n), bool)
    adj[graph.edges[:, 0], graph.edges[:, 1]] = True
    adj |= adj.T
    out = []
    for i, vid in enumerate(graph.ids):
        h = float(graph.vertex_attrs[i].get("height", 0.0))
        m = np.eye(4)
        m[:3, 3] = graph.positions[i] + [0.0, 0.0, h]
        out.append({"image_id": str(vid), "pose": [float(v) for v in m.reshape(-1)], "included": True,
                    "visible": adj[i].tolist(), "unobstructed": adj[i].tolist(), "height": h})
    atomic_write_text(path, json.dumps(out) + "\n")


FORMAT = register(GraphFormat(
    name="mp3d", description="Matterport3D simulator connectivity JSON (R2R navigation graph)",
    kind="file", sniff=_sniff, load=load_mp3d, save=save_mp3d,
))
declare(ReaderInfo(format="mp3d", options=("position",)))
