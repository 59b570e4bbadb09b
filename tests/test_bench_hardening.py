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


# --- item: a bad config is one line, exit 1, before any work --------------------------------------
BAD_FILES = [
    ("max_length_m: abc", "max_length_m"),
    ("max_length_m: -5", "max_length_m"),
    ("max_length_m: .nan", "max_length_m"),
    ("seeds: [abc]", "seeds"),
    ("seeds: [-1]", "seeds"),
    ("seeds: [true]", "seeds"),
    ("seeds: [0, 0]", "seeds"),
    ("map_resolution: -1", "map_resolution"),
    ("map_resolution: 0", "map_resolution"),
    ("map_resolution: .inf", "map_resolution"),
    ("sensor: sonar", "sensor"),
    ("noise: 7", "noise"),
    ("overlays: maybe", "overlays"),
    ("conditions: [gt, sideways]", "conditions"),
    ("scenes: []", "scenes"),
    ("scenes: [3]", "scenes"),
    ("methods: {a: b}", "methods"),
    (f"method_params: {{'{CRUMBS}': {{bogus: 1}}}}", "bogus"),
    (f"method_params: {{'{CRUMBS}': {{spacing: abc}}}}", "spacing"),
    (f"method_params: {{'{CRUMBS}': 5}}", "method_params"),
    ("method_params: {skeleton: {}}", "skeleton"),
    ("eval: 5", "eval"),
    ("frobnicate: 1", "frobnicate"),
    ("1: 2", "'1'"),
    ("- a list", "mapping"),
    ("scenes: [unclosed", "malformed YAML"),
]


@pytest.mark.parametrize("text,key", BAD_FILES, ids=[b[0][:30] for b in BAD_FILES])
def test_a_bad_config_file_is_one_line_naming_file_and_key(text, key, tmp_path, capsys):
    from topoeval.cli import main

    cfg = tmp_path / "bench.yaml"
    cfg.write_text(text + "\n")
    out = tmp_path / "results"
    assert main(["bench", "--out", str(out), "--config", str(cfg), "--method", CRUMBS, *CLI_TINY[:2]]) == 1
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    assert str(cfg) in lines[0] and key in lines[0], lines[0]
    assert not out.exists()  # nothing was started


BAD_ARGS = [
    (["--max-length", "-5"], "--max-length"),
    (["--max-length", "0"], "--max-length"),
    (["--max-length", "nan"], "--max-length"),
    (["--seed", "-1"], "--seed"),
    (["--seed", "3", "--seed", "3"], "--seed"),
    (["--condition", "gt", "--condition", "gt"], "--condition"),
    (["--sensor", "sonar"], "--sensor"),
    (["--scene", "house:-1"], "house:-1"),
    (["--method", "graphs:nowhere"], "nowhere"),
    (["--backend", "mpi"], "--backend"),
]


@pytest.mark.parametrize("args,needle", BAD_ARGS, ids=[" ".join(a[0]) for a in BAD_ARGS])
def test_a_bad_argument_is_one_line_naming_the_option(args, needle, tmp_path, capsys):
    from topoeval.cli import main

    out = tmp_path / "results"
    assert main(["bench", "--out", str(out), "--method", CRUMBS, *CLI_TINY[:2], *args]) == 1
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    assert needle in lines[0], lines[0]
    assert not out.exists()


def test_bad_settings_through_the_installed_command(tmp_path):
    cfg = tmp_path / "bench.yaml"
    cfg.write_text("max_length_m: abc\n")
    proc = topoeval("bench", "--out", tmp_path / "r", "--config", cfg, "--method", CRUMBS)
    assert proc.returncode == 1
    one_error_line(proc, str(cfg), "max_length_m")
    proc = topoeval("bench", "--out", tmp_path / "r", "--seed", "-1", "--method", CRUMBS)
    assert proc.returncode == 1
    one_error_line(proc, "--seed")
    assert not (tmp_path / "r").exists()


def test_the_spec_checks_values_given_through_the_api():
    from topoeval.bench import BenchSpec
    from topoeval.errors import TopoevalError

    with pytest.raises(TopoevalError, match="bench: seeds"):
        BenchSpec(scenes=[SCENE], methods=[CRUMBS], seeds=[-1])
    with pytest.raises(TopoevalError, match="bench: scenes"):
        BenchSpec(scenes=[], methods=[CRUMBS])
    assert BenchSpec(scenes=SCENE, methods=[CRUMBS], max_length_m="1e3").scenes == (SCENE,)  # not ('a', 'p', ...)
    assert BenchSpec(scenes=[SCENE], methods=[CRUMBS], max_length_m="1e3").max_length_m == 1000.0


