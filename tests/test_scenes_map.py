"""Ground-truth maps of generated scenes: free floor where it is clear, furniture blocks its footprint."""

import numpy as np
import pytest

from topoeval.maps import FREE, OCCUPIED, UNKNOWN
from topoeval.scenes import get_scene, list_scenes, scene_map


def _cell_mask(m, box, shrink):
    """Cells whose centres lie inside `box` shrunk by `shrink` metres (maps here have yaw 0)."""
    x0, y0, x1, y1 = box
    cx = m.origin[0] + (np.arange(m.width) + 0.5) * m.resolution
    cy = m.origin[1] + (np.arange(m.height) + 0.5) * m.resolution
    return ((cy > y0 + shrink) & (cy < y1 - shrink))[:, None] & ((cx > x0 + shrink) & (cx < x1 - shrink))[None, :]


@pytest.mark.parametrize("name", list_scenes())
def test_map_free_floor_and_blocked_furniture(name):
    s = get_scene(name)
    m = scene_map(s)
    res = m.resolution
    assert m.resolution == 0.05
    band_top = 0.88
    blocking = [o for o in s.objects if o.underside < band_top]
    for o in blocking:
        if o.shape == "box":
            mask = _cell_mask(m, o.footprint, res * 0.51)
        else:  # a disk: its inscribed square
            cx, cy = (o.footprint[0] + o.footprint[2]) / 2, (o.footprint[1] + o.footprint[3]) / 2
            r = (o.footprint[2] - o.footprint[0]) / 2 / np.sqrt(2)
            mask = _cell_mask(m, (cx - r, cy - r, cx + r, cy + r), res * 0.51)
        assert np.all(m.grid[mask] == OCCUPIED), f"{o.name} ({o.kind}) not fully occupied"
    # floor inside rooms, away from walls and from any furniture, is free
    any_furniture = np.zeros(m.shape, bool)
    for o in s.objects:
        any_furniture |= _cell_mask(m, o.footprint, -res * 1.5)
    for r in s.rooms:
        inside = _cell_mask(m, r.bounds, res * 1.5) & ~any_furniture
        assert np.all(m.grid[inside] == FREE), f"room {r.name} has blocked floor"
    # furniture entirely above the robot does not block
    for o in s.objects:
        if o.kind == "wall_shelf":
            others = np.zeros(m.shape, bool)
            for p in s.objects:
                if p is not o:
                    others |= _cell_mask(m, p.footprint, -res * 1.5)
            room = next(r for r in s.rooms if r.name == o.room)
            mask = _cell_mask(m, o.footprint, 0.0) & ~others & _cell_mask(m, room.bounds, res * 1.5)
            assert np.all(m.grid[mask] == FREE)
    # outside the building is unknown
    assert np.all(m.grid[0, :] == UNKNOWN) and np.all(m.grid[:, -1] == UNKNOWN)


def test_robot_height_changes_what_blocks():
    s = get_scene("house-2")
    tall, short = scene_map(s), scene_map(s, robot_height=0.5)
    assert np.count_nonzero(short.grid == OCCUPIED) < np.count_nonzero(tall.grid == OCCUPIED)
    for o in s.objects:
        if o.kind == "table":  # under a 0.72 m top a 0.5 m robot passes between the legs
            cx, cy = (o.footprint[0] + o.footprint[2]) / 2, (o.footprint[1] + o.footprint[3]) / 2
            r, c = short.world_to_cell(np.array([[cx, cy]]))[0]
            assert short.grid[r, c] == FREE and tall.grid[r, c] == OCCUPIED
