"""Hydra 3D scene graphs saved by spark_dsg (JSON, or spark_dsg's binary).

The graph is the places layer: each place is a free-space point (position, distance to the nearest
obstacle), each place-place edge a free-space link. Optionally, the room layer's links join the two
nearest places of adjacent rooms, as the paper counted them for Hydra. The agent layer (the
robot's pose graph) is the file's trajectory.

spark_dsg (``pip install 'topoeval[hydra]'``) reads the file when it is installed. Files it refuses
(earlier encodings had inter-layer edges it no longer accepts, e.g. duplicates) and installs
without it are read straight from the JSON, streamed, with a warning. The agent layer is always read
from the JSON: spark_dsg drops the node-level timestamps of the earlier encoding.
"""

from __future__ import annotations

import math
import os
import shutil
import sys
import tempfile
import warnings
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, Literal

import numpy as np

from ..errors import FormatError, TopoevalError
from ..graph import TopoGraph
from ..trajectory import Trajectory
from . import GraphFormat, register
from ._jsonstream import read_object
from .readers import ReaderInfo, ReadWarning, declare, read_head

Backend = Literal["auto", "spark_dsg", "json"]

# spark_dsg's default layer ids, used when a file names none
_LAYER_IDS = {"AGENTS": 2, "PLACES": 3, "ROOMS": 4}
_SYMBOL_BITS = 56
_BINARY_TAG = b"SPARK_DSG"
_JSON_HINTS = (b'"SPARK_DSG_header"', b'NodeAttributes"', b'"EdgeAttributes"', b'"mesh_layer_id"',
               b'"layer_ids"', b'"layer_keys"')
_INSTALL = "pip install 'topoeval[hydra]'"


def _is_binary(head: bytes) -> bool:
    return head[5:14] == _BINARY_TAG


def _sniff(head: bytes) -> bool:
    if _is_binary(head):
        return True
    text = head.lstrip()
    return text[:1] == b"{" and b'"directed"' in head and any(h in head for h in _JSON_HINTS)


def symbol(node_id: int) -> str:
    """spark_dsg's name of a node id: category letter and index, e.g. 'p(6)'."""
    cat = (node_id >> _SYMBOL_BITS) & 0xFF
    idx = node_id & ((1 << _SYMBOL_BITS) - 1)
    return f"{chr(cat) if 32 < cat < 127 else cat}({idx})"


@dataclass
class _Layers:
    """What the graph needs from a scene graph, whichever reader filled it."""

    places: dict[int, tuple[list[float], float, float]] = field(default_factory=dict)  # id -> pos, distance, t
    place_edges: list[tuple[int, int, float]] = field(default_factory=list)
    rooms: dict[int, list[float]] = field(default_factory=dict)
    room_edges: list[tuple[int, int]] = field(default_factory=list)
    room_places: dict[int, set[int]] = field(default_factory=dict)
    skipped_edges: int = 0


# --- spark_dsg ---------------------------------------------------------------------------------
def _spark_dsg():
    try:
        import spark_dsg
    except ImportError as err:
        raise TopoevalError(f"reading Hydra scene graphs with spark_dsg needs it installed ({_INSTALL})") from err
    return spark_dsg


@contextmanager
def _named_for_spark(path: Path, binary: bool) -> Iterator[Path]:
    """spark_dsg picks its decoder by file suffix; give it a name that matches the content."""
    with tempfile.TemporaryDirectory(prefix="topoeval-dsg-") as tmp:
        link = Path(tmp) / ("graph.sparkdsg" if binary else "graph.json")
        try:
            os.symlink(path.resolve(), link)
        except OSError:
            shutil.copyfile(path, link)
        yield link


@contextmanager
def _stdout_as_warnings(path: Path) -> Iterator[None]:
    """spark_dsg prints its warnings on the process's stdout; pass them on as Python warnings."""
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no stdout to borrow (a detached process): let spark_dsg print nowhere
        yield
        return
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 1)
        try:
            yield
        finally:
            os.dup2(saved, 1)
            os.close(saved)
            tmp.seek(0)
            for line in tmp.read().decode("utf-8", errors="replace").splitlines():
                if line.strip():
                    warnings.warn(f"{path}: {line.strip()}", ReadWarning, stacklevel=4)


def _load_spark(path: Path, binary: bool):
    dsg = _spark_dsg()
    with _named_for_spark(path, binary) as link, _stdout_as_warnings(path):
        return dsg.DynamicSceneGraph.load(str(link))