# --- item: output folders that cannot be written ------------------------------------------------
def test_an_existing_file_as_out(tmp_path):
    f = tmp_path / "somefile"
    f.write_text("x")
    for cmd in (["bench", "--out", f, "--method", CRUMBS, *CLI_TINY], ["bench", "--out", f / "sub", "--method", CRUMBS, *CLI_TINY]):
        proc = topoeval(*cmd)
        assert proc.returncode == 1
        one_error_line(proc, str(f))
    assert f.read_text() == "x"


@pytest.fixture
def read_only(tmp_path):
    """A read-only bind mount (as root even writes are refused there); skipped where mounting is not allowed."""
    src, ro = tmp_path / "src", tmp_path / "ro"
    src.mkdir()
    ro.mkdir()
    (src / "existing").mkdir()
    if subprocess.run(["mount", "--bind", str(src), str(ro)], capture_output=True).returncode != 0:
        pytest.skip("cannot bind-mount here (not root, or no mount permission)")
    try:
        if subprocess.run(["mount", "-o", "remount,bind,ro", str(ro)], capture_output=True).returncode != 0:
            pytest.skip("cannot remount read-only here")
        yield ro
    finally:
        subprocess.run(["umount", str(ro)], capture_output=True)


def test_a_read_only_out_is_one_line_before_any_work(read_only, tmp_path):
    for out in (read_only / "existing", read_only / "new"):
        proc = topoeval("bench", "--out", out, "--method", CRUMBS, *CLI_TINY)
        assert proc.returncode == 1
        one_error_line(proc, str(out))
        assert "cases" not in proc.stderr  # refused before the run was announced
    os.rmdir(tmp_path / "src" / "existing")  # nothing was written behind the mount


def test_compare_into_a_read_only_folder(crumbs_graph, read_only):
    run = crumbs_graph.parents[2]
    proc = topoeval("compare", run, "--out", read_only / "existing")
    assert proc.returncode == 1
    one_error_line(proc, str(read_only / "existing"))


# --- item: a hostile machine ------------------------------------------------------------------------
SCENES2 = ["apartment-1", "apartment-2"]


def start_xs():
    from topoeval.scenes import get_scene, scene_trajectory

    return {s: scene_trajectory(get_scene(s), seed=0).positions[0, 0] for s in SCENES2}


def test_a_killed_worker_fails_its_case_only(tmp_path):
    xs = start_xs()
    doomed = min(xs, key=xs.get)
    cfg = tmp_path / "bench.yaml"
    cfg.write_text(f"method_params:\n  bench_plugins:Killer: {{kill_if_start_x_below: {sum(xs.values()) / 2}}}\n")
    out = tmp_path / "r"
    proc = topoeval("bench", "--out", out, "--config", cfg, "--scene", SCENES2[0], "--scene", SCENES2[1],
                    "--condition", "gt", "--sensor", "lidar", "--max-length", "6", "--set", "nav_pairs=60",
                    "--method", "bench_plugins:Killer", "--method", CRUMBS, "--jobs", "2")
    assert proc.returncode == 3, proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    recs = {(r["scene"], r["method"]): r for r in records(out)}
    assert len(recs) == 4
    dead = recs[(doomed, "bench_plugins:Killer")]
    assert dead["status"] == "failed" and dead["stage"] == "worker" and "worker process" in dead["error"]
    assert all(r["status"] == "ok" for k, r in recs.items() if k != (doomed, "bench_plugins:Killer")), recs
    assert "3/4 cases ok" in proc.stdout and "worker process" in (out / "failures.md").read_text()
    assert (out / "report.html").exists()


@pytest.fixture
def small_disk(tmp_path):
    """A 3 MB tmpfs; skipped where mounting is not allowed."""
    disk = tmp_path / "disk"
    disk.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=3m", "tmpfs", str(disk)], capture_output=True).returncode:
        pytest.skip("cannot mount a tmpfs here (not root, or no mount permission)")
    try:
        yield disk
    finally:
        subprocess.run(["umount", str(disk)], capture_output=True)


