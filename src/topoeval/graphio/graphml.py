"""GraphML with vertex attributes x, y[, z][, t] (via networkx)."""

from __future__ import annotations

import io
from pathlib import Path

from .._io import atomic_write_bytes, read_bytes
from ..errors import FormatError
from ..graph import TopoGraph
from . import GraphFormat, register


def _sniff(head: bytes) -> bool:
    return b"<graphml" in head[:4096]


def _load(path: Path) -> TopoGraph:
    import networkx as nx
    from xml.etree.ElementTree import ParseError

    data = read_bytes(path, "graph file")
    try:
        g = nx.read_graphml(io.BytesIO(data))
    except (ParseError, nx.NetworkXError, ValueError, KeyError, LookupError) as err:  # LookupError: unknown encoding
        raise FormatError(f"{path}: malformed GraphML ({err})") from None
    _refuse_duplicate_ids(data, path)
    if g.is_directed():
        g = g.to_undirected()
    if g.is_multigraph():
        g = nx.Graph(g)
    return TopoGraph.from_networkx(g, source=str(path))


def _refuse_duplicate_ids(data: bytes, path: Path) -> None:
    """networkx merges <node> elements sharing an id (the later one wins); refuse them instead."""
    from xml.etree.ElementTree import fromstring

    seen: set[str] = set()
    for el in fromstring(data).iter():
        if el.tag.rsplit("}", 1)[-1] == "node":
            vid = el.get("id")
            if vid in seen:
                raise FormatError(f"{path}: duplicate vertex id {vid!r}")
            seen.add(vid)


def _save(graph: TopoGraph, path: Path) -> None:
    import networkx as nx

    g = graph.to_networkx()
    for _, data in g.nodes(data=True):
        for k, v in list(data.items()):
            if not isinstance(v, (str, int, float, bool)):
                data[k] = str(v)
    for _, _, data in g.edges(data=True):
        for k, v in list(data.items()):
            if not isinstance(v, (str, int, float, bool)):
                data[k] = str(v)
    buf = io.BytesIO()
    nx.write_graphml(g, buf)
    atomic_write_bytes(path, buf.getvalue())


FORMAT = register(GraphFormat(
    name="graphml", description="GraphML with node attributes x, y[, z][, t]",
    kind="file", sniff=_sniff, load=_load, save=_save,
))
