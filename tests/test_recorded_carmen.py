import gzip
from pathlib import Path

import numpy as np
import pytest

from topoeval.errors import FormatError, InputError, TopoevalError
from topoeval.maps import FREE, OCCUPIED
from topoeval.recorded import carmen_episode, read_carmen, write_carmen
from topoeval.sim import open_episode

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
ACES = DATA / "carmen" / "aces-corrected.log.gz"


def _square_room_log(n=20):
    """Scans of a 6 x 4 m room (walls at x = +-3, y = +-2) from a robot crossing it."""
    a = np.linspace(-np.pi / 2, np.pi / 2, 180)
    t = 100.0 + np.arange(n) * 0.2
    poses = np.column_stack([np.linspace(-1.5, 1.5, n), np.linspace(-0.5, 0.5, n), np.linspace(0.0, 0.4, n)])
    ranges = np.empty((n, 180))
    for i, (x, y, th) in enumerate(poses):
        d = np.column_stack([np.cos(th + a), np.sin(th + a)])
        with np.errstate(divide="ignore"):
            tx = np.where(d[:, 0] > 0, (3 - x) / d[:, 0], (-3 - x) / d[:, 0])
            ty = np.where(d[:, 1] > 0, (2 - y) / d[:, 1], (-2 - y) / d[:, 1])
        ranges[i] = np.minimum(np.abs(tx), np.abs(ty))
    ranges[:, 5] = np.inf  # a beam with no return
    return t, ranges, poses, a


def test_round_trip(tmp_path):
    t, r, p, a = _square_room_log()
    odo = p + [0.1, 0.0, 0.01]
    for compress in (False, True):
        path = write_carmen(tmp_path / f"room{compress}.log", timestamps=t, ranges=r, laser_poses=p, odom_poses=odo,
                            compress=compress)
        log = read_carmen(path)
        assert len(log) == 20 and log.beams == 180
        np.testing.assert_allclose(log.timestamps, t)
        np.testing.assert_allclose(log.laser_poses, p, atol=1e-6)
        np.testing.assert_allclose(log.odom_poses, odo, atol=1e-6)
        assert log.max_range() == pytest.approx(np.nanmax(r[np.isfinite(r)]), abs=1e-4)
        assert log.fov() == pytest.approx(np.pi)


def test_episode_from_log(tmp_path):
    t, r, p, a = _square_room_log()
    log = write_carmen(tmp_path / "room.log", timestamps=t, ranges=r, laser_poses=p, odom_poses=p + [0.3, 0.0, 0.0])
    ep = open_episode(carmen_episode(log, tmp_path / "room.episode", noise="none", map_resolution=0.1))
    assert len(ep) == 20 and ep.meta["source"] == "carmen" and ep.meta["sensor"]["scan"]["beams"] == 180
    np.testing.assert_allclose(ep.gt_trajectory().planar(), p, atol=1e-6)
    # the log's odometry, moved to start at the ground truth: here the same motion
    np.testing.assert_allclose(ep.odom_poses, ep.gt_poses, atol=1e-6)
    f = next(ep.frames(3, 4))
    valid = np.isfinite(r[3]) & (r[3] < ep.meta["sensor"]["max_range"])
    assert len(f.points) == valid.sum() and np.isinf(f.scan[5])
    np.testing.assert_allclose(f.points[:, 0], r[3][valid] * np.cos(a[valid]), atol=2e-3)
    np.testing.assert_allclose(f.points[:, 2], 0.3)
    m = ep.gt_map
    inside = m.world_to_cell(np.array([[0.0, 0.0], [2.0, 1.0], [-1.0, -1.0]]))
    assert np.all(m.grid[inside[:, 0], inside[:, 1]] == FREE)
    walls = m.world_to_cell(np.array([[2.99, 0.0], [0.0, 1.99], [0.5, -1.99]]))
    assert np.all(m.grid[walls[:, 0], walls[:, 1]] == OCCUPIED)


def test_noise_on_top_is_seeded(tmp_path):
    t, r, p, a = _square_room_log()
    log = write_carmen(tmp_path / "room.log", timestamps=t, ranges=r, laser_poses=p)
    e1 = open_episode(carmen_episode(log, tmp_path / "a.episode", noise="white", seed=1, noise_options={"sigma_w": 0.5}))
    e2 = open_episode(carmen_episode(log, tmp_path / "b.episode", noise="white", seed=1, noise_options={"sigma_w": 0.5}))
    e3 = open_episode(carmen_episode(log, tmp_path / "c.episode", noise="white", seed=2, noise_options={"sigma_w": 0.5}))
    np.testing.assert_array_equal(e1.odom_poses, e2.odom_poses)
    assert not np.allclose(e1.odom_poses, e3.odom_poses)
    assert not np.allclose(e1.odom_poses, e1.gt_poses)


