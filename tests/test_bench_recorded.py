"""Recorded CARMEN logs as benchmark scenes: carmen:PATH, real-2d:DIR, keys, names, warnings, errors."""

import dataclasses
import gzip
import json
import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from topoeval.bench import make_spec, run_bench
from topoeval.bench.compare import compare_runs
from topoeval.bench.recorded import scene_labels
from topoeval.bench.stages import episode_key
from topoeval.cli import main
from topoeval.errors import TopoevalError
from topoeval.recorded import carmen_episode, write_carmen
from topoeval.recorded.carmen_clock import ClockWarning
from topoeval.sim import open_episode

from _simworld import room_scans

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
ACES = DATA / "carmen" / "aces-corrected.log.gz"
TOPOEVAL = shutil.which("topoeval") or str(Path(sys.executable).with_name("topoeval"))


def _room_log(path, n=24, *, times=None, compress=False):
    """A robot crossing a 6 x 4 m room (walls at x = +-3, y = +-2): 180 beams over 180 degrees."""
    t, ranges, poses, _ = room_scans(n, times)
    return write_carmen(path, timestamps=t, ranges=ranges, laser_poses=poses, compress=compress)


def _records(out):
    return {r["case"]: r for r in (json.loads(p.read_text()) for p in (Path(out) / "cases").glob("*.json"))}