def test_a_full_disk_stops_with_one_line_and_resumes(small_disk):
    out, filler = small_disk / "r", small_disk / "filler"
    cfg = small_disk.parent / "bench.yaml"
    cfg.write_text(f"method_params:\n  bench_plugins:Filler: {{fill: '{filler}'}}\n")
    args = ["bench", "--out", out, "--config", cfg, *CLI_TINY, "--method", CRUMBS, "--method", "bench_plugins:Filler"]
    proc = topoeval(*args)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    errors = [ln for ln in proc.stderr.splitlines() if ln.startswith("error: ")]
    assert len(errors) == 1 and "No space left on device" in errors[0] and str(out) in errors[0], proc.stderr
    assert proc.stderr.strip().splitlines()[-1] == errors[0]
    for p in (out / "cases").glob("*.json"):  # what was written is whole
        json.loads(p.read_text())
    filler.unlink()  # space again: the rerun finishes, reusing what was stored
    proc = topoeval(*args)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert [r["status"] for r in records(out)] == ["ok", "ok"]
    assert not [p for p in out.rglob(".*") if p.is_file()]
    with open(filler, "wb") as fh:  # full again: nothing can be written, whatever the command
        with pytest.raises(OSError, match="No space left on device"):
            while True:
                fh.write(b"\0" * 65536)
                fh.flush()
    proc = topoeval(*args)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines()[-1] == f"error: {out / 'spec.json'}: cannot write: No space left on device"
    proc = topoeval("compare", out, "--out", small_disk / "cmp")
    assert proc.returncode == 1
    one_error_line(proc, "No space left on device")


def test_stale_temporary_files_are_removed_on_resume(crumbs_graph):
    run = crumbs_graph.parents[2]
    (ep,) = (run / "cache" / "episodes").glob("*.episode")
    stale = [ep.parent / f".{ep.name}.a1b2c3.tmp", run / "cases" / ".x.json.q9.tmp", run / ".summary.csv.zz.tmp",
             run / "figures" / "overlays" / "old.png.tmp", run / "cache" / "overlays" / ".y.png.k2.png"]
    for p in stale:
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(b"half")
    bench_api(run, [CRUMBS])
    assert not [p for p in stale if p.exists()]
    assert ep.exists()


def test_written_files_honour_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        bench_api(tmp_path / "r", [CRUMBS])
    finally:
        os.umask(old)
    modes = {str(p.relative_to(tmp_path)): oct(p.stat().st_mode & 0o777) for p in (tmp_path / "r").rglob("*")
             if p.is_file()}
    assert modes and set(modes.values()) == {"0o644"}, modes


# --- item: names that break output formats -------------------------------------------------------
NASTY = 'm $\\sqrt$ "q", & <b>x</b> {_^#%~} [/x]'


def test_names_with_special_characters_survive_every_output(crumbs_graph, tmp_path):
    method = user_graphs(tmp_path / NASTY, crumbs_graph)
    out = tmp_path / "r"
    proc = topoeval("bench", "--out", out, *CLI_TINY, "--method", method)
    assert proc.returncode == 0, proc.stdout + proc.stderr  # the overlay's title drew the '$' as it is
    (rec,) = records(out)
    assert rec["status"] == "ok" and (out / "figures" / "overlays" / f"{rec['case']}.png").exists()
    rows = list(csv.DictReader(io.StringIO((out / "summary.csv").read_text())))
    assert [r["method"] for r in rows] == [method]
    cols = next(csv.reader(io.StringIO((out / "tables" / "success.csv").read_text())))
    assert cols == ["scene", f"{method} (gt)"]
    tex = (out / "summary.tex").read_text()
    assert r"m \$\textbackslash{}sqrt\$ " in tex and r"\{\_\^{}\#\%\textasciitilde{}\}" in tex and "<b>" in tex
    for name in ("summary.md", "tables/success.md"):
        text = (out / name).read_text()
        assert "<b>" not in text and "&lt;b&gt;x&lt;/b&gt;" in text and "\\[/x\\]" in text
    assert "<b>x" not in (out / "report.html").read_text()
    proc = topoeval("compare", out, out, "--label", "a$b", "--label", "c", "--out", tmp_path / "cmp")
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "cmp" / "compare.png").stat().st_size > 1000


def test_compare_refuses_a_broken_record(crumbs_graph, tmp_path, capsys):
    import shutil

    from topoeval.cli import main

    run = tmp_path / "run"
    shutil.copytree(crumbs_graph.parents[2] / "cases", run / "cases")
    (case,) = (run / "cases").glob("*.json")
    for text in ("{", "[1]", '{"case": "x"}', json.dumps({**json.loads(case.read_text()), "values": {"success": "abc"}})):
        case.write_text(text)
        assert main(["compare", str(run)]) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and str(case) in err[0] and "malformed case record" in err[0], err


def test_compare_reads_only_the_last_runs_cases(crumbs_graph, tmp_path, capsys):
    import shutil

    from topoeval.bench.compare import load_records

    run = tmp_path / "run"
    shutil.copytree(crumbs_graph.parents[2], run)
    (case,) = (run / "cases").glob("*.json")
    rec = json.loads(case.read_text())
    (run / "cases" / "old-id.json").write_text(json.dumps({**rec, "case": "old-id"}))  # an older topoeval's id
    (run / "cases" / "other.json").write_text(json.dumps({**rec, "case": "other", "scene": "house-2"}))  # other settings
    assert [r["case"] for r in load_records(run)] == [rec["case"]]
