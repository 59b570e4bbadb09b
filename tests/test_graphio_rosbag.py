import math

import numpy as np
import pytest

from topoeval.errors import FormatError, TopoevalError
from topoeval.graph import TopoGraph
from topoeval.graphio import detect_format, load_graph, save_graph
from topoeval.graphio.readers import ReadWarning, read_trajectory

pytest.importorskip("rosbags")
from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import StoragePlugin, Writer as Writer2  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from topoeval.graphio.rosbag import (  # noqa: E402
    DELETE, DELETEALL, LINE_LIST, LINE_STRIP, MARKER_ARRAY, POINTS, SPHERE, SPHERE_LIST, build_message,
)

ROS1 = get_typestore(Stores.ROS1_NOETIC)
ROS2 = get_typestore(Stores.ROS2_HUMBLE)
S = 10**9  # ns per second

# the marker's pose: shift by (1, 0, 0) and turn 90 degrees about z; points given in the marker frame
YAW90 = {"position": {"x": 1.0}, "orientation": {"z": math.sin(math.pi / 4), "w": math.cos(math.pi / 4)}}


def header(ts, t=0.0, frame="map"):
    return {"stamp": {"sec": int(t), "nanosec": int(round((t - int(t)) * 1e9))}, "frame_id": frame}


def point(ts, x, y, z=0.0):
    return build_message(ts, "geometry_msgs/msg/Point", x=float(x), y=float(y), z=float(z))


def marker(ts, kind, pts, *, ns="graph", mid=0, pose=None, action=0, t=0.0):
    return build_message(ts, "visualization_msgs/msg/Marker", header=header(ts, t), ns=ns, id=mid, type=kind,
                         action=action, pose=pose or {"orientation": {"w": 1.0}},
                         points=[point(ts, *p) for p in pts])


def chain_markers(ts, n):
    """n vertices along the world y axis at x = 1 (drawn in a turned marker frame), a path of edges."""
    local = [(k, 0.0) for k in range(n)]  # turned by 90 degrees and shifted: world (1, k)
    world = [(1.0, float(k)) for k in range(n)]
    seg = [p for k in range(n - 1) for p in (world[k], world[k + 1])]
    return [marker(ts, DELETEALL, [], action=DELETEALL),
            marker(ts, SPHERE_LIST, local, ns="vertices", pose=YAW90),
            marker(ts, LINE_LIST, seg, ns="edges")]


def odometry(ts, t, x):
    return build_message(ts, "nav_msgs/msg/Odometry", header=header(ts, t, "odom"), child_frame_id="base",
                         pose={"pose": {"position": {"x": x, "y": 2 * x}, "orientation": {"w": 1.0}}})


def write_bag(path, ts, *, ros2=False, storage=StoragePlugin.SQLITE3, extra_topics=()):
    """Graphs of 2, 3, 4 vertices at bag times 1, 2, 3 s on /graph; 10 odometry poses at 10 Hz on /odom."""
    ser = ts.serialize_cdr if ros2 else ts.serialize_ros1
    writer = Writer2(path, version=9, storage_plugin=storage) if ros2 else Writer1(path)
    with writer:
        g = writer.add_connection("/graph", MARKER_ARRAY, typestore=ts)
        o = writer.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=ts)
        extra = [writer.add_connection(t, MARKER_ARRAY, typestore=ts) for t in extra_topics]
        for k in range(10):
            writer.write(o, int((0.5 + 0.1 * k) * S), ser(odometry(ts, 100.0 + 0.1 * k, 0.1 * k), "nav_msgs/msg/Odometry"))
        for n, t in ((2, 1), (3, 2), (4, 3)):
            msg = build_message(ts, MARKER_ARRAY, markers=chain_markers(ts, n))
            for conn in (g, *extra):
                writer.write(conn, t * S, ser(msg, MARKER_ARRAY))
    return path


@pytest.fixture
def bag1(tmp_path):
    return write_bag(tmp_path / "run.bag", ROS1)


@pytest.fixture(params=[StoragePlugin.SQLITE3, StoragePlugin.MCAP], ids=["sqlite3", "mcap"])
def bag2(tmp_path, request):
    return write_bag(tmp_path / "run_ros2", ROS2, ros2=True, storage=request.param)


def edge_set(g):
    return {tuple(sorted((g.ids[u], g.ids[v]))) for u, v in g.edges.tolist()}


def check_chain(g, n):
    assert (g.num_vertices, g.num_edges) == (n, n - 1)
    np.testing.assert_allclose(g.positions, [[1.0, k, 0.0] for k in range(n)], atol=1e-9)
    assert edge_set(g) == {(k, k + 1) for k in range(n - 1)}


def test_ros1_last_message_and_time(bag1):
    assert detect_format(bag1) == "ros-bag"
    g = load_graph(bag1)
    check_chain(g, 4)
    assert g.meta["topic"] == "/graph" and g.meta["bag_time"] == 3.0 and g.meta["source_format"] == "ros-bag"
    check_chain(load_graph(bag1, time=2.5), 3)
    check_chain(load_graph(bag1, time=2.0), 3)
    with pytest.raises(TopoevalError, match="no message"):
        load_graph(bag1, time=0.5)


def test_ros1_odometry_to_trajectory(bag1):
    traj = read_trajectory(bag1)
    assert len(traj) == 10
    np.testing.assert_allclose(traj.timestamps, 100.0 + 0.1 * np.arange(10))
    np.testing.assert_allclose(traj.positions[:, 1], 0.2 * np.arange(10))


