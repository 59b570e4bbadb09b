"""The command line through the installed `topoeval` executable, in a subprocess: exit codes, the one
stderr line of a user or usage error, and what a run prints and writes."""

import json
import subprocess
import sys

import pytest

from test_hostile_inputs import run_cli


def _run(args, cwd):
    rc, out, err, _ = run_cli(args, cwd)
    return rc, out, err


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ex")
    rc, _, err = _run(["example", str(folder)], folder)
    assert rc == 0, err
    return folder


def eval_args(ex):
    return ["--map", str(ex / "map.yaml"), "--graph", str(ex / "graph.json"),
            "--gt-traj", str(ex / "gt.tum"), "--est-traj", str(ex / "est.tum")]


def test_eval_writes_a_self_describing_result(example, tmp_path):
    out = tmp_path / "r.json"
    rc, printed, err = _run(["eval", *eval_args(example), "--out", str(out), "--set", "nav_pairs=300"], tmp_path)
    assert (rc, err) == (0, "")
    for label in ("Components", "Coverage", "Consistency", "P_obstacle", "Success", "SPL", "better is"):
        assert label in printed
    r = json.loads(out.read_text())
    assert r["format"] == "topoeval-result" and r["config"]["nav_pairs"] == 300 and r["topoeval_version"]
    assert r["inputs"]["graph"] == str(example / "graph.json")
    assert set(r["metrics"]) >= {"components", "coverage", "consistency", "p_obstacle", "success", "spl"}
    assert r["metrics"]["p_obstacle"]["better"] == "lower"
    assert "failed_pairs" in r["diagnostics"]["navigation"]


def test_same_command_same_numbers(example, tmp_path):
    for name in ("a.json", "b.json"):
        assert _run(["eval", *eval_args(example), "--out", str(tmp_path / name)], tmp_path)[0] == 0
    a, b = (json.loads((tmp_path / n).read_text())["metrics"] for n in ("a.json", "b.json"))
    assert a == b


def test_config_file_and_printout(example, tmp_path):
    rc, text, err = _run(["config"], tmp_path)
    assert (rc, err) == (0, "")
    assert "coverage_radius: 5.0" in text and "nav_pairs: 1000" in text
    cfg = tmp_path / "c.yaml"
    cfg.write_text(text.replace("nav_pairs: 1000", "nav_pairs: 50"))
    out = tmp_path / "r.json"
    assert _run(["eval", *eval_args(example), "--config", str(cfg), "--out", str(out)], tmp_path)[0] == 0
    assert json.loads(out.read_text())["config"]["nav_pairs"] == 50


def test_plot(example, tmp_path):
    for suffix in ("png", "svg"):
        out = tmp_path / f"fig.{suffix}"
        rc, _, err = _run(["plot", *eval_args(example), "--out", str(out), "--set", "nav_pairs=50"], tmp_path)
        assert (rc, err) == (0, "")
        assert out.stat().st_size > 1000


def one_line_error(err: str, message: str) -> bool:
    return err.startswith("error: ") and err.count("\n") == 1 and message in err


@pytest.mark.parametrize("args, message", [
    (["--map", "missing.yaml"], "missing.yaml: map file not found"),
    (["--graph", "missing.json"], "missing.json: graph file not found"),
    (["--set", "nav_pairs=-3"], "nav_pairs must be in [0, 1000000], got -3"),
    (["--set", "bogus=1"], "unknown key 'bogus'"),
    (["--set", "nav_pairs"], "config override 'nav_pairs' must look like key=value"),
])
def test_user_errors_are_one_line_and_exit_1(example, tmp_path, args, message):
    base = dict(zip(eval_args(example)[::2], eval_args(example)[1::2]))
    for flag, value in zip(args[::2], args[1::2]):
        base[flag] = value if flag == "--set" else str(tmp_path / value)
    argv = ["eval"] + [x for kv in base.items() for x in kv]
    if "--set" in args:
        argv += ["--set", args[1]]
    rc, out, err = _run(argv, tmp_path)
    assert (rc, out) == (1, "") and one_line_error(err, message), err


@pytest.mark.parametrize("args, message", [
    (["eval", "--bogus"], "No such option: --bogus"),
    (["eval", "--graph", "g.json"], "Missing option '--map' / '-m'. (see 'topoeval eval --help')"),
    (["nosuchcmd"], "No such command 'nosuchcmd'. (see 'topoeval --help')"),
])
def test_usage_errors_are_one_line_and_exit_2(tmp_path, args, message):
    rc, out, err = _run(args, tmp_path)
    assert (rc, out) == (2, "") and one_line_error(err, message), err


