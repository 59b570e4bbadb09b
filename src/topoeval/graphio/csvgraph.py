"""A graph as two CSV tables: ``nodes.csv`` (id, x, y[, z][, t], ...) and ``edges.csv`` (u, v[, weight], ...).

The nodes table is the graph file; its edges table lies next to it, named like it with "nodes"
replaced by "edges" (``nodes.csv`` -> ``edges.csv``, ``run3_nodes.csv`` -> ``run3_edges.csv``), or
is given explicitly. Columns are found by their header names; other columns become attributes.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from .._io import atomic_write_text, open_input
from ..errors import FormatError, TopoevalError
from ..graph import TopoGraph
from . import GraphFormat, register
from .readers import ReaderInfo, declare, read_head

NODE_COLUMNS = ("id", "x", "y")
EDGE_COLUMNS = ("u", "v")


def _header(head: bytes) -> list[str]:
    line = head.split(b"\n", 1)[0].decode("utf-8", errors="replace").lstrip("\ufeff")
    return [c.strip().lower() for c in line.split(",")]


def _sniff(head: bytes) -> bool:
    cols = _header(head)
    return tuple(cols[:3]) == NODE_COLUMNS or tuple(cols[:2]) == EDGE_COLUMNS


def edges_path(nodes: str | os.PathLike, *, writing: bool = False) -> Path:
    """Where the edges table of a nodes table lies: "nodes" in the name replaced by "edges"
    (run3_nodes.csv -> run3_edges.csv), else the name's stem + "_edges" (graph.csv ->
    graph_edges.csv; when reading and that is absent, an edges.csv beside it)."""
    nodes = Path(nodes)
    name = nodes.name
    k = name.lower().rfind("nodes")
    if k >= 0:
        return nodes.with_name(name[:k] + "edges" + name[k + 5:])
    own = nodes.with_name(f"{nodes.stem}_edges{nodes.suffix or '.csv'}")
    if writing or own.exists() or not nodes.with_name("edges.csv").exists():
        return own
    return nodes.with_name("edges.csv")


def _rows(path: Path, what: str) -> Iterator[tuple[int, list[str]]]:
    """(line number, stripped cells) of each non-blank row."""
    with open_input(path, what, "r", encoding="utf-8-sig", newline="") as fh:
        reader = csv.reader(fh)
        try:
            for row in reader:
                if any(c.strip() for c in row):
                    yield reader.line_num, [c.strip() for c in row]
        except UnicodeDecodeError:
            raise FormatError(f"{path}: {what} is not UTF-8 text") from None
        except csv.Error as err:
            raise FormatError(f"{path}:{reader.line_num}: malformed CSV ({err})") from None


def _cell(text: str) -> Any:
    """A free attribute cell: an int or float when it reads as one, else the text."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def _table(path: Path, what: str, required: tuple[str, ...]) -> Iterator[tuple[int, dict[str, str]]]:
    rows = _rows(path, what)
    try:
        _, header = next(rows)
    except StopIteration:
        raise FormatError(f"{path}: {what} is empty (expected a header {','.join(required)})") from None
    names = [h.lower() for h in header]
    if tuple(names[: len(required)]) != required or len(set(names)) != len(names):
        raise FormatError(f"{path}: {what} must start with the header {','.join(required)} (got {','.join(header)})")
    for lineno, row in rows:
        if len(row) != len(names):
            raise FormatError(f"{path}:{lineno}: {len(row)} columns, the header has {len(names)}")
        yield lineno, dict(zip(names, row))


def _float(path: Path, lineno: int, row: dict[str, str], key: str) -> float:
    try:
        v = float(row[key])
    except ValueError:
        raise FormatError(f"{path}:{lineno}: {key} is not a number: {row[key]!r}") from None
    if key != "t" and not math.isfinite(v):
        raise FormatError(f"{path}:{lineno}: {key} is not finite")
    return v


