"""`localgrid`'s free-space vertices for sight: every place a grid saw free gets a nearest vertex it
sees in a straight line (topology.sight_vertices), on hand-built worlds."""

import numpy as np
import pytest

from topoeval.mappers.localgrid.grid import LocalGrid
from topoeval.mappers.localgrid.mapper import LocalGridParams
from topoeval.mappers.localgrid.matching import distance_field
from topoeval.mappers.localgrid import topology
from topoeval.mappers.localgrid.topology import (blocked_elsewhere, build_graph, corridor_seen, observed_room,
                                                  sight_vertices)

RES = 0.05
STEP = 0.25  # the lattice of places tested (topology._TAKEN_CELL)


def grid_of(blocked, pose, n=200):
    """A location's grid at `pose` that saw the whole world: occupied where `blocked(x, y)` (world
    metres, arrays), free elsewhere."""
    g = LocalGrid(n, RES)
    c = (np.arange(n) + 0.5 - n / 2.0) * RES
    u, v = np.meshgrid(c, c)  # local x (cols), y (rows)
    cs, sn = np.cos(pose[2]), np.sin(pose[2])
    x, y = pose[0] + cs * u - sn * v, pose[1] + sn * u + cs * v
    g.logodds[:] = np.where(blocked(x, y), 3.0, -2.0)
    return g


def world_of(blocked, poses, n=200):
    p = LocalGridParams(grid_radius=n * RES / 2, satellite_spacing=50.0)  # no vertex for distance alone
    grids = [grid_of(blocked, q, n) for q in poses]
    fields = [distance_field(g.logodds, p.occupied_threshold, RES, 1.0) for g in grids]
    return p, grids, fields.__getitem__


def places(blocked, lo, hi):
    """The lattice points (the sight rule's places) in [lo, hi] that are free."""
    xs, ys = np.arange(lo[0], hi[0] + 1e-9, STEP), np.arange(lo[1], hi[1] + 1e-9, STEP)
    x, y = (a.ravel() for a in np.meshgrid(xs, ys))
    free = ~blocked(x, y)
    return np.column_stack([x[free], y[free]])


def hidden(blocked, a, b):
    """(K,) whether the straight segment a[k]-b[k] crosses a blocked point (sampled every cm)."""
    t = np.linspace(0.0, 1.0, 801)[None, :, None]
    pts = a[:, None, :] + t * (b - a)[:, None, :]
    return blocked(pts[..., 0], pts[..., 1]).any(axis=1)


def nearest_hidden(blocked, pts, vxy):
    d = np.hypot(pts[:, None, 0] - vxy[None, :, 0], pts[:, None, 1] - vxy[None, :, 1])
    return hidden(blocked, pts, vxy[np.argmin(d, axis=1)])


def two_rooms(x, y):
    """Two 4 x 4 m rooms side by side (x in [-4, 0] and [0.1, 4.1], y in [-2, 2]) with a 10 cm
    wall between them at x in [0, 0.1], a door in it at y in [0.8, 1.7]; walls all round."""
    outside = (x < -4) | (x > 4.1) | (y < -2) | (y > 2)
    wall = (x >= 0) & (x <= 0.1) & ~((y >= 0.8) & (y <= 1.7))
    return outside | wall


def test_the_room_seen_through_a_door_gets_a_vertex_its_places_see():
    """One location in the left room, in front of the door. Before: the places of the right room
    behind the wall have it as nearest vertex, hidden; those in line with the door see it. After:
    every place of both rooms sees its nearest vertex, and each new vertex is in the right room,
    owned by the location, which sees it in a straight line."""
    poses = np.array([[-1.0, 1.25, 0.0]])
    p, grids, field_of = world_of(two_rooms, poses)
    pts = places(two_rooms, (-3.75, -1.75), (3.75, 1.75))
    before = nearest_hidden(two_rooms, pts, poses[:, :2])
    assert before[np.flatnonzero((pts[:, 0] == 1.0) & (pts[:, 1] == -1.0))].all()     # behind the wall
    assert not before[np.flatnonzero((pts[:, 0] == 1.0) & (pts[:, 1] == 1.25))].any()  # through the door
    assert not before[pts[:, 0] < 0].any()
    out = sight_vertices(poses[:, :2], [0], poses, grids, field_of, p)
    assert out and all(i == 0 for i, _ in out)
    vxy = np.array([xy for _, xy in out])
    assert (vxy[:, 0] > 0.1).all()
    assert not hidden(two_rooms, np.repeat(poses[:, :2], len(vxy), 0), vxy).any()
    after = nearest_hidden(two_rooms, pts, np.vstack([poses[:, :2], vxy]))
    assert not after.any()
    assert len(out) == 1  # one vertex for the room (114 places failed before), not one per place


def corridor(x, y):
    """An L-shaped corridor 1.2 m wide: x in [0, 6] at y in [0, 1.2], then y in [0, 6] at x in [4.8, 6]."""
    arm1 = (x >= 0) & (x <= 6) & (y >= 0) & (y <= 1.2)
    arm2 = (x >= 4.8) & (x <= 6) & (y >= 0) & (y <= 6)
    return ~(arm1 | arm2)