def test_bad_logs_name_the_file(tmp_path):
    with pytest.raises(TopoevalError, match="nope.log: CARMEN log not found"):
        read_carmen(tmp_path / "nope.log")
    empty = tmp_path / "empty.log"
    empty.write_text("")
    with pytest.raises(FormatError, match="empty.log: not a CARMEN laser log"):
        read_carmen(empty)
    odom_only = tmp_path / "odom.log"
    odom_only.write_text("ODOM 0 0 0 0 0 0 1.0 host 1.0\nNEFF 3\n")
    with pytest.raises(FormatError, match="odom.log: not a CARMEN laser log, no FLASER lines .found 1 NEFF"):
        read_carmen(odom_only)
    short = tmp_path / "short.log"
    short.write_text("FLASER 3 1.0 2.0 3.0 0 0 0 0 0 0 5.0 host 5.0\nFLASER 3 1.0 2.0 0 0 0\n")
    with pytest.raises(FormatError, match="short.log:2: FLASER with 3 readings needs 12 fields"):
        read_carmen(short)
    word = tmp_path / "word.log"
    word.write_text("FLASER 3 1.0 two 3.0 0 0 0 0 0 0 5.0 host 5.0\n")
    with pytest.raises(FormatError, match="word.log:1: malformed FLASER line"):
        read_carmen(word)
    changing = tmp_path / "changing.log"
    changing.write_text("FLASER 1 1.0 0 0 0 0 0 0 5.0 h 5.0\nFLASER 2 1.0 1.0 0 0 0 0 0 0 6.0 h 6.0\n")
    with pytest.raises(FormatError, match="changing.log:2: FLASER has 2 readings, earlier lines 1"):
        read_carmen(changing)
    truncated = tmp_path / "trunc.log.gz"
    lines = "".join(f"FLASER 1 {i * 0.37:.3f} 0 0 0 0 0 0 {i}.0 h {i}.0\n" for i in range(1, 5000))
    truncated.write_bytes(gzip.compress(lines.encode())[:3000])
    with pytest.raises(FormatError, match="trunc.log.gz: damaged gzip data"):
        read_carmen(truncated)
    binary = tmp_path / "binary.log"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(FormatError, match="binary.log: not a CARMEN text log"):
        read_carmen(binary)


def test_odometry_option_is_checked(tmp_path):
    t, r, p, a = _square_room_log()
    log = write_carmen(tmp_path / "room.log", timestamps=t, ranges=r, laser_poses=p)
    with pytest.raises(TopoevalError, match="odometry must be log, odom or gt"):
        carmen_episode(log, tmp_path / "a.episode", odometry="wheels")
    with pytest.raises(InputError, match="needs ODOM lines"):
        carmen_episode(log, tmp_path / "a.episode", odometry="odom")
    assert not (tmp_path / "a.episode").exists()


@pytest.mark.skipif(not ACES.exists(), reason="../shared/data is not available")
def test_aces3_log(tmp_path):
    log = read_carmen(ACES)
    assert len(log) == 440 and log.beams == 180 and log.max_range() == 50.0
    assert len(log.odom_timestamps) == 7374  # 7814 ODOM lines less the 440 zero-timestamp markers
    assert log.skipped == {"NEFF": 440}
    ep = open_episode(carmen_episode(ACES, tmp_path / "aces.episode", noise="paper", seed=0))
    gt = ep.gt_trajectory()
    assert len(ep) == 440
    assert gt.path_length() == pytest.approx(323.16, abs=0.01)
    m = ep.gt_map
    assert m.resolution == 0.05 and 1000 < m.width < 1300 and 1000 < m.height < 1300
    assert m.occupied_mask().sum() > 10_000 and m.free_mask().sum() > 200_000
    # every ground-truth pose lies on free space of the map built from the scans
    rc = m.world_to_cell(gt.positions[:, :2])
    assert np.mean(m.grid[rc[:, 0], rc[:, 1]] == FREE) > 0.99
    # the log's odometry equals its corrected poses, so the drift is the simulated noise alone
    drift = np.linalg.norm(ep.odom_poses[:, :2] - ep.gt_poses[:, :2], axis=1)
    assert drift[0] == 0.0 and drift[-1] > 1.0
    exact = open_episode(carmen_episode(ACES, tmp_path / "exact.episode", noise="none"))
    np.testing.assert_allclose(exact.odom_trajectory().positions, exact.gt_trajectory().positions, atol=1e-6)
    dyaw = exact.odom_trajectory().yaw - exact.gt_trajectory().yaw
    np.testing.assert_allclose(np.angle(np.exp(1j * dyaw)), 0.0, atol=1e-6)
    odom_lines = open_episode(carmen_episode(ACES, tmp_path / "odom.episode", noise="none", odometry="odom"))
    assert np.linalg.norm(odom_lines.odom_poses[:, :2] - odom_lines.gt_poses[:, :2], axis=1).max() < 5.0