def test_malformed_graph_and_trajectory(example, tmp_path):
    bad = tmp_path / "g.json"
    bad.write_text('{"format": "topoeval-graph", "version": 1, "vertices": [{"id": 0, "position": [1, ')
    rc, _, err = _run(["eval", "--map", str(example / "map.yaml"), "--graph", str(bad)], tmp_path)
    assert rc == 1 and one_line_error(err, f"{bad}: malformed JSON"), err
    nan = tmp_path / "nan.json"
    nan.write_text('{"nodes": [{"id": 0, "x": NaN, "y": 0}], "links": []}')
    rc, _, err = _run(["eval", "--map", str(example / "map.yaml"), "--graph", str(nan)], tmp_path)
    assert rc == 1 and one_line_error(err, "NaN"), err
    short = tmp_path / "gt.tum"
    short.write_text("0 1 1 0 0 0 0 1\n1 2 1 0 0 0 0 1\n")
    args = eval_args(example)
    args[5] = str(short)
    rc, _, err = _run(["eval", *args], tmp_path)
    assert rc == 1 and one_line_error(err, "no pose within"), err


def test_console_script_runs(tmp_path):
    rc, out, err = _run(["--help"], tmp_path)
    assert (rc, err) == (0, "") and "eval" in out
    # python -m topoeval is the same program
    out = subprocess.run([sys.executable, "-m", "topoeval", "--help"], capture_output=True, text=True)
    assert out.returncode == 0 and "eval" in out.stdout


def test_graph_options_reach_the_reader(example, tmp_path):
    rc, _, err = _run(["eval", *eval_args(example), "--graph-option", "topic=/graph"], tmp_path)
    assert rc == 1 and one_line_error(err, "takes no option 'topic'"), err


# --- several graphs, and the scored region, through the installed executable -----------------------
def test_eval_compares_several_graphs_in_one_table(example, tmp_path):
    other = tmp_path / "b" / "graph.json"
    other.parent.mkdir()
    other.write_bytes((example / "graph.json").read_bytes())
    args = eval_args(example) + ["--graph", str(other), "--set", "nav_pairs=100", "--out", str(tmp_path / "res")]
    rc, out, err = _run(["eval", *args], tmp_path)
    assert rc == 0, err
    header = next(line for line in out.splitlines() if "metric" in line)
    assert "graph-1" in header and "graph-2" in header and "unit" in header
    success = next(line for line in out.splitlines() if "Success " in line and "strict" not in line)
    values = [c.strip() for c in success.split("│") if c.strip()][1:3]
    assert values[0] == values[1]  # the same graph twice: the same values, from one ground truth
    files = sorted(p.name for p in (tmp_path / "res").iterdir())
    assert files == ["graph-1.json", "graph-2.json"]
    a, b = (json.loads((tmp_path / "res" / f).read_text()) for f in files)
    assert a["inputs"]["graph"] != b["inputs"]["graph"] and a["metrics"] == b["metrics"]


def test_eval_refuses_a_wrong_number_of_estimated_trajectories(example, tmp_path):
    args = eval_args(example) + ["--graph", str(example / "graph.json"), "--graph", str(example / "graph.json"),
                                 "--est-traj", str(example / "est.tum")]
    rc, _, err = _run(["eval", *args], tmp_path)
    assert rc == 1 and err.count("\n") == 1 and "--est-traj given 2 times for 3 graphs" in err


def _split_map(folder):
    import numpy as np

    from topoeval.maps import OccupancyMap, save_map

    g = np.zeros((20, 40), np.uint8)
    g[:, 24] = 1  # a wall: region 1 is x < 1.2 m (480 cells), region 2 beyond (300 cells)
    return save_map(OccupancyMap(g, 0.05), folder / "split.yaml")


def test_eval_names_the_scored_region_of_a_split_map(tmp_path):
    from topoeval.graph import TopoGraph
    from topoeval.graphio import save_graph

    m = _split_map(tmp_path)
    save_graph(TopoGraph.from_lists([(0, (0.1, 0.1)), (1, (0.3, 0.1))], [(0, 1)], frame="ground_truth"),
               tmp_path / "g.json")
    base = ["eval", "--map", str(m), "--graph", str(tmp_path / "g.json"), "--set", "nav_pairs=20"]
    rc, out, err = _run(base, tmp_path)
    assert rc == 0, err
    assert err.count("\n") == 1 and err.startswith("warning: ") and "split into 2 regions" in err and "62%" in err
    assert "scored free space: region 1 (largest)" in out
    rc, out, err = _run(base + ["--region", "2"], tmp_path)
    assert rc == 0 and err == "" and "scored free space: region 2" in out and "38%" in out
    rc, out, err = _run(base + ["--region", "all"], tmp_path)
    assert rc == 0 and err == "" and "all regions" in out
    rc, _, err = _run(base + ["--region", "1.5,0.5"], tmp_path)
    assert rc == 0 and err == ""
    for bad, message in (("7", "region 7 does not exist"), ("nowhere", "region must be auto, largest, all")):
        rc, _, err = _run(base + ["--region", bad], tmp_path)
        assert rc == 1 and err.count("\n") == 1 and message in err
    rc, _, err = _run(base + ["--region", "2", "--set", "region=1"], tmp_path)
    assert rc == 1 and "same setting" in err
