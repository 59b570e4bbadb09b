import gzip
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from topoeval.errors import FormatError, InputError, TopoevalError
from topoeval.maps import FREE, OCCUPIED
from topoeval.recorded import carmen_episode, read_carmen, write_carmen
from topoeval.recorded.carmen_clock import ClockWarning

from _simworld import room_scans
from topoeval.sim import open_episode

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
ACES = DATA / "carmen" / "aces-corrected.log.gz"


def _square_room_log(n=20):
    """Scans of a 6 x 4 m room (walls at x = +-3, y = +-2) from a robot crossing it."""
    t, ranges, poses, a = room_scans(n)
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


# --- clocks -------------------------------------------------------------------------------------

CARMEN = DATA / "carmen"


def _stream_log(path, scan_times, odom_between=2, odom_time=None, step=0.05, markers=False):
    """A log of FLASER lines `step` m apart along x, each followed by `odom_between` ODOM lines
    (times `odom_time(i, j)`, default the scan's); `markers` adds a marker ODOM after each scan."""
    lines = ["PARAM robot_front_laser_max 10 h 0"]
    for i, t in enumerate(scan_times):
        x = i * step
        lines.append(f"FLASER 3 1.0 2.0 3.0 {x:.6f} 0 0 {x:.6f} 0 0 {t} h {t}")
        if markers:
            lines.append(f"ODOM {x:.6f} 0 0 0 0 0 1.3e-153 h 0")
        for j in range(odom_between):
            ot = t if odom_time is None else odom_time(i, j)
            xo = x + step * (j + 1) / (odom_between + 1)
            lines.append(f"ODOM {xo:.6f} 0 0 0 0 0 {ot} h {ot}")
    path.write_text("\n".join(lines) + "\n")
    return path


def test_working_clock_is_kept(tmp_path, recwarn):
    log = read_carmen(_stream_log(tmp_path / "ok.log", [10.0 + i for i in range(30)],
                                  odom_time=lambda i, j: 10.0 + i + (j + 1) / 3))
    assert len(log) == 30 and log.clock == {"method": "log", "dropped_scans": 0}
    np.testing.assert_allclose(log.timestamps, 10.0 + np.arange(30))
    assert len(log.odom_timestamps) == 60
    assert not [w for w in recwarn if issubclass(w.category, ClockWarning)]


