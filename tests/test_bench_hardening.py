"""`topoeval bench` and `compare` under hostile input and a hostile machine: bad settings, stale
caches, colliding names, killed workers, a full disk, read-only folders, names that break formats."""

import csv
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from topoeval.bench import make_spec, run_bench, write_outputs

TESTS = Path(__file__).parent
CRUMBS = "plugin_mappers:Breadcrumbs"
SCENE = "apartment-1"
TINY = dict(scenes=[SCENE], conditions=["gt"], sensor="lidar", max_length_m=6, overrides=["nav_pairs=60"])
CLI_TINY = ["--scene", SCENE, "--condition", "gt", "--sensor", "lidar", "--max-length", "6", "--set", "nav_pairs=60"]


@pytest.fixture(autouse=True)
def _plugins_importable(monkeypatch):
    # worker processes (and the CLI subprocesses) import the test mappers by their dotted path
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]))
    monkeypatch.syspath_prepend(str(TESTS))


def topoeval(*args, cwd=None):
    """The installed command line, as a user runs it."""
    return subprocess.run([sys.executable, "-m", "topoeval", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=600)


def one_error_line(proc, *needles):
    assert "Traceback" not in proc.stderr and "Traceback" not in proc.stdout, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("error: "), lines[0]
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


def records(out):
    return [json.loads(p.read_text()) for p in sorted((Path(out) / "cases").glob("*.json"))]


def bench_api(out, methods, **kw):
    spec = make_spec(methods=methods, **{**TINY, **kw})
    recs = run_bench(spec, out)
    write_outputs(recs, out)
    return recs


@pytest.fixture(scope="module")
def crumbs_graph(tmp_path_factory):
    """A real graph of the tiny case (the Breadcrumbs mapper's), to serve as a user's precomputed graph."""
    os.environ["PYTHONPATH"] = os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")])
    sys.path.insert(0, str(TESTS))
    out = tmp_path_factory.mktemp("crumbs")
    (rec,) = bench_api(out, [CRUMBS])
    assert rec["status"] == "ok"
    return next((out / "cache" / "graphs").glob(f"{rec['case']}-*.json"))


def user_graphs(folder: Path, graph_file: Path, shift: float = 0.0) -> str:
    from topoeval.graphio import load_graph, save_graph

    g = load_graph(graph_file)
    if shift:
        g = g.replace(positions=g.positions + [shift, 0.0, 0.0])
    (folder / SCENE).mkdir(parents=True, exist_ok=True)
    save_graph(g, folder / SCENE / "gt.json")
    return f"graphs:{folder}"


# --- item: stale and colliding results ----------------------------------------------------------
def test_a_changed_precomputed_graph_is_evaluated_again(crumbs_graph, tmp_path):
    method = user_graphs(tmp_path / "mine", crumbs_graph)
    (old,) = bench_api(tmp_path / "r", [method])
    user_graphs(tmp_path / "mine", crumbs_graph, shift=3.0)  # same vertex and edge counts, other places
    (stale,) = bench_api(tmp_path / "r", [method])
    (fresh,) = bench_api(tmp_path / "fresh", [method])
    assert old["status"] == stale["status"] == fresh["status"] == "ok"
    assert fresh["values"] != old["values"]  # the move matters
    assert stale["values"] == fresh["values"]


def test_precomputed_folders_with_the_same_name_are_both_kept(crumbs_graph, tmp_path):
    a = user_graphs(tmp_path / "r1" / "run", crumbs_graph)
    b = user_graphs(tmp_path / "r2" / "run", crumbs_graph, shift=3.0)
    recs = bench_api(tmp_path / "out", [a, b])
    assert len({r["case"] for r in recs}) == 2 and {r["method"] for r in recs} == {a, b}
    assert len(records(tmp_path / "out")) == 2
    rows = list(csv.DictReader(io.StringIO((tmp_path / "out" / "summary.csv").read_text())))
    assert {r["method"] for r in rows} == {a, b}
    # stable: the same names again give the same case ids
    again = bench_api(tmp_path / "out", [a, b])
    assert [r["case"] for r in again] == [r["case"] for r in recs]
