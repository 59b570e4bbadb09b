"""networkx node-link JSON: {"nodes": [{"id", "x", "y", "z"?, "t"?}], "links" | "edges": [{"source", "target"}]}."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from .._io import atomic_write_text
from ..errors import FormatError
from ..graph import TopoGraph
from . import GraphFormat, register
from .native import _default


def _matches(obj: Any) -> bool:
    return (isinstance(obj, dict) and isinstance(obj.get("nodes"), list)
            and ("links" in obj or "edges" in obj) and obj.get("format") is None)


def _is_id(value: Any) -> bool:
    return isinstance(value, (str, int, float)) and not isinstance(value, bool)


def _kind(value: Any) -> str:
    return {list: "a list", dict: "an object", bool: "true/false", type(None): "null"}.get(type(value), type(value).__name__)


def _from_json(obj: dict, source: str) -> TopoGraph:
    import networkx as nx

    links = obj.get("links", obj.get("edges"))
    if not isinstance(links, list):
        raise FormatError(f"{source}: node-link 'links'/'edges' must be a list")
    ids = set()
    for i, n in enumerate(obj["nodes"]):
        if not isinstance(n, dict) or "id" not in n:
            raise FormatError(f"{source}: node #{i} has no 'id'")
        vid = n["id"]
        if not _is_id(vid):
            raise FormatError(f"{source}: node #{i}: id must be a string or a number, not {_kind(vid)}")
        if vid in ids:  # networkx would merge the two, the later one winning
            raise FormatError(f"{source}: duplicate vertex id {vid!r} (node #{i})")
        ids.add(vid)
    for i, e in enumerate(links):
        if not isinstance(e, dict) or "source" not in e or "target" not in e:
            raise FormatError(f"{source}: link #{i} needs 'source' and 'target'")
        for end in (e["source"], e["target"]):
            if not _is_id(end):
                raise FormatError(f"{source}: link #{i}: 'source' and 'target' must be vertex ids (strings or "
                                  f"numbers), not {_kind(end)}")
            if end not in ids:
                raise FormatError(f"{source}: link #{i} refers to unknown vertex {end!r}")
    data = {"directed": False, "multigraph": False, "graph": obj.get("graph", {}), "nodes": obj["nodes"],
            "edges": links}
    g = nx.node_link_graph(data, directed=False, multigraph=False, edges="edges")
    return TopoGraph.from_networkx(g, source=source)


def _save(graph: TopoGraph, path: Path) -> None:
    import networkx as nx

    data = nx.node_link_data(graph.to_networkx(), edges="links")
    atomic_write_text(path, json.dumps(data, default=_default, indent=1) + "\n")


FORMAT = register(GraphFormat(
    name="node-link", description="networkx node-link JSON with node attributes x, y[, z][, t]",
    kind="json", matches=_matches, from_json=_from_json, save=_save,
))