@pytest.mark.parametrize("times, reason", [
    ([0] * 40, "all 40 scan times are 0"),  # orebro
    (["1.01893e+09"] * 40, "all 40 scan times are 1.01893e+09"),  # belgioioso: 6 significant digits
    ([1.13486e+09 + 10_000 * (i // 20) for i in range(40)], "38 of 40 scan times do not increase (2 distinct values)"),
])
def test_clock_that_cannot_order_is_retimed_from_message_order(tmp_path, times, reason):
    path = _stream_log(tmp_path / "coarse.log", times)
    with pytest.warns(ClockWarning, match=r"cannot order the scans \(" + re.escape(reason)):
        log = read_carmen(path)
    assert len(log) == 40 and log.dropped == 0
    assert log.clock["method"] == "messages" and log.clock["reason"] == reason
    # FLASER, ODOM, ODOM, FLASER, ...: every message 0.15 s, the scan first
    np.testing.assert_allclose(log.timestamps, np.arange(40) * 3 * 0.15, atol=1e-9)
    np.testing.assert_allclose(log.odom_timestamps, (np.arange(80) + np.arange(80) // 2 + 1) * 0.15, atol=1e-9)
    # ODOM lines stay between the scans they were logged between
    assert np.all(np.diff(log.odom_timestamps) > 0)
    assert np.all(np.searchsorted(log.timestamps, log.odom_timestamps) == np.arange(80) // 2 + 1)


def test_retiming_never_moves_faster_than_the_speed_limits(tmp_path):
    # 2 m between scans with 3 messages between: 0.45 s by message order, 2 s at 1 m/s
    with pytest.warns(ClockWarning):
        log = read_carmen(_stream_log(tmp_path / "fast.log", [0] * 5, step=2.0))
    np.testing.assert_allclose(np.diff(log.timestamps), 2.0)
    assert log.clock["slowed_steps"] == 4
    # the ODOM lines between two scans keep their share of the interval
    np.testing.assert_allclose(log.odom_timestamps[:2], [2.0 / 3, 4.0 / 3])


def test_stated_scan_rate(tmp_path):
    path = _stream_log(tmp_path / "zero.log", [0] * 10)
    with pytest.warns(ClockWarning, match="scans at 4 Hz"):
        log = read_carmen(path, scan_rate=4.0)
    assert log.clock["method"] == "scan-rate" and log.clock["scan_rate"] == 4.0
    np.testing.assert_allclose(log.timestamps, np.arange(10) * 0.25)
    np.testing.assert_allclose(log.odom_timestamps[:2], [0.25 / 3, 0.5 / 3])
    ok = read_carmen(_stream_log(tmp_path / "ok.log", np.arange(10) * 2.0), clock="scan-rate", scan_rate=4.0)
    assert ok.clock == {"method": "scan-rate", "scan_rate": 4.0, "reason": "asked for"}
    with pytest.raises(InputError, match="needs a scan rate"):
        read_carmen(path, clock="scan-rate")
    with pytest.raises(TopoevalError, match="clock must be one of"):
        read_carmen(path, clock="wall")


def test_few_repeated_times_are_dropped_with_a_warning_beyond_a_handful(tmp_path, recwarn):
    t = np.arange(1000, dtype=float)
    t[[10, 20, 30]] = t[[9, 19, 29]]
    log = read_carmen(_stream_log(tmp_path / "three.log", t, odom_between=0))
    assert len(log) == 997 and log.dropped == 3 and log.clock["method"] == "log"
    assert not [w for w in recwarn if issubclass(w.category, ClockWarning)]
    t[100:106] = 99.0
    with pytest.warns(ClockWarning, match=r"dropped 9 of 1000 scans whose time does not increase \(9 of 1000"):
        log = read_carmen(_stream_log(tmp_path / "nine.log", t, odom_between=0))
    assert len(log) == 991 and log.clock == {"method": "log", "dropped_scans": 9,
                                             "reason": "9 of 1000 scan times do not increase (991 distinct values)"}
    # above 1% of the scans, the clock cannot order them: re-timed instead
    t[200:202] = 199.0
    with pytest.warns(ClockWarning, match=r"cannot order the scans \(11 of 1000"):
        assert len(read_carmen(_stream_log(tmp_path / "eleven.log", t, odom_between=0))) == 1000


def test_log_clock_that_would_drop_many_scans_is_refused(tmp_path):
    path = _stream_log(tmp_path / "zero.log", [0] * 20)
    with pytest.raises(InputError, match=r"zero.log: the log's clock would drop 19 of 20 scans .*--allow-drop"):
        read_carmen(path, clock="log")
    with pytest.warns(ClockWarning, match="dropped 19 of 20"):
        assert len(read_carmen(path, clock="log", allow_drop=True)) == 1


def test_marker_odom_lines_are_not_odometry(tmp_path):
    with pytest.warns(ClockWarning):
        log = read_carmen(_stream_log(tmp_path / "m.log", [0] * 6, odom_between=1, markers=True))
    assert len(log.odom) == 6  # the six markers (garbage times, the scan's pose) are skipped
    np.testing.assert_allclose(log.timestamps, np.arange(6) * 0.3)


def test_retimed_episode_says_how_times_were_made(tmp_path):
    path = _stream_log(tmp_path / "zero.log", [0] * 12)
    with pytest.warns(ClockWarning):
        ep = open_episode(carmen_episode(path, tmp_path / "z.episode", noise="none", odometry="odom"))
    assert len(ep) == 12 and np.all(np.diff(ep.timestamps) > 0)
    assert ep.meta["clock"]["method"] == "messages" and ep.meta["log"]["dropped_scans"] == 0
    # the ODOM lines interpolated at the re-timed scans: 0.05 m a scan (the first scan precedes every ODOM line)
    np.testing.assert_allclose(np.diff(ep.odom_poses[1:, 0]), 0.05, atol=1e-6)


@pytest.mark.parametrize("name, scans, method", [
    ("aces", 440, "log"), ("fhw", 488, "log"), ("freiburg-101", 292, "log"),
    ("belgioioso", 395, "messages"), ("orebro", 237, "messages"),
])
def test_shared_logs_keep_their_scans(name, scans, method):
    path = CARMEN / f"{name}-corrected.log.gz"
    if not path.exists():
        pytest.skip("../shared/data is not available")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        log = read_carmen(path)
    assert len(log) == scans and log.dropped == 0 and log.clock["method"] == method
    assert np.all(np.diff(log.timestamps) > 0) and np.all(np.diff(log.odom_timestamps) > 0)
    assert len([w for w in caught if issubclass(w.category, ClockWarning)]) == (method != "log")


@pytest.mark.skipif(not (CARMEN / "fhw-corrected.log.gz").exists(), reason="../shared/data is not available")
def test_message_order_matches_a_working_clock():
    # on a log whose clock works, re-timing from message order gives nearly the same scan intervals
    true = read_carmen(CARMEN / "fhw-corrected.log.gz")
    est = read_carmen(CARMEN / "fhw-corrected.log.gz", clock="messages")
    a, b = np.diff(true.timestamps), np.diff(est.timestamps)
    assert np.corrcoef(a, b)[0, 1] > 0.99 and 0.9 < b.sum() / a.sum() < 1.1


@pytest.mark.skipif(not (CARMEN / "orebro-corrected.log.gz").exists(), reason="../shared/data is not available")
def test_orebro_episode(tmp_path):
    with pytest.warns(ClockWarning, match="all 237 scan times are 0"):
        ep = open_episode(carmen_episode(CARMEN / "orebro-corrected.log.gz", tmp_path / "o.episode", map_resolution=0.1))
    assert len(ep) == 237 and np.all(np.diff(ep.timestamps) > 0)
    assert ep.meta["clock"]["method"] == "messages"


def test_cli_prints_the_clock_warning_and_info(tmp_path):
    import shutil
    import subprocess
    import sys

    exe = shutil.which("topoeval") or str(Path(sys.executable).with_name("topoeval"))
    log = _stream_log(tmp_path / "zero.log", [0] * 12)
    done = subprocess.run([exe, "episode", "from-carmen", str(log), "-o", str(tmp_path / "z.episode"), "-q"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "warning:" in done.stderr and "all 12 scan times are 0" in done.stderr
    info = subprocess.run([exe, "episode", "info", str(tmp_path / "z.episode")], capture_output=True, text=True, timeout=300)
    assert "re-timed from message order" in info.stdout
    refused = subprocess.run([exe, "episode", "from-carmen", str(log), "-o", str(tmp_path / "y.episode"), "-q",
                              "--clock", "log"], capture_output=True, text=True, timeout=300)
    assert refused.returncode == 1 and "would drop 11 of 12 scans" in refused.stderr
    assert not (tmp_path / "y.episode").exists()