def test_ros2_folder_and_storage_file(bag2):
    assert detect_format(bag2) == "ros-bag"
    check_chain(load_graph(bag2), 4)
    check_chain(load_graph(bag2, "ros-bag", time=1.0), 2)
    inner = next(p for p in bag2.iterdir() if p.suffix in (".db3", ".mcap"))
    assert detect_format(inner) == "ros-bag"
    check_chain(load_graph(inner), 4)
    assert len(read_trajectory(bag2)) == 10


def test_suffix_does_not_matter(bag1, tmp_path):
    other = tmp_path / "recording.data"
    other.write_bytes(bag1.read_bytes())
    check_chain(load_graph(other), 4)


def test_several_graph_topics_need_a_choice(tmp_path):
    bag = write_bag(tmp_path / "two.bag", ROS1, extra_topics=("/other_graph",))
    with pytest.raises(TopoevalError, match="several MarkerArray topics"):
        load_graph(bag)
    check_chain(load_graph(bag, topic="/other_graph"), 4)
    with pytest.raises(TopoevalError, match="no topic"):
        load_graph(bag, topic="/nope")
    with pytest.raises(TopoevalError, match="not visualization_msgs/msg/MarkerArray"):
        load_graph(bag, topic="/odom")


def single_message_bag(path, markers, ts=ROS1):
    with Writer1(path) as w:
        c = w.add_connection("/graph", MARKER_ARRAY, typestore=ts)
        w.write(c, S, ts.serialize_ros1(build_message(ts, MARKER_ARRAY, markers=markers), MARKER_ARRAY))
    return path


def test_marker_actions_types_and_namespaces(tmp_path):
    ts = ROS1
    markers = [
        marker(ts, POINTS, [(0, 0), (1, 0)], ns="a"),
        marker(ts, SPHERE, [], ns="b", mid=1, pose={"position": {"x": 2.0}, "orientation": {"w": 1.0}}),
        marker(ts, SPHERE, [], ns="b", mid=2, pose={"position": {"x": 9.0}, "orientation": {"w": 1.0}}),
        marker(ts, DELETE, [], ns="b", mid=2, action=DELETE),
        marker(ts, LINE_STRIP, [(0, 0), (1, 0), (2, 0)], ns="e"),
        marker(ts, SPHERE_LIST, [(1, 0)], ns="dup"),  # the same point drawn twice: one vertex
    ]
    g = load_graph(single_message_bag(tmp_path / "m.bag", markers))
    assert g.num_vertices == 3 and g.meta["merged_duplicate_vertices"] == 1
    np.testing.assert_allclose(g.positions[:, 0], [0, 1, 2])
    assert edge_set(g) == {(0, 1), (1, 2)}
    g = load_graph(tmp_path / "m.bag", namespaces=["a"])
    assert (g.num_vertices, g.num_edges) == (2, 0)


def test_edge_end_without_vertex_is_dropped_with_a_warning(tmp_path):
    ts = ROS1
    markers = [marker(ts, SPHERE_LIST, [(0, 0), (1, 0)]),
               marker(ts, LINE_LIST, [(0, 0), (1.02, 0), (0, 0), (5, 5)], mid=1)]
    path = single_message_bag(tmp_path / "u.bag", markers)
    with pytest.warns(ReadWarning, match="1 edge ends"):
        g = load_graph(path)
    assert g.num_edges == 1 and g.meta["unmatched_edge_ends"] == 1
    with pytest.warns(ReadWarning):
        assert load_graph(path, match_tolerance=0.01).num_edges == 0


def test_marker_array_without_vertices_is_rejected(tmp_path):
    path = single_message_bag(tmp_path / "e.bag", [marker(ROS1, LINE_LIST, [(0, 0), (1, 0)])])
    with pytest.raises(FormatError, match="no vertices"):
        load_graph(path)


def test_pose_stamped_trajectory(tmp_path):
    ts, path = ROS1, tmp_path / "poses.bag"
    with Writer1(path) as w:
        c = w.add_connection("/pose", "geometry_msgs/msg/PoseStamped", typestore=ts)
        for k in (2, 0, 1, 1):  # out of order, one repeated stamp
            msg = build_message(ts, "geometry_msgs/msg/PoseStamped", header=header(ts, 5.0 + k),
                                pose={"position": {"x": float(k)}, "orientation": {"w": 1.0}})
            w.write(c, (k + 1) * S, ts.serialize_ros1(msg, "geometry_msgs/msg/PoseStamped"))
    with pytest.warns(ReadWarning, match="repeated timestamp"):
        traj = read_trajectory(path, "ros-bag")
    np.testing.assert_allclose(traj.timestamps, [5.0, 6.0, 7.0])
    with pytest.raises(TopoevalError, match="no MarkerArray topic"):
        load_graph(path)


def test_save_and_load_round_trip(tmp_path):
    g = TopoGraph.from_lists([(i, (i * 0.5, (i % 3) * 1.0, 0.2)) for i in range(6)],
                             [(0, 1), (1, 2), (3, 4), (4, 5), (0, 5)])
    save_graph(g, tmp_path / "g.bag", "ros-bag")
    back = load_graph(tmp_path / "g.bag")
    np.testing.assert_allclose(back.positions, g.positions)
    assert edge_set(back) == edge_set(g)


def test_damaged_bag_is_a_format_error(bag1, tmp_path):
    data = bag1.read_bytes()
    (tmp_path / "cut.bag").write_bytes(data[: len(data) // 2])
    with pytest.raises(FormatError, match=r"cut\.bag: "):
        load_graph(tmp_path / "cut.bag")
    with pytest.raises(FormatError, match=r"cut\.bag: "):
        load_graph(tmp_path / "cut.bag", "ros-bag")
