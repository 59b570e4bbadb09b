import numpy as np
import pytest

from topoeval.errors import TopoevalError
from topoeval.trajectory import Trajectory, read_tum, write_tum, yaw_to_quat


def test_tum_round_trip(tmp_path):
    t = Trajectory.from_planar([0.0, 0.5, 1.0], [[0, 0, 0], [1, 0, 0.5], [2, 1, 1.0]], z=0.2)
    write_tum(t, tmp_path / "a.tum")
    back = read_tum(tmp_path / "a.tum")
    assert np.allclose(back.positions, t.positions) and np.allclose(back.yaw, [0, 0.5, 1.0])
    assert back.is_planar()


def test_reads_comments_and_commas(tmp_path):
    (tmp_path / "a.tum").write_text("# header\n0 1 2 3 0 0 0 1\n\n1,1,2,3,0,0,0,1 # tail\n")
    t = read_tum(tmp_path / "a.tum")
    assert len(t) == 2 and t.positions[1].tolist() == [1, 2, 3]


@pytest.mark.parametrize("text, match", [
    ("0 1 2 3 0 0 0\n", "expected 8 numbers"),
    ("0 1 2 x 0 0 0 1\n", "not a number"),
    ("", "no poses"),
    ("1 0 0 0 0 0 0 1\n0 0 0 0 0 0 0 1\n", "increase"),
    ("0 0 0 0 0 0 0 0\n", "zero quaternion"),
    ("0 nan 0 0 0 0 0 1\n", "NaN"),
])
def test_bad_files(tmp_path, text, match):
    (tmp_path / "a.tum").write_text(text)
    with pytest.raises(TopoevalError, match=match):
        read_tum(tmp_path / "a.tum")


def test_interpolation_and_tolerance():
    t = Trajectory.from_planar([0.0, 1.0], [[0, 0, 0], [2, 0, np.pi / 2]])
    pos, q = t.poses_at([0.5])
    assert np.allclose(pos, [[1, 0, 0]]) and np.allclose(q, yaw_to_quat(np.array([np.pi / 4])))
    pos, _ = t.poses_at([1.04], tolerance=0.05)  # just past the end: the end pose
    assert np.allclose(pos, [[2, 0, 0]])
    with pytest.raises(TopoevalError, match="no pose within"):
        t.poses_at([1.2], tolerance=0.05)
    with pytest.raises(TopoevalError, match="no pose within"):
        t.poses_at([0.5], tolerance=0.05, interpolate=False)
    pos, _ = t.poses_at([0.97], tolerance=0.05, interpolate=False)
    assert np.allclose(pos, [[2, 0, 0]])


def test_3d_poses_matrices():
    q = np.array([[np.sin(np.pi / 4), 0, 0, np.cos(np.pi / 4)]])  # 90 degrees about x
    t = Trajectory(np.array([0.0]), np.array([[1.0, 2.0, 3.0]]), q)
    m = t.matrices_at([0.0])[0]
    assert np.allclose(m[:3, :3] @ [0, 1, 0], [0, 0, 1]) and np.allclose(m[:3, 3], [1, 2, 3])
    assert not t.is_planar()
