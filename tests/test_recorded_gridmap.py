import numpy as np
import pytest

from topoeval.errors import InputError
from topoeval.maps import FREE, OCCUPIED, UNKNOWN
from topoeval.recorded import GridAccumulator, map_from_scans


def test_one_ray_marks_free_cells_and_its_end():
    acc = GridAccumulator(0.0, 0.0, 1.0, 1.0, 0.1, padding=0)
    acc.add_rays([[0.05, 0.05]], [[0.75, 0.05]], True)
    m = acc.to_map(crop=False)
    assert m.origin == (0.0, 0.0, 0.0)
    row = m.grid[0]
    assert list(row[:7]) == [FREE] * 7 and row[7] == OCCUPIED and np.all(row[8:] == UNKNOWN)
    assert np.all(m.grid[1:] == UNKNOWN)


def test_diagonal_ray_visits_a_connected_chain():
    acc = GridAccumulator(0.0, 0.0, 2.0, 2.0, 0.1, padding=0)
    acc.add_rays([[0.05, 0.05]], [[1.23, 0.71]], False)
    seen = np.argwhere(acc.passes > 0)
    # Amanatides-Woo: |dx| + |dy| + 1 cells, each a 4-neighbour of the last
    assert len(seen) == 12 + 7 + 1
    assert acc.passes[7, 12] == 1 and acc.hits.sum() == 0


def test_rays_leaving_the_grid_are_clipped():
    acc = GridAccumulator(0.0, 0.0, 1.0, 1.0, 0.1, padding=0)
    acc.add_rays([[0.5, 0.5]], [[50.0, 0.5]], True)
    assert acc.hits.sum() == 0 and acc.passes[5, 5:].all()


def test_occupied_ratio_outvotes_passes():
    acc = GridAccumulator(0.0, 0.0, 1.0, 1.0, 0.1, padding=0)
    for _ in range(3):
        acc.add_rays([[0.05, 0.05]], [[0.95, 0.05]], False)  # passes through cell 5
    acc.add_rays([[0.05, 0.05]], [[0.55, 0.05]], True)  # one hit in cell 5
    assert acc.to_map(crop=False, occupied_ratio=0.25).grid[0, 5] == OCCUPIED
    assert acc.to_map(crop=False, occupied_ratio=0.5).grid[0, 5] == FREE


def test_scans_of_a_square_room():
    # a robot at the centre of a 4 x 4 m room, 360 beams: walls occupied, inside free
    a = np.linspace(-np.pi, np.pi, 720, endpoint=False)
    r = 2.0 / np.maximum(np.abs(np.cos(a)), np.abs(np.sin(a)))
    m = map_from_scans(np.array([[0.0, 0.0, 0.0]]), r[None, :] - 1e-6, a, resolution=0.1)
    rc = m.world_to_cell(np.array([[0.0, 0.0], [1.0, 1.0], [-1.5, 0.5]]))
    assert np.all(m.grid[rc[:, 0], rc[:, 1]] == FREE)
    wall = m.world_to_cell(np.array([[1.99, 0.3], [-0.7, -1.99], [-1.99, 1.2]]))
    assert np.all(m.grid[wall[:, 0], wall[:, 1]] == OCCUPIED)
    assert m.occupied_mask().sum() == pytest.approx(4 * 40, rel=0.1)


def test_no_return_beams_free_up_to_a_cap():
    a = np.array([0.0])
    m = map_from_scans(np.array([[0.0, 0.0, 0.0]]), np.array([[np.inf]]), a, resolution=0.1, no_return_free=0.95)
    assert m.free_mask().sum() == 10 and m.occupied_mask().sum() == 0
    with pytest.raises(InputError, match="no range returns"):
        map_from_scans(np.array([[0.0, 0.0, 0.0]]), np.array([[np.inf]]), a)