def load_csv(path: str | os.PathLike, *, edges: str | os.PathLike | None = None) -> TopoGraph:
    """A graph from a nodes table and its edges table (see the module docstring).

    Ids that all read as integers become ints. An empty t cell means no anchor time.
    """
    path = Path(path)
    if tuple(_header(read_head(path, 4096, "nodes table"))[:2]) == EDGE_COLUMNS:
        raise TopoevalError(f"{path}: this is an edges table (u, v); pass the nodes table (id, x, y) instead")
    ids, pos, times, attrs = [], [], [], []
    for lineno, row in _table(path, "nodes table", NODE_COLUMNS):
        if not row["id"]:
            raise FormatError(f"{path}:{lineno}: empty id")
        ids.append(row["id"])
        pos.append([_float(path, lineno, row, k) if k in row else 0.0 for k in ("x", "y", "z")])
        times.append(_float(path, lineno, row, "t") if row.get("t") else math.nan)
        attrs.append({k: _cell(v) for k, v in row.items() if k not in ("id", "x", "y", "z", "t") and v != ""})
    as_int = bool(ids) and all(_is_int(i) for i in ids)
    key = {i: (int(i) if as_int else i) for i in ids}
    index = {key[i]: k for k, i in enumerate(ids)}
    if len(index) != len(ids):
        raise FormatError(f"{path}: a vertex id occurs twice")
    epath = Path(edges) if edges is not None else edges_path(path)
    pairs, weights, eattrs = [], [], []
    for lineno, row in _table(epath, "edges table", EDGE_COLUMNS):
        ends = []
        for end in ("u", "v"):
            k = int(row[end]) if as_int and _is_int(row[end]) else row[end]
            if k not in index:
                raise FormatError(f"{epath}:{lineno}: edge refers to unknown vertex {row[end]!r}")
            ends.append(index[k])
        pairs.append(ends)
        weights.append(_float(epath, lineno, row, "weight") if row.get("weight") else math.nan)
        eattrs.append({k: _cell(v) for k, v in row.items() if k not in ("u", "v", "weight") and v != ""})
    meta = {"source": str(path), "source_format": "csv", "edges_table": str(epath)}
    return TopoGraph(tuple(key[i] for i in ids), np.array(pos, float).reshape(-1, 3), np.array(times, float),
                     np.array(pairs, np.int64).reshape(-1, 2), np.array(weights, float), "estimate", tuple(attrs),
                     tuple(eattrs), meta)


def _is_int(text: str) -> bool:
    t = text[1:] if text[:1] in "+-" else text
    return t.isdigit()


def _scalar(v: Any) -> Any:
    return v if isinstance(v, (str, int, float, bool)) else json.dumps(v, default=str)


def _write(path: Path, header: list[str], rows: Iterator[list[Any]]) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    atomic_write_text(path, buf.getvalue())


def save_csv(graph: TopoGraph, path: Path) -> None:
    """Write the nodes table at `path` and the edges table next to it (see `edges_path`)."""
    path = Path(path)
    has_t = bool(np.any(np.isfinite(graph.anchor_times)))
    vkeys = sorted({k for a in graph.vertex_attrs for k in a} - {"id", "x", "y", "z", "t"})
    ekeys = sorted({k for a in graph.edge_attrs for k in a} - {"u", "v", "weight"})
    has_w = bool(np.any(np.isfinite(graph.weights)))

    def nodes() -> Iterator[list[Any]]:
        for i, vid in enumerate(graph.ids):
            t = graph.anchor_times[i]
            row = [vid, *(repr(float(c)) for c in graph.positions[i])]
            row += [repr(float(t)) if math.isfinite(t) else ""] if has_t else []
            yield row + [_scalar(graph.vertex_attrs[i].get(k, "")) for k in vkeys]

    def edge_rows() -> Iterator[list[Any]]:
        for k, (u, v) in enumerate(graph.edges.tolist()):
            w = graph.weights[k]
            row = [graph.ids[u], graph.ids[v]] + ([repr(float(w)) if math.isfinite(w) else ""] if has_w else [])
            yield row + [_scalar(graph.edge_attrs[k].get(key, "")) for key in ekeys]

    _write(path, ["id", "x", "y", "z"] + (["t"] if has_t else []) + vkeys, nodes())
    _write(edges_path(path, writing=True), ["u", "v"] + (["weight"] if has_w else []) + ekeys, edge_rows())


FORMAT = register(GraphFormat(
    name="csv", description="NAME.csv (id,x,y[,z][,t]) with NAME_edges.csv (u,v[,weight]) next to it (nodes.csv: edges.csv)",
    kind="file", sniff=_sniff, load=load_csv, save=save_csv,
))
declare(ReaderInfo(format="csv", options=("edges",)))
