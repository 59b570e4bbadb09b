"""The command line through its real entry point."""

import json
import subprocess
import sys

import pytest

from topoeval.cli import main


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ex")
    assert main(["example", str(folder)]) == 0
    return folder


def eval_args(ex):
    return ["--map", str(ex / "map.yaml"), "--graph", str(ex / "graph.json"),
            "--gt-traj", str(ex / "gt.tum"), "--est-traj", str(ex / "est.tum")]


def test_eval_writes_a_self_describing_result(example, tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["eval", *eval_args(example), "--out", str(out), "--set", "nav_pairs=300"]) == 0
    printed = capsys.readouterr().out
    for label in ("Components", "Coverage", "Consistency", "P_obstacle", "Success", "SPL", "better is"):
        assert label in printed
    r = json.loads(out.read_text())
    assert r["format"] == "topoeval-result" and r["config"]["nav_pairs"] == 300 and r["topoeval_version"]
    assert r["inputs"]["graph"].endswith("graph.json")
    assert set(r["metrics"]) >= {"components", "coverage", "consistency", "p_obstacle", "success", "spl"}
    assert r["metrics"]["p_obstacle"]["better"] == "lower"
    assert "failed_pairs" in r["diagnostics"]["navigation"]


def test_same_command_same_numbers(example, tmp_path):
    for name in ("a.json", "b.json"):
        assert main(["eval", *eval_args(example), "--out", str(tmp_path / name)]) == 0
    a, b = (json.loads((tmp_path / n).read_text())["metrics"] for n in ("a.json", "b.json"))
    assert a == b


def test_config_file_and_printout(example, tmp_path, capsys):
    assert main(["config"]) == 0
    text = capsys.readouterr().out
    assert "coverage_radius: 5.0" in text and "nav_pairs: 1000" in text
    cfg = tmp_path / "c.yaml"
    cfg.write_text(text.replace("nav_pairs: 1000", "nav_pairs: 50"))
    out = tmp_path / "r.json"
    assert main(["eval", *eval_args(example), "--config", str(cfg), "--out", str(out)]) == 0
    assert json.loads(out.read_text())["config"]["nav_pairs"] == 50


def test_plot(example, tmp_path):
    for suffix in ("png", "svg"):
        out = tmp_path / f"fig.{suffix}"
        assert main(["plot", *eval_args(example), "--out", str(out), "--set", "nav_pairs=50"]) == 0
        assert out.stat().st_size > 1000


@pytest.mark.parametrize("args, message", [
    (["--map", "missing.yaml"], "missing.yaml: map file not found"),
    (["--graph", "missing.json"], "missing.json: graph file not found"),
    (["--set", "nav_pairs=-3"], "nav_pairs must be in [0, 1000000], got -3"),
    (["--set", "bogus=1"], "unknown key 'bogus'"),
])
def test_user_errors_are_one_line(example, tmp_path, capsys, args, message):
    base = dict(zip(eval_args(example)[::2], eval_args(example)[1::2]))
    for flag, value in zip(args[::2], args[1::2]):
        base[flag] = value if flag == "--set" else str(tmp_path / value)
    argv = ["eval"] + [x for kv in base.items() for x in kv]
    if "--set" in args:
        argv += ["--set", args[1]]
    assert main(argv) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and message in err and len(err.splitlines()) == 1


def test_malformed_graph_and_trajectory(example, tmp_path, capsys):
    bad = tmp_path / "g.json"
    bad.write_text('{"format": "topoeval-graph", "version": 1, "vertices": [{"id": 0, "position": [1, ')
    assert main(["eval", "--map", str(example / "map.yaml"), "--graph", str(bad)]) == 1
    assert "malformed JSON" in capsys.readouterr().err
    nan = tmp_path / "nan.json"
    nan.write_text('{"nodes": [{"id": 0, "x": NaN, "y": 0}], "links": []}')
    assert main(["eval", "--map", str(example / "map.yaml"), "--graph", str(nan)]) == 1
    assert "NaN" in capsys.readouterr().err
    short = tmp_path / "gt.tum"
    short.write_text("0 1 1 0 0 0 0 1\n1 2 1 0 0 0 0 1\n")
    args = eval_args(example)
    args[5] = str(short)
    assert main(["eval", *args]) == 1
    assert "no pose within" in capsys.readouterr().err


def test_console_script_runs():
    out = subprocess.run([sys.executable, "-m", "topoeval", "--help"], capture_output=True, text=True)
    assert out.returncode == 0 and "eval" in out.stdout


def test_graph_options_reach_the_reader(example, capsys):
    assert main(["eval", *eval_args(example), "--graph-option", "topic=/graph"]) == 1
    assert "takes no option 'topic'" in capsys.readouterr().err
