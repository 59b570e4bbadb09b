"""`topoeval scenes` commands, through a Typer app holding the scenes commands."""

import importlib

import pytest
import typer
from typer.testing import CliRunner

from topoeval.cli import scenes as scenes_cli


@pytest.fixture(scope="module")
def app():
    a = typer.Typer()
    scenes_cli.register(a)

    @a.callback()
    def _root() -> None:
        pass

    return a


def test_list_quick(app):
    r = CliRunner().invoke(app, ["scenes", "list", "--quick", "--suite", "suite-v1"])
    assert r.exit_code == 0, r.output
    assert "apartment-1" in r.output and "traj. m" in r.output


def test_list_all_without_trajectories(app):
    r = CliRunner().invoke(app, ["scenes", "list", "--no-trajectory", "--suite", "suite-v1"])
    assert r.exit_code == 0, r.output
    assert "office-5" in r.output and "suite-v1" in r.output


def test_show_with_png(app, tmp_path):
    png = tmp_path / "a.png"
    r = CliRunner().invoke(app, ["scenes", "show", "apartment-1", "--png", str(png)])
    assert r.exit_code == 0, r.output
    assert "area_m2" in r.output and "trajectory_m" in r.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_export_with_map_and_trajectory(app, tmp_path):
    from topoeval.maps import load_map
    from topoeval.scenes import get_scene, scene_map
    from topoeval.trajectory import read_tum

    out = tmp_path / "s.glb"
    r = CliRunner().invoke(app, ["scenes", "export", "apartment-1", str(out), "--map", str(tmp_path / "m.yaml"),
                                 "--trajectory", str(tmp_path / "t.txt")])
    assert r.exit_code == 0, r.output
    assert out.stat().st_size > 1000
    assert (load_map(tmp_path / "m.yaml").grid == scene_map(get_scene("apartment-1")).grid).all()
    assert len(read_tum(tmp_path / "t.txt")) > 100


def test_unknown_scene_is_a_one_line_error(tmp_path):
    """Through the package entry point when every listed command module is present."""
    try:
        cli = importlib.import_module("topoeval.cli")
    except ImportError:
        pytest.skip("the package CLI does not import in this tree")
    if "scenes" not in cli._COMMANDS:
        pytest.skip("scenes is not registered")
    assert cli.main(["scenes", "show", "no-such-scene"]) == 1
