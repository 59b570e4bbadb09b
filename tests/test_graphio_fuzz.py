"""Random truncations and byte flips of valid files: every reader fails, if at all, with a one-line
TopoevalError that names the file."""

import functools
import shutil
import tempfile
import warnings
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from topoeval.errors import TopoevalError
from topoeval.graph import TopoGraph
from topoeval.graphio import load_graph, save_graph
from topoeval.graphio.readers import read_trajectory

EXAMPLES = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def graph():
    return TopoGraph.from_lists([{"id": i, "position": [i * 0.5, i % 2, 0.0], "t": float(i)} for i in range(6)],
                                [(0, 1), (1, 2), (2, 3), (3, 4), (4, 5)])


@st.composite
def damage(draw, data: bytes) -> bytes:
    b = bytearray(data[: draw(st.integers(0, len(data)))] if draw(st.booleans()) else data)
    for pos, bits in draw(st.lists(st.tuples(st.integers(0, 1 << 30), st.integers(1, 255)), max_size=4)):
        if b:
            b[pos % len(b)] ^= bits
    return bytes(b)


def survives(read, data: bytes, name: str, folder: Path | None = None) -> None:
    """Write `data` as `name` (inside a copy of `folder` when given) and read it."""
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        if folder is not None:
            root = Path(shutil.copytree(folder, root / folder.name))
        path = root / name
        path.write_bytes(data)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                read(path)
            except TopoevalError as err:
                message = str(err)
                named = path.name in message or (folder is not None and folder.name in message)
                assert named and "\n" not in message, message


@functools.lru_cache(maxsize=None)
def sample(fmt: str) -> bytes:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "g"
        save_graph(graph(), path, fmt)
        return path.read_bytes()


@functools.lru_cache(maxsize=None)
def hydra_sample() -> bytes:
    dsg = pytest.importorskip("spark_dsg")
    import numpy as np

    g = dsg.DynamicSceneGraph()
    for i in range(5):
        a = dsg.PlaceNodeAttributes()
        a.position = np.array([float(i), 0.0, 1.0])
        g.add_node(dsg.DsgLayers.PLACES, dsg.NodeSymbol("p", i), a)
        if i:
            g.insert_edge(dsg.NodeSymbol("p", i - 1), dsg.NodeSymbol("p", i))
    for r in range(2):
        a = dsg.RoomNodeAttributes()
        a.position = np.array([float(r), 0.0, 2.0])
        g.add_node(dsg.DsgLayers.ROOMS, dsg.NodeSymbol("R", r), a)
        g.insert_edge(dsg.NodeSymbol("R", r), dsg.NodeSymbol("p", 4 * r))
    g.insert_edge(dsg.NodeSymbol("R", 0), dsg.NodeSymbol("R", 1))
    for k in range(3):
        a = dsg.AgentNodeAttributes()
        a.position = np.array([float(k), 0.0, 0.5])
        a.world_R_body = dsg.Quaternion(1.0, 0.0, 0.0, 0.0)
        import datetime
        a.timestamp = datetime.timedelta(seconds=k + 1)
        g.add_node(2, dsg.NodeSymbol("a", k), a, ord("a"))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "g.json"
        g.save(str(path), include_mesh=False)
        return path.read_bytes()


@pytest.mark.parametrize("fmt", ["topoeval", "node-link", "graphml", "prism", "mp3d"])
def test_json_and_xml_formats(fmt):
    data = sample(fmt)

    @EXAMPLES
    @given(damage(data))
    def run(bad):
        survives(lambda p: load_graph(p), bad, "g")
        survives(lambda p: load_graph(p, fmt), bad, "g")
    run()


@pytest.mark.parametrize("backend", ["json", "spark_dsg", "auto"])
def test_hydra(backend):
    data = hydra_sample()

    @EXAMPLES
    @given(damage(data))
    def run(bad):
        survives(lambda p: load_graph(p, "hydra", backend=backend, with_room_links=True), bad, "g.json")
    run()


def test_hydra_trajectory():
    data = hydra_sample()

    @EXAMPLES
    @given(damage(data))
    def run(bad):
        survives(lambda p: read_trajectory(p, "hydra"), bad, "g.json")
    run()


def test_csv_tables(tmp_path):
    save_graph(graph(), tmp_path / "nodes.csv", "csv")
    nodes, edges = (tmp_path / "nodes.csv").read_bytes(), (tmp_path / "edges.csv").read_bytes()

    @EXAMPLES
    @given(damage(nodes), damage(edges))
    def run(bad_nodes, bad_edges):
        with tempfile.TemporaryDirectory() as tmp:
            (Path(tmp) / "edges.csv").write_bytes(bad_edges)
            survives(lambda p: load_graph(p), bad_nodes, "nodes.csv", folder=Path(tmp))
            survives(lambda p: load_graph(p, "csv"), bad_nodes, "nodes.csv", folder=Path(tmp))
    run()


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    pytest.importorskip("rosbags")
    from rosbags.rosbag2 import StoragePlugin, Writer as Writer2
    from rosbags.typesys import Stores, get_typestore

    from topoeval.graphio.rosbag import MARKER_ARRAY, build_message, graph_markers

    root = tmp_path_factory.mktemp("bags")
    save_graph(graph(), root / "g.bag", "ros-bag")
    ts = get_typestore(Stores.ROS2_HUMBLE)
    with Writer2(root / "ros2", version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/graph", MARKER_ARRAY, typestore=ts)
        o = w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=ts)
        w.write(c, 10**9, ts.serialize_cdr(graph_markers(ts, graph()), MARKER_ARRAY))
        for k in range(3):
            msg = build_message(ts, "nav_msgs/msg/Odometry", header={"stamp": {"sec": k + 1}},
                                pose={"pose": {"orientation": {"w": 1.0}}})
            w.write(o, (k + 1) * 10**9, ts.serialize_cdr(msg, "nav_msgs/msg/Odometry"))
    return root


def test_ros1_bag(bags):
    data = (bags / "g.bag").read_bytes()

    @EXAMPLES
    @given(damage(data))
    def run(bad):
        survives(lambda p: load_graph(p), bad, "g.bag")
        survives(lambda p: load_graph(p, "ros-bag"), bad, "g.bag")
    run()


def test_ros2_bag(bags):
    storage = next((bags / "ros2").glob("*.mcap"))
    data = storage.read_bytes()
    empty = bags / "ros2_meta"
    if not empty.exists():
        empty.mkdir()
        shutil.copy(bags / "ros2" / "metadata.yaml", empty / "metadata.yaml")

    @EXAMPLES
    @given(damage(data))
    def run(bad):
        survives(lambda p: load_graph(p.parent, "ros-bag"), bad, storage.name, folder=empty)
        survives(lambda p: read_trajectory(p.parent, "ros-bag"), bad, storage.name, folder=empty)
    run()