def _layers_from_spark(g) -> _Layers:
    dsg = _spark_dsg()
    out = _Layers()
    key = g.get_layer_key("PLACES")
    if key is None:
        return out
    places = g.get_layer(key.layer, key.partition)
    for node in places.nodes:
        a = node.attributes
        t = float(a.last_update_time_ns) * 1e-9 if a.last_update_time_ns else math.nan
        d = float(a.distance) if isinstance(a, dsg.PlaceNodeAttributes) else math.nan
        out.places[node.id.value] = ([float(c) for c in a.position], d, t)
    for e in places.edges:
        out.place_edges.append((e.source, e.target, float(e.info.weight) if e.info.weighted else math.nan))
    rkey = g.get_layer_key("ROOMS")
    if rkey is not None and g.has_layer(rkey.layer, rkey.partition):
        rooms = g.get_layer(rkey.layer, rkey.partition)
        for node in rooms.nodes:
            out.rooms[node.id.value] = [float(c) for c in node.attributes.position]
            out.room_places[node.id.value] = {c for c in node.children() if c in out.places}
        out.room_edges = [(e.source, e.target) for e in rooms.edges]
    return out


# --- straight from the JSON --------------------------------------------------------------------
class _JsonNodes:
    """Collects the few fields of each node that the graph and the trajectory need."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.count = 0
        self.nodes: dict[int, dict[str, Any]] = {}
        self.edges: list[tuple[int, int, float]] = []

    def node(self, item: Any) -> None:
        k = self.count
        self.count += 1
        if not isinstance(item, dict) or not _is_node_id(item.get("id")) or not isinstance(item.get("layer"), int):
            raise FormatError(f"{self.source}: node #{k} needs an id (0 .. 2^64 - 1) and an integer 'layer'")
        a = item.get("attributes")
        if not isinstance(a, dict):
            raise FormatError(f"{self.source}: node {symbol(item['id'])} has no 'attributes' object")
        kind = a.get("type")
        if kind not in ("PlaceNodeAttributes", "RoomNodeAttributes", "AgentNodeAttributes"):
            self.nodes[item["id"]] = {"layer": item["layer"], "kind": kind}
            return
        pos = a.get("position")
        if not (isinstance(pos, list) and len(pos) == 3 and all(_is_number(c) for c in pos)):
            raise FormatError(f"{self.source}: node {symbol(item['id'])} needs a 'position' of 3 numbers")
        partition = item.get("partition", item.get("prefix", 0))
        rec: dict[str, Any] = {"layer": item["layer"], "partition": partition, "kind": kind,
                               "position": [float(c) for c in pos]}
        if kind == "PlaceNodeAttributes":
            rec["distance"] = _number(a.get("distance", math.nan), self.source, "distance")
            t = a.get("last_update_time_ns")
            rec["t"] = _number(t, self.source, "last_update_time_ns") * 1e-9 if t else math.nan
        elif kind == "AgentNodeAttributes":
            q = a.get("world_R_body", {"w": 1.0, "x": 0.0, "y": 0.0, "z": 0.0})
            if not (isinstance(q, dict) and all(_is_number(q.get(c)) for c in "wxyz")):
                raise FormatError(f"{self.source}: agent node {symbol(item['id'])} has a malformed 'world_R_body'")
            rec["quat"] = [float(q["x"]), float(q["y"]), float(q["z"]), float(q["w"])]
            # the current encoding keeps the time in the attributes, the earlier one on the node
            stamp = a.get("timestamp") or item.get("timestamp", 0)
            rec["stamp_ns"] = _number(stamp, self.source, "timestamp")
        self.nodes[item["id"]] = rec

    def edge(self, item: Any) -> None:
        if not (isinstance(item, dict) and _is_node_id(item.get("source")) and _is_node_id(item.get("target"))):
            raise FormatError(f"{self.source}: edge #{len(self.edges)} needs node ids 'source' and 'target'")
        info = item.get("info") if isinstance(item.get("info"), dict) else {}
        w = info.get("weight") if info.get("weighted", True) else None
        self.edges.append((item["source"], item["target"], float(w) if _is_number(w) else math.nan))


def _is_node_id(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and 0 <= v < 1 << 64


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _number(v: Any, source: str, what: str) -> float:
    if not _is_number(v):
        raise FormatError(f"{source}: {what} must be a number, got {v!r}")
    return float(v)


def _layer_id(header: dict[str, Any], name: str) -> int:
    names = header.get("layer_names")
    if isinstance(names, dict) and name in names:
        v = names[name]
        v = v.get("layer") if isinstance(v, dict) else v
        if isinstance(v, int):
            return v
    return _LAYER_IDS[name]


def _read_json(path: Path) -> tuple[_JsonNodes, dict[str, Any]]:
    nodes = _JsonNodes(str(path))
    header = read_object(path, {"nodes": nodes.node, "edges": nodes.edge}, skip={"mesh", "mesh_edges"})
    if "nodes" not in header["__keys__"]:
        raise FormatError(f"{path}: not a spark_dsg scene graph (no 'nodes')")
    return nodes, header


def _layers_from_json(nodes: _JsonNodes, header: dict[str, Any]) -> _Layers:
    out = _Layers()
    places_layer, rooms_layer = _layer_id(header, "PLACES"), _layer_id(header, "ROOMS")
    for nid, rec in nodes.nodes.items():
        if rec["kind"] == "PlaceNodeAttributes" and rec["layer"] == places_layer and not rec["partition"]:
            out.places[nid] = (rec["position"], rec["distance"], rec["t"])
        elif rec["kind"] == "RoomNodeAttributes" and rec["layer"] == rooms_layer:
            out.rooms[nid] = rec["position"]
            out.room_places[nid] = set()
    seen: set[tuple[int, int]] = set()
    for s, t, w in nodes.edges:
        if s not in nodes.nodes or t not in nodes.nodes:
            out.skipped_edges += 1
        elif s in out.places and t in out.places:
            out.place_edges.append((s, t, w))
        elif s in out.rooms and t in out.rooms:
            key = (min(s, t), max(s, t))
            if key not in seen and s != t:
                seen.add(key)
                out.room_edges.append(key)
        elif s in out.rooms and t in out.places:
            out.room_places[s].add(t)
        elif t in out.rooms and s in out.places:
            out.room_places[t].add(s)
    return out


# --- the graph ---------------------------------------------------------------------------------
def _room_links(layers: _Layers, index: dict[int, int], pos: np.ndarray,
                existing: set[tuple[int, int]]) -> tuple[list[tuple[int, int]], int]:
    """For each pair of adjacent rooms, the nearest pair of their places (when not linked yet)."""
    from scipy.spatial import cKDTree

    links, unlinked = [], 0
    for a, b in layers.room_edges:
        pa = sorted(index[p] for p in layers.room_places.get(a, ()))
        pb = sorted(index[p] for p in layers.room_places.get(b, ()))
        if not pa or not pb:
            unlinked += 1
            continue
        dist, nearest = cKDTree(pos[pa]).query(pos[pb])
        j = int(np.argmin(dist))
        key = (min(pa[int(nearest[j])], pb[j]), max(pa[int(nearest[j])], pb[j]))
        if key not in existing:
            existing.add(key)
            links.append(key)
    return links, unlinked


def _graph(layers: _Layers, source: str, with_room_links: bool, backend: str) -> TopoGraph:
    ids = list(layers.places)
    index = {nid: i for i, nid in enumerate(ids)}
    n = len(ids)
    pos = np.array([layers.places[i][0] for i in ids], float).reshape(n, 3)
    times = np.array([layers.places[i][2] for i in ids], float)
    vattrs = tuple({"distance": layers.places[i][1]} if math.isfinite(layers.places[i][1]) else {} for i in ids)
    edges = [(index[s], index[t]) for s, t, _ in layers.place_edges]
    weights = [w for _, _, w in layers.place_edges]
    existing = {(min(u, v), max(u, v)) for u, v in edges}
    eattrs: list[dict] = [{} for _ in edges]
    meta: dict[str, Any] = {"source": source, "source_format": "hydra", "layer": "places", "reader": backend,
                            "place_edges": len(edges)}
    if with_room_links:
        links, unlinked = _room_links(layers, index, pos, existing)
        edges += links
        weights += [math.nan] * len(links)
        eattrs += [{"kind": "room_link"} for _ in links]
        meta["room_links"] = len(links)
        if unlinked:
            meta["room_edges_without_places"] = unlinked
    if layers.skipped_edges:
        meta["skipped_edges"] = layers.skipped_edges
    return TopoGraph(tuple(symbol(i) for i in ids), pos, times, np.array(edges, np.int64).reshape(-1, 2),
                     np.array(weights, float), "estimate", vattrs, tuple(eattrs) if with_room_links else (), meta)


def load_hydra(path: str | os.PathLike, *, with_room_links: bool = False, backend: Backend = "auto") -> TopoGraph:
    """The places layer of a Hydra scene graph as a `TopoGraph`.

    Vertex ids are spark_dsg's node names ('p(6)'); positions (N, 3) in metres in Hydra's world
    frame; anchor times from each place's last update (seconds); vertex attribute "distance" is the
    free-space radius (metres); edge weights are Hydra's own. `with_room_links` adds, for each room-room edge, an edge between the
    nearest places of the two rooms (edge attribute kind="room_link"). `backend`: "spark_dsg",
    "json" (read the JSON directly), or "auto" (spark_dsg when installed and willing, else JSON).
    """
    path = Path(path)
    binary = _is_binary(read_head(path, 64, "scene graph"))
    if backend not in ("auto", "spark_dsg", "json"):
        raise TopoevalError(f"unknown Hydra reader backend {backend!r} (auto, spark_dsg or json)")
    if binary and backend == "json":
        raise TopoevalError(f"{path}: a binary spark_dsg file cannot be read as JSON")
    if backend == "auto" and not binary:
        try:
            import spark_dsg  # noqa: F401
        except ImportError:
            warnings.warn(f"{path}: spark_dsg is not installed; reading the scene graph's JSON directly "
                          f"({_INSTALL})", ReadWarning, stacklevel=2)
            backend = "json"
    if backend != "json":
        try:
            g = _load_spark(path, binary)
        except (RuntimeError, ValueError, IndexError) as err:
            msg = str(err).splitlines()[0] if str(err) else type(err).__name__
            if binary or backend == "spark_dsg" or "parse_error" in msg:
                raise FormatError(f"{path}: spark_dsg cannot load this scene graph ({msg})") from None
            warnings.warn(f"{path}: spark_dsg refuses this file ({msg}); reading its JSON directly",
                          ReadWarning, stacklevel=2)
        else:
            return _graph(_layers_from_spark(g), str(path), with_room_links, "spark_dsg")
    nodes, header = _read_json(path)
    return _graph(_layers_from_json(nodes, header), str(path), with_room_links, "json")


# --- the agent layer ---------------------------------------------------------------------------
def _agent_poses_spark(path: Path) -> dict[int, list[tuple[float, list[float], list[float]]]]:
    g = _load_spark(path, binary=True)
    key = g.get_layer_key("AGENTS")
    agents_layer = key.layer if key is not None else _LAYER_IDS["AGENTS"]
    out: dict[int, list] = {}
    for layer in g.layer_partitions:
        if layer.key.layer != agents_layer:
            continue
        for node in layer.nodes:
            a = node.attributes
            q = a.world_R_body
            out.setdefault(layer.key.partition, []).append(
                (a.timestamp.total_seconds(), [float(c) for c in a.position], [q.x, q.y, q.z, q.w]))
    return out


def read_hydra_trajectory(path: str | os.PathLike, *, agent: str | None = None) -> Trajectory:
    """The agent layer of a Hydra scene graph as a trajectory (timestamps in seconds).

    `agent`: the agent's prefix letter (e.g. 'a') when the file holds several robots.
    """
    path = Path(path)
    if _is_binary(read_head(path, 64, "scene graph")):
        by_agent = _agent_poses_spark(path)
    else:
        nodes, header = _read_json(path)
        agents_layer = _layer_id(header, "AGENTS")
        by_agent = {}
        for rec in nodes.nodes.values():
            if rec["kind"] == "AgentNodeAttributes" and rec["layer"] == agents_layer:
                by_agent.setdefault(rec["partition"], []).append((rec["stamp_ns"] * 1e-9, rec["position"], rec["quat"]))
    names = {(chr(k) if isinstance(k, int) and 32 < k < 127 else str(k)): k for k in by_agent}
    if not by_agent:
        raise FormatError(f"{path}: the scene graph has no agent poses")
    if agent is None:
        if len(by_agent) > 1:
            raise TopoevalError(f"{path}: the scene graph holds several agents ({', '.join(sorted(names))}); choose one")
        poses = next(iter(by_agent.values()))
    elif agent in names:
        poses = by_agent[names[agent]]
    else:
        raise TopoevalError(f"{path}: no agent {agent!r} in the scene graph (agents: {', '.join(sorted(names))})")
    poses.sort(key=lambda p: p[0])
    t = np.array([p[0] for p in poses], float)
    if len(t) > 1 and (not np.all(np.isfinite(t)) or np.all(t == t[0])):
        raise FormatError(f"{path}: the agent poses carry no timestamps")
    keep = np.concatenate([[True], np.diff(t) > 0]) if len(t) else np.zeros(0, bool)
    if not np.all(keep):
        warnings.warn(f"{path}: dropped {int(np.sum(~keep))} agent poses with a repeated timestamp",
                      ReadWarning, stacklevel=2)
    sel = np.flatnonzero(keep)
    return Trajectory(t[sel], np.array([poses[i][1] for i in sel], float).reshape(-1, 3),
                      np.array([poses[i][2] for i in sel], float).reshape(-1, 4), source=str(path))


FORMAT = register(GraphFormat(
    name="hydra", description="Hydra / spark_dsg scene graph (JSON or binary): the places layer",
    kind="file", sniff=_sniff, load=load_hydra,
))
declare(ReaderInfo(
    format="hydra", options=("with_room_links", "backend"), read_trajectory=read_hydra_trajectory,
    trajectory_options=("agent",), trajectory_description="the agent layer (the robot's pose graph)",
))
