"""Graphs and trajectories recorded in ROS bags (ROS 1 ``.bag``, ROS 2 folders with sqlite3 or mcap).

Many ROS mapping systems (S-graphs+ among them) publish their graph for RViz as a
``visualization_msgs/MarkerArray``: vertices as the points of SPHERE_LIST / POINTS markers (or one
SPHERE marker each), edges as the point pairs of LINE_LIST markers (and consecutive points of
LINE_STRIP ones). The graph is taken from the last message on the topic, or the last one recorded at
or before a given time; edge ends are matched to the nearest vertex. The robot's trajectory comes
from a ``nav_msgs/Odometry``, ``geometry_msgs/PoseStamped`` or ``PoseWithCovarianceStamped`` topic.

Needs rosbags (``pip install 'topoeval[ros]'``). Bags are read message by message: only the chosen
graph message is decoded, so memory does not grow with the recording.
"""

from __future__ import annotations

import math
import os
import shutil
import sqlite3
import struct
import tempfile
import warnings
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator, Sequence

import numpy as np

from ..errors import FormatError, TopoevalError
from ..graph import TopoGraph
from ..trajectory import Trajectory, quat_to_matrix
from . import GraphFormat, register
from ._loss import warn_dropped_attributes, warn_dropped_times
from .readers import ReaderInfo, ReadWarning, declare, read_head

MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
POSE_TYPES = ("nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/PoseWithCovarianceStamped")
# visualization_msgs/Marker types and actions
SPHERE, LINE_STRIP, LINE_LIST, SPHERE_LIST, POINTS = 2, 4, 5, 7, 8
ADD, DELETE, DELETEALL = 0, 2, 3
VERTEX_TYPES = (SPHERE_LIST, POINTS, SPHERE)
EDGE_TYPES = (LINE_LIST, LINE_STRIP)
# two vertices closer than this are one (a point drawn by two markers)
_SAME_POINT = 1e-6
_INSTALL = "pip install 'topoeval[ros]'"
_ROS1_MAGIC = b"#ROSBAG V2.0"
_MCAP_MAGIC = b"\x89MCAP0\r\n"
_SQLITE_MAGIC = b"SQLite format 3\x00"


def _sniff(head: bytes) -> bool:
    if head.startswith(_ROS1_MAGIC) or head.startswith(_MCAP_MAGIC):
        return True
    return head.startswith(_SQLITE_MAGIC) and b"messages" in head and b"topics" in head


def _rosbags():
    try:
        import rosbags.highlevel  # noqa: F401
    except ImportError as err:
        raise TopoevalError(f"reading ROS bags needs rosbags installed ({_INSTALL})") from err
    import rosbags

    return rosbags


def _bag_errors() -> tuple[type[BaseException], ...]:
    """What rosbags and its decoders raise on a damaged or foreign file."""
    from rosbags.highlevel import AnyReaderError
    from rosbags.rosbag1 import ReaderError as Reader1Error
    from rosbags.rosbag2 import ReaderError as Reader2Error
    from rosbags.serde import SerdeError
    from rosbags.typesys import TypesysError

    # OSError: a seek to a damaged offset; MemoryError: a damaged length field asking for exabytes
    return (AnyReaderError, Reader1Error, Reader2Error, SerdeError, TypesysError, struct.error, sqlite3.Error,
            ValueError, KeyError, IndexError, TypeError, AssertionError, EOFError, OverflowError, UnicodeDecodeError,
            NotImplementedError, OSError, MemoryError)


