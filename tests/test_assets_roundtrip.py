"""A suite scene exported as a mesh and converted back gives the suite's own map (through the CLI)."""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from topoeval.maps import FREE, load_map
from topoeval.scenes import open_scene, scene_map

pytest.importorskip("trimesh")
TOPOEVAL = shutil.which("topoeval") or str(Path(sys.executable).with_name("topoeval"))


def run(*args, cwd):
    return subprocess.run([TOPOEVAL, *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=300)


def free_iou(a, b):
    fa, fb = a.grid == FREE, b.grid == FREE
    return (fa & fb).sum() / (fa | fb).sum()


@pytest.mark.parametrize("name, fmt", [("apartment-1", "glb"), ("apartment-1", "ply"), ("apartment-1", "obj"),
                                       ("house-2", "glb")])
def test_export_then_convert_gives_the_suite_map(tmp_path, name, fmt):
    done = run("scenes", "export", name, f"scene.{fmt}", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    # one storey: one level, so no --level is needed
    done = run("convert", f"scene.{fmt}", "map.yaml", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "map.yaml" in done.stdout
    got, want = load_map(tmp_path / "map.yaml"), scene_map(open_scene(name))
    assert got.shape == want.shape and got.origin == pytest.approx(want.origin)
    assert free_iou(got, want) >= 0.99
    assert np.mean(got.grid == want.grid) >= 0.99


def test_convert_level_0_of_a_glb_is_the_floor_plan(tmp_path):
    assert run("scenes", "export", "apartment-1", "scene.glb", cwd=tmp_path).returncode == 0
    done = run("convert", "scene.glb", "map.yaml", "--level", "0", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "156x112" in done.stdout


def test_convert_mesh_errors(tmp_path):
    done = run("convert", "missing.glb", "map.yaml", cwd=tmp_path)
    assert done.returncode == 1 and "missing.glb: mesh file not found" in done.stderr
    done = run("convert", "missing.house", "map.yaml", cwd=tmp_path)
    assert done.returncode == 1 and "missing.house: house file not found" in done.stderr
    assert run("scenes", "export", "apartment-1", "scene.ply", cwd=tmp_path).returncode == 0
    done = run("convert", "scene.ply", "map.yaml", "--up", "w", cwd=tmp_path)
    assert done.returncode != 0 and "--up must be x, y or z" in done.stderr
    done = run("convert", "scene.ply", "map.yaml", "--up", "z", cwd=tmp_path)
    assert done.returncode == 0 and "156x112" in done.stdout