def test_bench_on_a_log_through_the_installed_command(tmp_path):
    log = _room_log(tmp_path / "logs" / "room-corrected.log")
    out = tmp_path / "res"
    cmd = [TOPOEVAL, "bench", "--scene", f"carmen:{log}", "--method", "localgrid", "--seed", "0", "--out", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    recs = _records(out)
    assert sorted(r["condition"] for r in recs.values()) == ["gt", "paper"]
    for r in recs.values():
        assert r["status"] == "ok" and r["scene"] == "room-corrected" and r["scene_source"] == f"carmen:{log}"
        assert r["values"]["components"] == 1
    table = (out / "tables" / "success.md").read_text()
    report = (out / "report.html").read_text()
    assert "| room-corrected |" in table and "room-corrected" in report and "recorded logs (carmen:)" in report
    episodes = sorted((out / "cache" / "episodes").glob("*.episode"))
    assert len(episodes) == 1  # one episode serves both conditions
    ep = open_episode(episodes[0])
    assert ep.meta["source"] == "carmen" and ep.meta["noise"]["name"] == "paper" and len(ep) == 24
    # a rerun resumes: nothing is made again
    stamps = {p: p.stat().st_mtime_ns for p in (out / "cache").rglob("*") if p.is_file()}
    again = run_bench(make_spec(scenes=[f"carmen:{log}"], methods=["localgrid"], seeds=[0]), out)
    assert {r["case"] for r in again} == recs.keys() and all(r["status"] == "ok" for r in again)
    assert {p: p.stat().st_mtime_ns for p in (out / "cache").rglob("*") if p.is_file()} == stamps
    # precomputed graphs of a log are found under its name in the tables
    mine = tmp_path / "mine" / "room-corrected"
    mine.mkdir(parents=True)
    for condition in ("gt", "paper"):
        shutil.copy(next((out / "cache" / "graphs").glob(f"*__{condition}__s0-*.json")), mine / f"{condition}.json")
    theirs = run_bench(make_spec(scenes=[f"carmen:{log}"], methods=[f"graphs:{mine.parent}"], seeds=[0]), tmp_path / "res2")
    assert [r["status"] for r in theirs] == ["ok", "ok"], [r.get("error") for r in theirs]
    # compare reads the log's cases as the run's own
    rows, _ = compare_runs([out])
    assert sorted((r["condition"], r["scenes"]) for r in rows) == [("gt", 1), ("paper", 1)]


def test_episode_key_follows_the_content_not_the_path(tmp_path):
    a = _room_log(tmp_path / "a" / "room.log")
    b = tmp_path / "b" / "room.log"
    b.parent.mkdir()
    shutil.copy(a, b)
    c = _room_log(tmp_path / "c" / "room.log", n=20)
    spec = make_spec(scenes=[f"carmen:{a}", f"carmen:{b}", f"carmen:{c}"], methods=["localgrid"])
    ka, kb, kc = (episode_key(spec, s, 0) for s in spec.scenes)
    assert ka == kb != kc
    assert episode_key(spec, spec.scenes[0], 1) != ka  # and the seed
    other = make_spec(scenes=[f"carmen:{a}"], methods=["localgrid"], max_length_m=2.0)
    assert episode_key(other, other.scenes[0], 0) != ka  # and the settings it depends on
    # two logs of one name get their folder's name in the tables
    assert [scene_labels(spec.scenes)[s] for s in spec.scenes] == ["a/room", "b/room", "c/room"]


def test_scene_names():
    assert scene_labels(("carmen:x/aces-corrected.log.gz", "house-1", "carmen:y/house-1.log")) == {
        "carmen:x/aces-corrected.log.gz": "aces-corrected", "house-1": "house-1", "carmen:y/house-1.log": "y/house-1"}


def test_real_2d_folder_and_spec_file(tmp_path):
    logs = tmp_path / "logs"
    _room_log(logs / "b.log.gz", compress=True)
    _room_log(logs / "a.log")
    (logs / "notes.txt").write_text("not a log\n")
    spec = make_spec(scenes=[f"real-2d:{logs}", "house-1"], methods=["localgrid"])
    assert spec.scenes == (f"carmen:{logs / 'a.log'}", f"carmen:{logs / 'b.log.gz'}", "house-1")
    cfg = tmp_path / "bench.yaml"
    cfg.write_text(f"scenes: [real-2d:{logs}]\nmethods: [localgrid]\n")
    assert make_spec(config_file=cfg).scenes == spec.scenes[:2]


@pytest.mark.parametrize("scene, message", [
    ("carmen:{tmp}/nope.log", "nope.log: file not found"),
    ("carmen:{tmp}/notes.txt", "not a CARMEN laser log (no FLASER line)"),
    ("carmen:{tmp}/binary.log.gz", "not a CARMEN log (not text)"),
    ("carmen:{tmp}/empty", "is a folder (for every log in it use real-2d:"),
    ("real-2d:{tmp}/empty", "no CARMEN logs (*.log, *.log.gz) in"),
    ("real-2d:{tmp}/nope", "is not a folder of CARMEN logs"),
    ("{tmp}/room.log", "a CARMEN log is given as carmen:"),
])
def test_bad_scene_is_one_line_before_any_work(tmp_path, capsys, scene, message):
    (tmp_path / "notes.txt").write_text("PARAM x 1 host 0\n" + "hello world\n" * 300)
    (tmp_path / "binary.log.gz").write_bytes(gzip.compress(bytes(range(256)) * 4))
    (tmp_path / "empty").mkdir()
    _room_log(tmp_path / "room.log", n=2)
    out = tmp_path / "res"
    assert main(["bench", "--scene", scene.format(tmp=tmp_path), "--method", "localgrid", "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and message in err and "\n" not in err
    assert not out.exists()


def test_every_registered_mapper_runs_on_a_laser_log(tmp_path):
    log = _room_log(tmp_path / "room.log")
    spec = make_spec(scenes=[f"carmen:{log}"], seeds=[0], conditions=["paper"])  # every registered mapper
    records = run_bench(dataclasses.replace(spec, overlays=False), tmp_path / "res")
    assert len(records) == len(spec.methods) >= 5
    assert {r["method"] for r in records if r["status"] != "ok"} == set(), [r.get("error") for r in records]
    assert len({r["case"].split("__")[0] for r in records}) == 1 and records[0]["case"].startswith("room-")


def test_clock_warning_once_per_log(tmp_path):
    log = _room_log(tmp_path / "coarse.log", times=np.zeros(24))
    spec = make_spec(scenes=[f"carmen:{log}"], methods=["localgrid"], seeds=[0, 1])
    for _ in range(2):  # the run that makes the episodes, and the one that resumes
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            records = run_bench(spec, tmp_path / "res")
        assert [r["status"] for r in records] == ["ok"] * 4
        clock = [w for w in caught if issubclass(w.category, ClockWarning)]
        assert len(clock) == 1 and "all 24 scan times are 0" in str(clock[0].message)
    # the map and corrected poses are the same for every seed: one ground truth serves both
    assert len(list((tmp_path / "res" / "cache" / "episodes").glob("*.episode"))) == 2
    assert len(list((tmp_path / "res" / "cache" / "ground_truth").glob("*.npz"))) == 1


def test_max_length_cuts_the_log(tmp_path):
    log = _room_log(tmp_path / "room.log")  # 24 scans over 3.16 m
    ep = open_episode(carmen_episode(log, tmp_path / "cut.episode", noise="none", max_length_m=1.0))
    seg = np.linalg.norm(np.diff(ep.gt_trajectory().positions[:, :2], axis=0), axis=1)
    assert 1 < len(ep) < 24 and seg.sum() <= 1.0 < seg.sum() + np.hypot(3, 1) / 23 + 1e-9
    with pytest.raises(TopoevalError, match="max length must be positive"):
        carmen_episode(log, tmp_path / "bad.episode", max_length_m=0.0)


@pytest.mark.skipif(not ACES.exists(), reason="needs ../shared/data/carmen/aces-corrected.log.gz")
def test_bench_on_aces(tmp_path):
    out = tmp_path / "res"
    cmd = [TOPOEVAL, "bench", "--scene", f"carmen:{ACES}", "--method", "localgrid", "--seed", "0",
           "--max-length", "30", "--out", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env={**os.environ, "COLUMNS": "200"})
    assert proc.returncode == 0, proc.stderr
    recs = list(_records(out).values())
    assert len(recs) == 2 and all(r["status"] == "ok" and r["scene"] == "aces-corrected" for r in recs)
    assert "warning" not in proc.stderr  # its clock orders the scans