@contextmanager
def _open_bag(path: Path) -> Iterator[Any]:
    """An open rosbags AnyReader for a ROS 1 bag file, a ROS 2 bag folder or a file inside one."""
    _rosbags()
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    if not path.exists():
        raise TopoevalError(f"{path}: bag not found")
    head = b"" if path.is_dir() else read_head(path, 4096, "bag")
    ros1 = head.startswith(_ROS1_MAGIC)
    if path.is_dir():
        if not (path / "metadata.yaml").is_file():
            raise TopoevalError(f"{path}: a folder but not a ROS 2 bag (no metadata.yaml)")
    elif not ros1:
        if not (path.parent / "metadata.yaml").is_file():
            raise FormatError(f"{path}: not a ROS 1 bag, and no ROS 2 metadata.yaml next to it")
        path = path.parent
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    with tempfile.TemporaryDirectory(prefix="topoeval-bag-") as tmp:
        bag = path
        if ros1 and path.suffix != ".bag":
            # rosbags tells ROS 1 from ROS 2 by the suffix: give it the one the content says
            bag = Path(tmp) / "recording.bag"
            try:
                os.symlink(path.resolve(), bag)
            except OSError:
                shutil.copyfile(path, bag)
        errors = _bag_errors()
        try:
            reader = AnyReader([bag], default_typestore=store)
            reader.open()
        except errors as err:
            raise FormatError(f"{path}: unreadable bag ({_first_line(err)})") from None
        try:
            yield reader
        finally:
            reader.close()


def _first_line(err: BaseException) -> str:
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__


def _choose_topic(reader: Any, path: Path, topic: str | None, types: Sequence[str], what: str) -> list:
    conns = [c for c in reader.connections if c.msgtype in types]
    if topic is not None:
        chosen = [c for c in reader.connections if c.topic == topic]
        if not chosen:
            raise TopoevalError(f"{path}: no topic {topic!r} in the bag (topics: {', '.join(sorted(reader.topics))})")
        if any(c.msgtype not in types for c in chosen):
            raise TopoevalError(f"{path}: topic {topic!r} is {chosen[0].msgtype}, not {' or '.join(types)}")
        return chosen
    topics = sorted({c.topic for c in conns})
    if not topics:
        raise TopoevalError(f"{path}: no {what} topic ({' or '.join(types)}) in the bag")
    if len(topics) > 1:
        raise TopoevalError(f"{path}: several {what} topics ({', '.join(topics)}); choose one")
    return [c for c in conns if c.topic == topics[0]]


def _stamp(header: Any) -> float:
    return float(header.stamp.sec) + 1e-9 * float(header.stamp.nanosec)


# --- the graph ---------------------------------------------------------------------------------
def _pose_matrix(pose: Any) -> np.ndarray:
    q = np.array([pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w], float)
    m = np.eye(4)
    if np.linalg.norm(q) > 1e-9:  # RViz reads an all-zero orientation as none
        m[:3, :3] = quat_to_matrix(q[None])[0]
    m[:3, 3] = [pose.position.x, pose.position.y, pose.position.z]
    return m


def _points(marker: Any) -> np.ndarray:
    """(K, 3) the marker's points in its header frame."""
    m = _pose_matrix(marker.pose)
    if marker.type == SPHERE:
        return m[None, :3, 3].copy()
    p = np.array([[q.x, q.y, q.z] for q in marker.points], float).reshape(-1, 3)
    return p @ m[:3, :3].T + m[:3, 3]