def test_the_inner_corner_of_an_l_shaped_corridor():
    """Locations in the two arms, one turned: places of the second arm near the corner have the
    first arm's location as nearest vertex, round the inner corner. After: all see theirs."""
    poses = np.array([[3.5, 0.6, 0.0], [5.4, 5.4, np.pi / 2]])
    p, grids, field_of = world_of(corridor, poses, n=240)
    pts = places(corridor, (0.25, 0.25), (5.75, 5.75))
    before = nearest_hidden(corridor, pts, poses[:, :2])
    assert before[np.flatnonzero((pts[:, 0] == 5.0) & (pts[:, 1] == 2.0))].all()
    assert before.sum() == 18  # x in [5, 5.75], y in [1.5, 2.75]: round the inner corner (4.8, 1.2)
    assert (pts[before, 0] >= 5.0).all() and (pts[before, 1] >= 1.5).all()
    out = sight_vertices(poses[:, :2], [0, 1], poses, grids, field_of, p)
    vxy = np.vstack([poses[:, :2], [xy for _, xy in out]])
    # the places the grids hold (within grid_radius of a location) all see their nearest vertex
    near = np.hypot(pts[:, None, 0] - poses[None, :, 0], pts[:, None, 1] - poses[None, :, 1]).min(axis=1) <= 6.0
    assert not nearest_hidden(corridor, pts[near], vxy).any()
    assert len(out) == 1 and out[0][0] == 0  # one, in the corner square, seen from the first arm
    assert out[0][1][0] >= 4.8 and out[0][1][1] <= 1.2


def test_an_open_room_gets_no_vertex():
    """A 6 x 6 m room without anything in it: every place sees the one location."""
    def room(x, y):
        return (np.abs(x) > 3) | (np.abs(y) > 3)

    poses = np.array([[0.5, -0.5, 0.3]])
    p, grids, field_of = world_of(room, poses, n=160)
    assert sight_vertices(poses[:, :2], [0], poses, grids, field_of, p) == []


def test_the_vertices_are_deterministic_and_joined_to_their_owner():
    poses = np.array([[-1.0, 1.25, 0.0]])
    p, grids, field_of = world_of(two_rooms, poses)
    a = sight_vertices(poses[:, :2], [0], poses, grids, field_of, p)
    b = sight_vertices(poses[:, :2], [0], poses, grids, field_of, p)
    assert [i for i, _ in a] == [i for i, _ in b]
    np.testing.assert_array_equal(np.array([xy for _, xy in a]), np.array([xy for _, xy in b]))
    graph = build_graph(poses, [0.0], grids, field_of, [], 0.0, p, {})
    assert graph.num_vertices == 1 + len(a)
    np.testing.assert_allclose(graph.positions[1:, :2], np.array([xy for _, xy in a]))
    assert all(graph.vertex_attrs[k]["seen_from"] == 0 for k in range(1, graph.num_vertices))
    assert {(0, k) for k in range(1, graph.num_vertices)} <= {tuple(sorted(e)) for e in graph.edges.tolist()}
    off = build_graph(poses, [0.0], grids, field_of, [], 0.0,
                      LocalGridParams(grid_radius=p.grid_radius, satellite_spacing=0.0, satellite_sight=False), {})
    assert off.num_vertices == 1


def two_corridors(x, y):
    """Two corridors 0.5 m wide along x in [-4, 4], y in [-0.5, 0] and [0.1, 0.6], a 10 cm wall
    between them from x = -2 on (open beyond it)."""
    outside = (x < -4) | (x > 4) | (y < -0.5) | (y > 0.6)
    return outside | ((y >= 0) & (y <= 0.1) & (x > -2))


@pytest.mark.parametrize("xa, xb, most", [(0.0, -1.0, 5), (-0.5, -1.5, 3), (0.5, -1.0, 5)])
def test_a_thin_wall_with_places_on_both_sides(xa, xb, most):
    """A location in each corridor: the places along the wall whose nearest location is the one
    behind it (48-56 of them) all see their nearest vertex afterwards, each new vertex on its
    owner's side; trying pairs of vertices adds none where single ones do (two must gain two)."""
    poses = np.array([[xa, 0.35, 0.0], [xb, -0.25, 0.0]])
    p, grids, field_of = world_of(two_corridors, poses)
    pts = places(two_corridors, (-3.75, -0.5), (3.75, 0.6))
    assert nearest_hidden(two_corridors, pts, poses[:, :2]).sum() >= 48
    out = sight_vertices(poses[:, :2], [0, 1], poses, grids, field_of, p)
    vxy = np.vstack([poses[:, :2], [xy for _, xy in out]])
    assert not nearest_hidden(two_corridors, pts, vxy).any()
    assert all((xy[1] > 0.1) == (i == 0) for i, xy in out)
    assert len(out) <= most


