"""`topoeval bench` end to end through the real CLI, on a tiny benchmark."""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from topoeval.cli import main

TESTS = Path(__file__).parent
CRUMBS = "plugin_mappers:Breadcrumbs"
SCENES = ["apartment-1", "apartment-2"]
BASE = ["--scene", SCENES[0], "--scene", SCENES[1], "--sensor", "lidar", "--max-length", "6",
        "--set", "nav_pairs=60"]


@pytest.fixture(autouse=True)
def _plugins_importable(monkeypatch):
    # worker processes import the test mappers by their dotted path
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]))


def bench(out, *extra):
    return main(["bench", "--out", str(out), *BASE, *extra])


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """Two scenes, two mappers (one built in, one loaded by dotted path), both conditions."""
    os.environ["PYTHONPATH"] = os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")])
    out = tmp_path_factory.mktemp("bench")
    assert main(["bench", "--out", str(out), *BASE, "--method", "skeleton", "--method", CRUMBS]) == 0
    return out


def records(out):
    return [json.loads(p.read_text()) for p in sorted((out / "cases").glob("*.json"))]


def test_every_table_and_figure(tiny):
    for name in ("summary.csv", "summary.md", "summary.tex", "report.html", "failures.md", "spec.json"):
        assert (tiny / name).stat().st_size > 0, name
    for metric in ("components", "coverage", "consistency", "p_obstacle", "success", "spl"):
        for kind in ("csv", "md", "tex"):
            assert (tiny / "tables" / f"{metric}.{kind}").exists()
    assert len(list((tiny / "figures" / "overlays").glob("*.png"))) == 2 * 2 * 2
    rows = list(csv.DictReader((tiny / "summary.csv").open()))
    assert {(r["method"], r["condition"]) for r in rows} == {(m, c) for m in ("skeleton", CRUMBS) for c in ("gt", "paper")}
    assert all(r["scenes"] == "2" and r["failed"] == "0" for r in rows)
    html = (tiny / "report.html").read_text()
    assert "data:image/webp;base64" in html and "http" not in html.split("<body>")[1].split("data:image")[0]


def test_values_equal_a_direct_evaluation(tiny):
    from topoeval.config import EvalConfig
    from topoeval.graphio import load_graph
    from topoeval.metrics import evaluate
    from topoeval.sim import open_episode

    rec = next(r for r in records(tiny) if r["method"] == "skeleton" and r["condition"] == "paper")
    graph_file = next((tiny / "cache" / "graphs").glob(f"{rec['case']}-*.json"))
    ep = open_episode(json.loads(Path(rec["eval"]).read_text())["inputs"]["episode"])
    direct = evaluate(load_graph(graph_file), ep.gt_map, ep.gt_trajectory(), ep.odom_trajectory(), EvalConfig(nav_pairs=60))
    assert direct.values == rec["values"]
    rows = list(csv.DictReader((tiny / "tables" / "success.csv").open()))
    col = "skeleton (paper)"
    assert float(next(r for r in rows if r["scene"] == rec["scene"])[col]) == pytest.approx(direct["success"])


def test_rerun_recomputes_nothing(tiny):
    before = {p: p.stat().st_mtime_ns for p in (tiny / "cache").rglob("*") if p.is_file()}
    assert main(["bench", "--out", str(tiny), *BASE, "--method", "skeleton", "--method", CRUMBS]) == 0
    after = {p: p.stat().st_mtime_ns for p in (tiny / "cache").rglob("*") if p.is_file()}
    assert before == after
    assert all("map" not in r["timings"] and "evaluate" not in r["timings"] for r in records(tiny))


def test_interrupted_run_resumes(tmp_path):
    cmd = [sys.executable, "-m", "topoeval", "bench", "--out", str(tmp_path), *BASE, "--method", CRUMBS,
           "--method", "skeleton"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline and len(list((tmp_path / "cases").glob("*.json"))) < 2:
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "cache").rglob("*") if p.is_file()}
    assert done, "nothing finished before the kill"
    # whatever the kill interrupted, no result file is half written
    for p in list((tmp_path / "cases").glob("*.json")) + list((tmp_path / "cache" / "evals").glob("*.json")):
        json.loads(p.read_text())
    assert main(["bench", "--out", str(tmp_path), *BASE, "--method", CRUMBS, "--method", "skeleton"]) == 0
    after = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "cache").rglob("*") if p.is_file()}
    assert all(after[name] == mtime for name, mtime in done.items())
    assert len(records(tmp_path)) == 8 and all(r["status"] == "ok" for r in records(tmp_path))


def test_a_failing_case_is_recorded_and_the_rest_go_on(tmp_path, capsys):
    from topoeval.scenes import get_scene, scene_trajectory

    xs = sorted(scene_trajectory(get_scene(s), seed=0).positions[0, 0] for s in SCENES)
    cfg = tmp_path / "bench.yaml"
    cfg.write_text(f"method_params:\n  '{CRUMBS}': {{fail_if_start_x_below: {(xs[0] + xs[1]) / 2}}}\n")
    code = bench(tmp_path / "r", "--method", CRUMBS, "--config", str(cfg))
    assert code == 3
    recs = records(tmp_path / "r")
    failed = [r for r in recs if r["status"] != "ok"]
    assert len(recs) == 4 and len(failed) == 2 and {r["condition"] for r in failed} == {"gt", "paper"}
    assert all("refusing a start" in r["error"] and r["stage"] == "map" for r in failed)
    assert "refusing a start" in (tmp_path / "r" / "failures.md").read_text()
    assert "refusing a start" in (tmp_path / "r" / "report.html").read_text()


def test_parallel_and_dask_give_the_same_numbers(tiny, tmp_path):
    pytest.importorskip("distributed")
    for backend in ("local", "dask"):
        out = tmp_path / backend
        assert main(["bench", "--out", str(out), *BASE, "--method", "skeleton", "--method", CRUMBS,
                     "--jobs", "2", "--backend", backend]) == 0
        assert (out / "summary.csv").read_text() == (tiny / "summary.csv").read_text()


def test_compare(tiny, tmp_path):
    assert main(["compare", str(tiny), str(tiny), "--label", "a", "--label", "b", "--out", str(tmp_path)]) == 0
    rows = list(csv.DictReader((tmp_path / "compare.csv").open()))
    assert len(rows) == 8 and rows[0]["run/method"].startswith("a/")
    assert (tmp_path / "compare.png").stat().st_size > 1000
    assert main(["compare", str(tmp_path / "nothing")]) == 1


def test_bad_bench_arguments(tmp_path):
    from test_hostile_inputs import run_cli

    # through the installed executable: each is a user error (exit 1, one line), found before any work
    for args, message in (
        (["--scene", "nowhere-9", "--method", CRUMBS], "error: unknown scene 'nowhere-9': "),
        ([*BASE, "--method", "no-such-mapper"], "error: unknown mapper 'no-such-mapper' (choose from appearance,"),
        ([*BASE, "--condition", "sideways"], "error: --condition has unknown condition 'sideways' (known: gt, paper)"),
    ):
        rc, out, err, _ = run_cli(["bench", "--out", str(tmp_path / "r"), *args], tmp_path, timeout=60)
        assert (rc, out, err.count("\n")) == (1, "", 1) and err.startswith(message), err
        assert not (tmp_path / "r").exists()