def markers_to_graph(markers: Sequence[Any], *, source: str = "", namespaces: Sequence[str] | None = None,
                     match_tolerance: float = 0.05) -> TopoGraph:
    """Markers of one MarkerArray (in order: later ADDs replace, DELETE / DELETEALL remove) -> graph.

    Vertex ids 0..N-1 with attributes "ns" and "marker_id"; positions (N, 3) metres in the markers'
    frame. An edge end farther than `match_tolerance` metres from every vertex drops its edge.
    """
    where = f"{source}: " if source else ""
    live: dict[tuple[str, int], Any] = {}
    for mk in markers:
        if mk.action == DELETEALL:
            live.clear()
        elif mk.action == DELETE:
            live.pop((mk.ns, mk.id), None)
        elif namespaces is None or mk.ns in namespaces:
            live[(mk.ns, mk.id)] = mk
    vpos, vattrs, segments, frames = [], [], [], set()
    for (ns, mid), mk in live.items():
        if mk.type in VERTEX_TYPES:
            p = _points(mk)
            vpos.append(p)
            vattrs += [{"ns": ns, "marker_id": int(mid)} for _ in range(len(p))]
            frames.add(mk.header.frame_id)
        elif mk.type in EDGE_TYPES:
            p = _points(mk)
            if mk.type == LINE_LIST:
                segments.append(p[: len(p) // 2 * 2].reshape(-1, 2, 3))
            elif len(p) > 1:
                segments.append(np.stack([p[:-1], p[1:]], axis=1))
            frames.add(mk.header.frame_id)
    pos = np.concatenate(vpos) if vpos else np.zeros((0, 3))
    if len(pos) == 0:
        raise FormatError(f"{where}the marker array has no vertices (no SPHERE_LIST, POINTS or SPHERE markers"
                          + (f" in namespaces {', '.join(namespaces)}" if namespaces else "") + ")")
    if not np.all(np.isfinite(pos)):
        raise FormatError(f"{where}a vertex marker has a NaN or infinite point")
    from scipy.spatial import cKDTree

    # one vertex per point drawn twice
    tree = cKDTree(pos)
    first = np.arange(len(pos))
    for i, j in sorted(tree.query_pairs(_SAME_POINT)):
        first[j] = min(first[j], first[i])
    uniq = np.flatnonzero(first == np.arange(len(pos)))
    remap = np.empty(len(pos), np.int64)
    remap[uniq] = np.arange(len(uniq))
    remap = remap[first]
    seg = np.concatenate(segments) if segments else np.zeros((0, 2, 3))
    edges = np.zeros((0, 2), np.int64)
    unmatched = 0
    if len(seg):
        dist, idx = tree.query(seg.reshape(-1, 3), distance_upper_bound=match_tolerance)
        ok = np.isfinite(dist).reshape(-1, 2)
        unmatched = int(np.sum(~ok))
        both = ok.all(axis=1)
        edges = remap[idx.reshape(-1, 2)[both]]
    meta: dict[str, Any] = {"source": source, "source_format": "ros-bag", "frame_id": ",".join(sorted(frames))}
    if len(uniq) < len(pos):
        meta["merged_duplicate_vertices"] = int(len(pos) - len(uniq))
    if unmatched:
        meta["unmatched_edge_ends"] = unmatched
        warnings.warn(f"{where}{unmatched} edge ends lie farther than {match_tolerance} m from every vertex; "
                      f"their edges were dropped", ReadWarning, stacklevel=2)
    if len(frames) > 1:
        warnings.warn(f"{where}markers in several frames ({', '.join(sorted(frames))}); positions are not "
                      f"transformed between them", ReadWarning, stacklevel=2)
    return TopoGraph(tuple(range(len(uniq))), pos[uniq], np.full(len(uniq), np.nan), edges,
                     np.full(len(edges), np.nan), "estimate", tuple(vattrs[i] for i in uniq), (), meta)


def load_bag_graph(path: str | os.PathLike, *, topic: str | None = None, time: float | None = None,
                   namespaces: Sequence[str] | None = None, match_tolerance: float = 0.05) -> TopoGraph:
    """The graph a bag's MarkerArray topic shows: its last message, or the last at or before `time`.

    `topic`: the MarkerArray topic (default: the only one). `time`: seconds on the bag's recording
    clock. `namespaces`: keep only markers of these namespaces.
    """
    path = Path(path)
    with _open_bag(path) as reader:
        conns = _choose_topic(reader, path, topic, (MARKER_ARRAY,), "MarkerArray")
        stop = None if time is None else int(round(float(time) * 1e9)) + 1
        last = None
        errors = _bag_errors()
        try:
            for conn, stamp, raw in reader.messages(connections=conns, stop=stop):
                last = (conn, stamp, bytes(raw))
            if last is None:
                when = "" if time is None else f" at or before t={time}"
                raise TopoevalError(f"{path}: no message on {conns[0].topic}{when}")
            msg = reader.deserialize(last[2], last[0].msgtype)
        except errors as err:
            raise FormatError(f"{path}: unreadable bag ({_first_line(err)})") from None
    graph = markers_to_graph(msg.markers, source=str(path), namespaces=namespaces, match_tolerance=match_tolerance)
    meta = dict(graph.meta, topic=last[0].topic, bag_time=last[1] * 1e-9)
    return graph.replace(meta=meta)


# --- the trajectory ----------------------------------------------------------------------------
def read_bag_trajectory(path: str | os.PathLike, *, topic: str | None = None) -> Trajectory:
    """The poses of an Odometry / PoseStamped / PoseWithCovarianceStamped topic, by header stamp.

    A topic whose stamps are all zero is timed by the recording clock instead; repeated stamps are
    dropped with a warning.
    """
    path = Path(path)
    rows: list[list[float]] = []
    with _open_bag(path) as reader:
        conns = _choose_topic(reader, path, topic, POSE_TYPES, "odometry or pose")
        errors = _bag_errors()
        try:
            for conn, stamp, raw in reader.messages(connections=conns):
                msg = reader.deserialize(raw, conn.msgtype)
                pose = msg.pose.pose if conn.msgtype != "geometry_msgs/msg/PoseStamped" else msg.pose
                p, q = pose.position, pose.orientation
                rows.append([_stamp(msg.header), stamp * 1e-9, p.x, p.y, p.z, q.x, q.y, q.z, q.w])
        except errors as err:
            raise FormatError(f"{path}: unreadable bag ({_first_line(err)})") from None
    if not rows:
        raise TopoevalError(f"{path}: no messages on {conns[0].topic}")
    a = np.array(rows, float)
    t = a[:, 0] if np.any(a[:, 0] != 0) else a[:, 1]
    order = np.argsort(t, kind="stable")
    t, a = t[order], a[order]
    keep = np.concatenate([[True], np.diff(t) > 0])
    if not np.all(keep):
        warnings.warn(f"{path}: dropped {int(np.sum(~keep))} poses with a repeated timestamp", ReadWarning, stacklevel=2)
    return Trajectory(t[keep], a[keep, 2:5], a[keep, 5:9], source=str(path))


# --- writing -----------------------------------------------------------------------------------
_NUMPY_TYPES = {"bool": np.bool_, "byte": np.uint8, "char": np.uint8, "octet": np.uint8, "int8": np.int8,
                "uint8": np.uint8, "int16": np.int16, "uint16": np.uint16, "int32": np.int32, "uint32": np.uint32,
                "int64": np.int64, "uint64": np.uint64, "float32": np.float32, "float64": np.float64}


def _zero(kind: str) -> Any:
    if kind == "string":
        return ""
    if kind == "bool":
        return False
    return 0.0 if kind.startswith("float") else 0


def build_message(typestore: Any, typename: str, **values: Any) -> Any:
    """A message of `typename` with the given fields, every other field zero or empty.

    Nested messages may be given as dicts of their fields. Works for any store (ROS 1 or ROS 2).
    """
    _, fields = typestore.fielddefs[typename]
    out = {}
    for name, (node, desc) in fields:
        given = values.pop(name, None)
        code = int(node)  # rosbags Nodetype: BASE 1, NAME 2, ARRAY 3, SEQUENCE 4
        if code == 1:
            out[name] = _zero(desc[0]) if given is None else given
        elif code == 2:
            nested = given is None or isinstance(given, dict)
            out[name] = build_message(typestore, desc, **(given or {})) if nested else given
        else:
            (sub_node, sub_desc), length = desc
            primitive = int(sub_node) == 1 and sub_desc[0] != "string"
            if given is not None:
                out[name] = np.asarray(given, dtype=_NUMPY_TYPES[sub_desc[0]]) if primitive else list(given)
            elif code == 3 and primitive:
                out[name] = np.zeros(length, dtype=_NUMPY_TYPES[sub_desc[0]])
            elif code == 3:
                out[name] = [_zero(sub_desc[0]) if int(sub_node) == 1 else build_message(typestore, sub_desc)
                             for _ in range(length)]
            else:
                out[name] = np.zeros(0, dtype=_NUMPY_TYPES[sub_desc[0]]) if primitive else []
    if values:
        raise TopoevalError(f"{typename} has no field {', '.join(values)}")
    return typestore.types[typename](**out)


def graph_markers(typestore: Any, graph: TopoGraph, *, frame_id: str = "map", stamp: float = 0.0) -> Any:
    """A MarkerArray drawing `graph`: a DELETEALL, a SPHERE_LIST of vertices, a LINE_LIST of edges."""
    sec = int(math.floor(stamp))
    header = {"stamp": {"sec": sec, "nanosec": int(round((stamp - sec) * 1e9))}, "frame_id": frame_id}

    def point(p: np.ndarray) -> Any:
        return build_message(typestore, "geometry_msgs/msg/Point", x=float(p[0]), y=float(p[1]), z=float(p[2]))

    pose = {"orientation": {"w": 1.0}}
    common = {"header": header, "pose": pose, "color": {"r": 1.0, "a": 1.0}, "scale": {"x": 0.1, "y": 0.1, "z": 0.1}}
    markers = [build_message(typestore, "visualization_msgs/msg/Marker", header=header, action=DELETEALL),
               build_message(typestore, "visualization_msgs/msg/Marker", ns="vertices", id=0, type=SPHERE_LIST,
                             points=[point(p) for p in graph.positions], **common),
               build_message(typestore, "visualization_msgs/msg/Marker", ns="edges", id=0, type=LINE_LIST,
                             points=[point(graph.positions[k]) for e in graph.edges for k in e], **common)]
    return build_message(typestore, MARKER_ARRAY, markers=markers)


def save_bag_graph(graph: TopoGraph, path: Path, *, topic: str = "/topological_graph") -> None:
    """Write `graph` as one MarkerArray message in a ROS 1 bag (for RViz, or as test input). Markers
    hold no anchor times, attributes or edge weights: they are dropped with a `LossWarning`."""
    _rosbags()
    warn_dropped_times(graph, path, "ros-bag")
    warn_dropped_attributes(graph, path, "ros-bag", kept=("ns", "marker_id"))
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with tempfile.TemporaryDirectory(prefix=f".{path.name}.", dir=path.parent) as tmp:
            tmp_bag = Path(tmp) / "graph.bag"
            with Writer(tmp_bag) as writer:
                conn = writer.add_connection(topic, MARKER_ARRAY, typestore=store)
                msg = graph_markers(store, graph)
                writer.write(conn, 0, store.serialize_ros1(msg, MARKER_ARRAY))
            os.replace(tmp_bag, path)
    except OSError as err:  # a read-only folder, a full disk: the temporary folder is gone with it
        raise TopoevalError(f"{path}: cannot write: {err.strerror or err}") from None


def _sniff_folder(path: Path) -> bool:
    meta = path / "metadata.yaml"
    return meta.is_file() and b"rosbag2_bagfile_information" in read_head(meta, 4096, "bag metadata")


FORMAT = register(GraphFormat(
    name="ros-bag", description="ROS 1/2 bag: a visualization_msgs/MarkerArray graph topic (read), ROS 1 bag (write)",
    kind="file", sniff=_sniff, load=load_bag_graph, save=save_bag_graph,
))
declare(ReaderInfo(
    format="ros-bag", options=("topic", "time", "namespaces", "match_tolerance"), read_trajectory=read_bag_trajectory,
    trajectory_options=("topic",), trajectory_description="an Odometry / PoseStamped / PoseWithCovarianceStamped topic",
    sniff_folder=_sniff_folder,
))