def test_pairs_off_give_the_same_vertices_where_singles_suffice(monkeypatch):
    poses = np.array([[0.0, 0.35, 0.0], [-1.0, -0.25, 0.0]])
    p, grids, field_of = world_of(two_corridors, poses)
    a = sight_vertices(poses[:, :2], [0, 1], poses, grids, field_of, p)
    monkeypatch.setattr(topology, "_PAIR_TRIES", 0)
    b = sight_vertices(poses[:, :2], [0, 1], poses, grids, field_of, p)
    np.testing.assert_array_equal(np.array([xy for _, xy in a]), np.array([xy for _, xy in b]))


def test_an_edge_over_unobserved_cells_within_the_robot_radius_is_refused():
    """A grid that saw free only a 0.2 m wide strip along y = 0 (a single ray's fan, unknown
    around it): its centre line is observed free and no cell is occupied, but the robot's 0.18 m
    around it was not seen. corridor_seen refuses the edge; the same grid seen free 0.4 m wide
    around the line accepts it (and the robot fits there: `observed_room`)."""
    p = LocalGridParams()
    g = LocalGrid(120, RES)
    c = (np.arange(120) + 0.5 - 60) * RES
    _, yy = np.meshgrid(c, c)
    g.logodds[np.abs(yy) < 0.1] = -0.8
    poses = np.array([[0.0, 0.0, 0.0]])
    a, b = np.array([-2.0, 0.0]), np.array([2.0, 0.0])
    assert topology.segment_free(a, b, (0,), poses, [g], p.robot_radius, p)  # the edge test alone lets it pass
    assert not corridor_seen(a, b, (0,), poses, [g], p.robot_radius, p)
    assert observed_room(g, p)[60, 60] == 0
    g.logodds[np.abs(yy) < 0.4] = -0.8
    assert corridor_seen(a, b, (0,), poses, [g], p.robot_radius, p)
    room = observed_room(g, p)
    assert room[60, 60] == pytest.approx(p.robot_radius)
    rows = np.flatnonzero(room[:, 60] > 0)  # centres 0.18 m or more from the first unseen cell's, at |y| = 0.425
    np.testing.assert_allclose(c[rows[[0, -1]]], [-0.225, 0.225])
    g2 = LocalGrid(120, RES)  # a second grid that saw the strip narrow: one of the two is enough
    g2.logodds[np.abs(yy) < 0.1] = -0.8
    assert corridor_seen(a, b, (1, 0), np.vstack([poses, poses]), [g, g2], p.robot_radius, p)
    assert not corridor_seen(a, b, (1,), np.vstack([poses, poses]), [g, g2], p.robot_radius, p)


def test_an_obstacle_another_location_saw_blocks_the_edge():
    """Two grids saw a corridor empty; a third, 2 m away (another visit), holds a 10 cm post on
    the segment between them. blocked_elsewhere refuses it; with the post 0.3 m off the segment
    (beyond the robot's 0.18 m), or seen by a grid the segment leaves, the segment stands."""
    p = LocalGridParams()
    poses = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [1.0, 2.0, 0.5]])
    post = {"on": lambda x, y: np.hypot(x - 1.0, y) < 0.05, "off": lambda x, y: np.hypot(x - 1.0, y - 0.3) < 0.05}
    empty = lambda x, y: np.zeros(np.shape(x), bool)  # noqa: E731
    for where, blocked in (("on", True), ("off", False)):
        grids = [grid_of(empty, q, 120) for q in poses[:2]] + [grid_of(post[where], poses[2], 120)]
        assert blocked_elsewhere(poses[0, :2], poses[1, :2], poses, grids, p.robot_radius, p) == blocked
        assert blocked_elsewhere(poses[0, :2], poses[1, :2], poses[:2], grids[:2], p.robot_radius, p) is False
    # a grid that holds the post but not the whole segment (its end 3.5 m out, the grid 3 m) is not asked
    far = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [1.0, 2.0, 0.5], [-1.5, 0.0, 0.0]])
    grids = [grid_of(empty, q, 120) for q in far[:3]] + [grid_of(post["on"], far[3], 120)]
    assert (grids[3].logodds > p.occupied_threshold).any()
    assert blocked_elsewhere(far[0, :2], far[1, :2], far, grids, p.robot_radius, p) is False


def test_observed_room_is_the_distance_to_the_nearest_unseen_cell_against_the_radius():
    """On random grids: the robot fits at a cell exactly where the Euclidean distance transform to
    the nearest cell not observed free reaches the radius (the slow reference)."""
    from scipy import ndimage

    rng = np.random.default_rng(3)
    for radius in (0.18, 0.1, 0.25):
        p = LocalGridParams(robot_radius=radius)
        g = LocalGrid(60, RES)
        g.logodds[:] = np.where(rng.random((60, 60)) < 0.03, 0.0, -1.0)
        want = ndimage.distance_transform_edt(g.logodds < p.free_threshold) * RES >= radius - 1e-9
        np.testing.assert_array_equal(observed_room(g, p) > 0, want)


def test_no_locations_or_vertices():
    p = LocalGridParams()
    assert sight_vertices(np.zeros((0, 2)), [], np.zeros((0, 3)), [], lambda i: None, p) == []


if __name__ == "__main__":  # pragma: no cover
    pytest.main([__file__, "-q"])
