import gzip
import json
import zipfile

import numpy as np
import pytest

from topoeval.errors import FormatError, InputError, TopoevalError
from topoeval.maps import OccupancyMap
from topoeval.sim import EpisodeWriter, Frame, open_episode
from topoeval.sim.poses import planar_to_pose7


def _frames(n=23, beams=None, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        k = int(rng.integers(0, 50))
        pts = (rng.normal(size=(k, 3)) * 3).astype(np.float32)
        scan = rng.uniform(0.1, 9, beams).astype(np.float32) if beams else None
        if scan is not None:
            scan[::7] = np.inf
        gt = planar_to_pose7(np.array([[i * 0.1, 0.5, 0.01 * i]]), 0.0)[0]
        od = planar_to_pose7(np.array([[i * 0.11, 0.4, 0.012 * i]]), 0.0)[0]
        out.append((0.5 + i / 15, gt, od, pts, scan))
    return out


def _map():
    g = np.zeros((4, 5), np.uint8)
    g[0] = 1
    g[3, 4] = 2
    return OccupancyMap(g, 0.25, (-1.0, -0.5, 0.0))


def _write(path, frames, **kw):
    beams = frames[0][4]
    spec = {"beams": len(beams), "angle_min": -np.pi, "angle_increment": 2 * np.pi / len(beams),
            "range_min": 0.1, "range_max": 9.0} if beams is not None else None
    with EpisodeWriter(path, meta={"scene": {"name": "t"}, "seed": 3}, gt_map=_map(), scan_spec=spec, **kw) as w:
        for f in frames:
            w.add(*f)
    return path


@pytest.mark.parametrize("chunk_size", [1, 5, 64])
def test_round_trip(tmp_path, chunk_size):
    frames = _frames(beams=12)
    ep = open_episode(_write(tmp_path / "a.episode", frames, chunk_size=chunk_size))
    assert len(ep) == len(frames)
    assert ep.meta["scene"]["name"] == "t" and ep.meta["seed"] == 3 and "numpy" in ep.meta["versions"]
    assert ep.gt_map.shape == (4, 5) and ep.gt_map.resolution == 0.25 and ep.gt_map.origin == (-1.0, -0.5, 0.0)
    np.testing.assert_array_equal(ep.gt_map.grid, _map().grid)
    got = list(ep.frames())
    assert [f.index for f in got] == list(range(len(frames)))
    for f, (t, gt, od, pts, scan) in zip(got, frames):
        assert isinstance(f, Frame) and f.timestamp == t
        np.testing.assert_array_equal(f.gt_pose, gt)
        np.testing.assert_array_equal(f.odom_pose, od)
        assert f.points.dtype == np.float32 and f.points.shape == pts.shape
        np.testing.assert_allclose(f.points, pts, atol=0.0005 + 1e-6)
        np.testing.assert_array_equal(f.scan, scan)
    np.testing.assert_allclose(ep.scan_angles()[:2], [-np.pi, -np.pi + 2 * np.pi / 12])
    gt_traj, od_traj = ep.gt_trajectory(), ep.odom_trajectory()
    np.testing.assert_allclose(gt_traj.planar()[:, 0], [f[1][0] for f in frames])
    np.testing.assert_allclose(od_traj.timestamps, [f[0] for f in frames])


def test_lossless_points_and_no_scan(tmp_path):
    frames = _frames(beams=None)
    ep = open_episode(_write(tmp_path / "a.episode", frames, point_precision=None, chunk_size=4))
    assert ep.scan_spec is None and ep.scan_angles() is None
    for f, fr in zip(ep.frames(), frames):
        np.testing.assert_array_equal(f.points, fr[3])
        assert f.scan is None


def test_large_coordinates_keep_their_precision(tmp_path):
    pts = np.array([[1000.0, -2000.5, 3.25], [-1000.0, 2000.5, 0.0]], np.float32)
    with EpisodeWriter(tmp_path / "a.episode", gt_map=_map()) as w:
        w.add(0.0, np.zeros(3), np.zeros(3), pts)
    f = next(open_episode(tmp_path / "a.episode").frames())
    np.testing.assert_allclose(f.points, pts, atol=0.0005)


def test_frame_ranges_stream_by_chunk(tmp_path):
    frames = _frames(n=40)
    ep = open_episode(_write(tmp_path / "a.episode", frames, chunk_size=8))
    assert len(ep.header["chunks"]) == 5
    assert [f.index for f in ep.frames(13, 19)] == list(range(13, 19))
    assert [f.index for f in ep.frames(38, 100)] == [38, 39]
    assert list(ep.frames(10, 10)) == []


def test_equal_episodes_are_byte_identical(tmp_path):
    a = _write(tmp_path / "a.episode", _frames())
    b = _write(tmp_path / "b.episode", _frames())
    assert a.read_bytes() == b.read_bytes()


def test_writes_atomically(tmp_path):
    path = tmp_path / "a.episode"
    with pytest.raises(RuntimeError, match="interrupted"):
        with EpisodeWriter(path, gt_map=_map(), chunk_size=2) as w:
            for f in _frames(n=5):
                w.add(*f[:4])
            raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []
    # an existing file survives a failed rewrite untouched
    _write(path, _frames(n=3))
    before = path.read_bytes()
    with pytest.raises(InputError, match=r"frame 1: timestamps must increase strictly \(1.0 after 1.0\)"):
        with EpisodeWriter(path, gt_map=_map()) as w:
            w.add(1.0, np.zeros(3), np.zeros(3), np.zeros((0, 3)))
            w.add(1.0, np.zeros(3), np.zeros(3), np.zeros((0, 3)))
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.episode"]


def test_writer_rejects_bad_frames(tmp_path):
    pose = np.array([0, 0, 0, 0, 0, 0, 1.0])
    with EpisodeWriter(tmp_path / "a.episode") as w:
        with pytest.raises(InputError, match="shape"):
            w.add(0.0, pose, pose, np.zeros((3, 2)))
        with pytest.raises(InputError, match="finite"):
            w.add(0.0, pose, pose, np.full((1, 3), np.nan))
        with pytest.raises(InputError, match="gt_pose"):
            w.add(0.0, np.zeros(5), pose, np.zeros((1, 3)))
        with pytest.raises(InputError, match="odom_pose has a zero quaternion"):
            w.add(0.0, pose, np.zeros(7), np.zeros((1, 3)))
        with pytest.raises(InputError, match="scan"):
            w.add(0.0, pose, pose, np.zeros((1, 3)), scan=np.ones(4))
        w.add(0.0, pose, pose, np.zeros((1, 3)))
    ep = open_episode(tmp_path / "a.episode")
    assert len(ep) == 1
    with pytest.raises(TopoevalError, match="no ground-truth map"):
        _ = ep.gt_map


def test_bad_files_name_the_file(tmp_path):
    missing = tmp_path / "missing.episode"
    with pytest.raises(TopoevalError, match="missing.episode: episode file not found"):
        open_episode(missing)
    text = tmp_path / "text.episode"
    text.write_text("hello")
    with pytest.raises(FormatError, match="text.episode: not a topoeval episode"):
        open_episode(text)
    other = tmp_path / "other.episode"
    with zipfile.ZipFile(other, "w") as zf:
        zf.writestr("foo.txt", "x")
    with pytest.raises(FormatError, match="other.episode: not a topoeval episode .no episode.json"):
        open_episode(other)
    newer = tmp_path / "newer.episode"
    with zipfile.ZipFile(newer, "w") as zf:
        zf.writestr("episode.json", json.dumps({"format": "topoeval-episode", "version": 99, "frames": 0, "chunks": []}))
    with pytest.raises(FormatError, match="newer.episode: episode format version 99"):
        open_episode(newer)
    bad_json = tmp_path / "json.episode"
    with zipfile.ZipFile(bad_json, "w") as zf:
        zf.writestr("episode.json", "{not json")
    with pytest.raises(FormatError, match="json.episode: malformed episode header"):
        open_episode(bad_json)
    with pytest.raises(TopoevalError, match="is a directory"):
        open_episode(tmp_path)


def test_damaged_member_is_reported(tmp_path):
    good = _write(tmp_path / "a.episode", _frames(n=10), chunk_size=4)
    damaged = tmp_path / "d.episode"
    with zipfile.ZipFile(good) as src, zipfile.ZipFile(damaged, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "chunks/000001/points.npy":
                data = data[:40]
            dst.writestr(info, data)
    ep = open_episode(damaged)
    with pytest.raises(FormatError, match=r"d.episode: damaged episode.*chunks/000001/points.npy"):
        list(ep.frames())


def test_gzip_is_not_an_episode(tmp_path):
    p = tmp_path / "x.episode"
    p.write_bytes(gzip.compress(b"abc"))
    with pytest.raises(FormatError, match="not a topoeval episode"):
        open_episode(p)
