"""topoeval's own graph JSON, version 1 (schema: ``topoeval/schemas/graph-v1.schema.json``)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_write_text
from ..errors import FormatError
from ..graph import TopoGraph
from . import GraphFormat, register

FORMAT_TAG = "topoeval-graph"
VERSION = 1


def _matches(obj: Any) -> bool:
    return isinstance(obj, dict) and obj.get("format") == FORMAT_TAG


def _from_json(obj: dict, source: str) -> TopoGraph:
    version = obj.get("version")
    if version != VERSION:
        raise FormatError(f"{source}: topoeval-graph version {version!r} is not supported (this reader: {VERSION})")
    vertices = obj.get("vertices")
    edges = obj.get("edges", [])
    if not isinstance(vertices, list) or not isinstance(edges, list):
        raise FormatError(f"{source}: 'vertices' and 'edges' must be lists")
    for i, v in enumerate(vertices):
        if not isinstance(v, dict) or "id" not in v or "position" not in v:
            raise FormatError(f"{source}: vertex #{i} needs 'id' and 'position'")
        p = v["position"]
        if not isinstance(p, list) or len(p) not in (2, 3) or not all(isinstance(c, (int, float)) for c in p):
            raise FormatError(f"{source}: vertex {v['id']!r}: position must be [x, y] or [x, y, z] numbers")
    verts = [{"id": v["id"], "position": v["position"], "t": math.nan if v.get("t") is None else v["t"],
              "attributes": v.get("attributes", {})} for v in vertices]
    pairs = []
    eattrs = []
    for i, e in enumerate(edges):
        if isinstance(e, dict) and "u" in e and "v" in e:
            pairs.append((e["u"], e["v"], e.get("weight")))
            eattrs.append(e.get("attributes", {}))
        else:
            raise FormatError(f"{source}: edge #{i} needs 'u' and 'v'")
    meta = dict(obj.get("meta", {}))
    meta["source"] = source
    g = TopoGraph.from_lists(verts, pairs, frame=obj.get("frame", "estimate"), meta=meta)
    if eattrs and any(eattrs):
        # from_lists keeps edge order except for dropped duplicates/self-loops: map attributes by pair
        index = {vid: i for i, vid in enumerate(g.ids)}
        by_pair = {}
        for (u, v, _), a in zip(pairs, eattrs):
            key = tuple(sorted((index[u], index[v])))
            by_pair.setdefault(key, a)
        g = g.replace(edge_attrs=tuple(by_pair.get(tuple(e), {}) for e in g.edges.tolist()))
    return g


def to_dict(graph: TopoGraph) -> dict:
    vertices = []
    for i, vid in enumerate(graph.ids):
        v: dict = {"id": vid, "position": [float(c) for c in graph.positions[i]]}
        if math.isfinite(graph.anchor_times[i]):
            v["t"] = float(graph.anchor_times[i])
        if graph.vertex_attrs[i]:
            v["attributes"] = graph.vertex_attrs[i]
        vertices.append(v)
    edges = []
    for k, (u, w) in enumerate(graph.edges.tolist()):
        e: dict = {"u": graph.ids[u], "v": graph.ids[w]}
        if math.isfinite(graph.weights[k]):
            e["weight"] = float(graph.weights[k])
        if graph.edge_attrs[k]:
            e["attributes"] = graph.edge_attrs[k]
        edges.append(e)
    meta = {k: v for k, v in graph.meta.items() if k != "source" and not k.startswith("dropped_")}
    return {"format": FORMAT_TAG, "version": VERSION, "frame": graph.frame, "meta": meta,
            "vertices": vertices, "edges": edges}


def _default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _save(graph: TopoGraph, path: Path) -> None:
    atomic_write_text(path, json.dumps(to_dict(graph), default=_default, indent=1) + "\n")


FORMAT = register(GraphFormat(
    name="topoeval", description="topoeval graph JSON v1 ({'format': 'topoeval-graph', 'version': 1, ...})",
    kind="json", matches=_matches, from_json=_from_json, save=_save,
))
