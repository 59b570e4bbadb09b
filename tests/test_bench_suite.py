"""Which suite's scenes a benchmark runs: --suite on the command line, `suite` in a bench file."""

from __future__ import annotations

import subprocess

import pytest

from topoeval.bench import make_spec
from topoeval.errors import TopoevalError
from topoeval.scenes import list_scenes


V2 = [f"v2-house-{i:02d}" for i in range(1, 16)]


def test_default_is_suite_v2():
    spec = make_spec()
    assert spec.suite == "suite-v2" and list(spec.scenes) == V2 and spec.max_length_m is None
    assert make_spec(suite="suite-v2").scenes == spec.scenes


def test_quick_is_the_three_smallest_homes_of_suite_v2_on_20_m():
    quick = make_spec(quick=True)
    assert quick.suite == "suite-v2" and quick.profile == "quick"
    assert list(quick.scenes) == ["v2-house-01", "v2-house-02", "v2-house-03"] and quick.max_length_m == 20.0
    assert make_spec(quick=True, max_length_m=40).max_length_m == 40.0  # the option wins


def test_suite_v1_stays_selectable():
    spec = make_spec(suite="suite-v1")
    assert spec.suite == "suite-v1" and list(spec.scenes) == list_scenes("full", suite="suite-v1")
    assert list(spec.scenes)[:2] == ["apartment-1", "apartment-2"] and len(spec.scenes) == 15
    quick = make_spec(quick=True, suite="suite-v1")
    assert list(quick.scenes) == ["apartment-1", "apartment-2", "house-1"] and quick.max_length_m == 40.0


def test_scenes_given_win_over_the_suite():
    assert make_spec(suite="suite-v2", scenes=["house-1"]).scenes == ("house-1",)


def test_suite_from_a_bench_file(tmp_path):
    path = tmp_path / "bench.yaml"
    path.write_text("suite: suite-v1\n")
    assert make_spec(config_file=path).scenes[0] == "apartment-1"
    assert make_spec(config_file=path, suite="suite-v2").scenes[0] == "v2-house-01"  # the option wins
    path.write_text("suite: v2\n")
    with pytest.raises(TopoevalError, match=rf"^{path}: suite must be a scene suite \(suite-v1, suite-v2\), got 'v2'$"):
        make_spec(config_file=path)


def test_unknown_suite_on_the_command_line(tmp_path):
    run = subprocess.run(["topoeval", "bench", "--suite", "suite-v3", "--out", str(tmp_path / "out")],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 1
    assert run.stderr == "error: --suite must be a scene suite (suite-v1, suite-v2), got 'suite-v3'\n"
    assert not (tmp_path / "out").exists()
