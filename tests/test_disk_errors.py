"""A full disk and a read-only folder, for real: a small tmpfs and a read-only bind mount (as root;
skipped where mounting is not permitted). Every command says so in one line and leaves no
temporary file behind."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from test_hostile_inputs import example, run_cli  # noqa: F401  (example is a fixture)


def _mount(args: list[str]) -> bool:
    return subprocess.run(["mount", *args], capture_output=True).returncode == 0


@pytest.fixture
def full_disk(tmp_path):
    mnt = tmp_path / "full"
    mnt.mkdir()
    if not _mount(["-t", "tmpfs", "-o", "size=256k", "tmpfs", str(mnt)]):
        pytest.skip("cannot mount a tmpfs here")
    try:
        fd = os.open(mnt / "filler", os.O_WRONLY | os.O_CREAT)
        try:  # fill it: the next write fails with ENOSPC (inodes stay free, so files can be created)
            while True:
                os.write(fd, b"\0" * 4096)
        except OSError:
            pass
        finally:
            os.close(fd)
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


@pytest.fixture
def read_only(tmp_path):
    src, mnt = tmp_path / "src", tmp_path / "ro"
    src.mkdir()
    mnt.mkdir()
    if not (_mount(["--bind", str(src), str(mnt)]) and _mount(["-o", "remount,bind,ro", str(mnt)])):
        subprocess.run(["umount", str(mnt)], capture_output=True)
        pytest.skip("cannot make a read-only bind mount here")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def _eval_args(ex: Path) -> list[str]:
    return ["--map", str(ex / "map.yaml"), "--graph", str(ex / "graph.json"), "--gt-traj", str(ex / "gt.tum"),
            "--est-traj", str(ex / "est.tum"), "--set", "nav_pairs=20"]


def _commands(ex: Path, folder: Path) -> dict[str, list[str]]:
    return {
        "eval": ["eval", *_eval_args(ex), "--out", str(folder / "r.json")],
        "plot": ["plot", *_eval_args(ex), "--out", str(folder / "fig.png")],
        "example": ["example", str(folder / "ex")],
        "convert": ["convert", str(ex / "graph.json"), str(folder / "g.graphml"), "--to", "graphml"],
        "export": ["scenes", "export", "apartment-1", str(folder / "scene.ply")],
    }


def _assert_one_line_error(rc: int, err: str, *texts: str) -> None:
    lines = err.strip().splitlines()
    assert rc == 1 and len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    for text in texts:
        assert text in lines[0], lines[0]


@pytest.mark.parametrize("command", ["eval", "plot", "example", "convert", "export"])
def test_full_disk(example, full_disk, command):
    args = _commands(example, full_disk)[command]
    rc, _, err, _ = run_cli(args, full_disk.parent)
    _assert_one_line_error(rc, err, "No space left on device")
    assert not list(full_disk.rglob(".*.tmp")) and not list(full_disk.rglob(".*.png"))


@pytest.mark.parametrize("command", ["eval", "plot", "example", "convert", "export"])
def test_read_only_folder(example, read_only, command):
    args = _commands(example, read_only)[command]
    rc, out, err, _ = run_cli(args, read_only.parent)
    _assert_one_line_error(rc, err, str(read_only))
    assert "evaluating" not in out  # refused before the work, not after
    assert list(read_only.iterdir()) == []
