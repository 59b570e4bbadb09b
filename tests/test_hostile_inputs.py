"""Hostile inputs through the installed `topoeval` executable: every case exits with its documented
code and exactly one stderr line naming the file or option and the problem; no traceback, no file
left behind, and memory stays bounded (the cases are listed in tests/hostile.py)."""

from __future__ import annotations

import io
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hostile import CASES, FILES

EXAMPLE_FILES = ("map.yaml", "map.pgm", "graph.json", "gt.tum", "est.tum")
MAX_RSS_BYTES = 2 * 2**30


def topoeval_executable() -> str:
    beside = Path(sys.executable).with_name("topoeval")
    found = str(beside) if beside.exists() else shutil.which("topoeval")
    if not found:
        pytest.skip("the topoeval executable is not installed")
    return found


def run_cli(args: list[str], cwd: Path, timeout: float = 180) -> tuple[int, str, str, int]:
    """(exit code, stdout, stderr, peak resident bytes) of one run of the real executable."""
    import tempfile
    import time

    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        proc = subprocess.Popen([topoeval_executable(), *args], cwd=cwd, stdout=out, stderr=err,
                                stdin=subprocess.DEVNULL, text=True, env={**os.environ, "COLUMNS": "200"})
        deadline = time.monotonic() + timeout
        while True:  # reap it ourselves: wait4 gives this child's own peak memory
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            if time.monotonic() > deadline:
                proc.kill()
                os.wait4(proc.pid, 0)
                pytest.fail(f"topoeval {' '.join(args)} did not finish in {timeout} s")
            time.sleep(0.02)
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        return proc.returncode, out.read(), err.read(), usage.ru_maxrss * 1024


@pytest.fixture(scope="module")
def example(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("example")
    rc, _, err, _ = run_cli(["example", str(folder)], folder)
    assert rc == 0, err
    return folder


def materialise(argv: list[str], case_dir: Path, example: Path) -> list[str]:
    for name in EXAMPLE_FILES:
        shutil.copy(example / name, case_dir / name)
    needed = {m for a in argv for m in re.findall(r"\{([^}]+)\}", a)}
    for name in needed:
        if name in EXAMPLE_FILES:
            continue
        blob = FILES[name]()
        (case_dir / name).write_bytes(blob.encode() if isinstance(blob, str) else blob)
        for yaml_name, image in (("bomb.yaml", "bomb.pgm"), ("trunc.yaml", "trunc.pgm"), ("notimage.yaml", "notimage.pgm")):
            if name == yaml_name:
                data = FILES[image]()
                (case_dir / image).write_bytes(data)
    return [re.sub(r"\{([^}]+)\}", lambda m: str(case_dir / m.group(1)), a) for a in argv]


def files_in(folder: Path) -> set[Path]:
    return {p for p in folder.rglob("*") if p.is_file()}


def test_there_are_enough_cases():
    assert len(CASES) >= 80
    assert len({c[0] for c in CASES}) == len(CASES)


@pytest.mark.parametrize("argv, code, texts", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_hostile_input(example, tmp_path, argv, code, texts):
    args = materialise(argv, tmp_path, example)
    before = files_in(tmp_path)
    rc, out, err, peak = run_cli(args, tmp_path)
    lines = err.strip().splitlines()
    assert "Traceback" not in err and "Traceback" not in out
    assert rc == code, f"exit {rc}, stderr: {err}"
    assert len(lines) == 1, f"expected one stderr line, got: {err}"
    assert lines[0].startswith("error: ")
    for text in texts:
        assert text in lines[0], f"{text!r} not in {lines[0]!r}"
    assert "internal error" not in lines[0]
    assert files_in(tmp_path) == before, "a failed command left files behind"
    assert peak < MAX_RSS_BYTES, f"peak memory {peak / 2**20:.0f} MiB"


def test_version(tmp_path):
    from topoeval import __version__

    rc, out, err, _ = run_cli(["--version"], tmp_path)
    assert rc == 0 and out.strip() == f"topoeval {__version__}" and not err


def test_no_arguments_shows_help(tmp_path):
    rc, out, _, _ = run_cli([], tmp_path)
    assert rc == 0 and "Usage" in out and "eval" in out


def test_formats_lists_every_kind(tmp_path):
    rc, out, _, _ = run_cli(["formats"], tmp_path)
    assert rc == 0
    for text in ("graphs", "topoeval", "graphml", "hydra", "maps", "map_server", "trajectories", "tum", "episodes"):
        assert text in out


def test_help_texts_name_only_commands_that_exist(tmp_path):
    rc, out, _, _ = run_cli(["--help"], tmp_path)
    assert rc == 0
    for cmd in ("eval", "formats", "convert"):
        rc, text, _, _ = run_cli([cmd, "--help"], tmp_path)
        assert rc == 0
        for named in re.findall(r"`topoeval (\w[\w-]*)", text):
            assert named in out, f"{cmd} --help names `topoeval {named}`, which does not exist"


def test_scientific_notation_is_accepted(example, tmp_path):
    args = materialise(["eval", "--map", "{map.yaml}", "--graph", "{graph.json}", "--gt-traj", "{gt.tum}",
                        "--est-traj", "{est.tum}", "--set", "coverage_radius=5e0", "--set", "nav_pairs=1.0e1",
                        "--out", "r.json"], tmp_path, example)
    rc, _, err, _ = run_cli(args, tmp_path)
    assert rc == 0, err
    import json

    cfg = json.loads((tmp_path / "r.json").read_text())["config"]
    assert cfg["coverage_radius"] == 5.0 and cfg["nav_pairs"] == 10


def test_written_files_honour_the_umask(example, tmp_path):
    args = materialise(["eval", "--map", "{map.yaml}", "--graph", "{graph.json}", "--gt-traj", "{gt.tum}",
                        "--est-traj", "{est.tum}", "--set", "nav_pairs=10", "--out", "r.json"], tmp_path, example)
    old = os.umask(0o022)
    try:
        rc, _, err, _ = run_cli(args, tmp_path)
        rc2, _, err2, _ = run_cli(["example", "ex2"], tmp_path)
    finally:
        os.umask(old)
    assert rc == 0 and rc2 == 0, err + err2
    for path in (tmp_path / "r.json", *(tmp_path / "ex2").iterdir()):
        assert (path.stat().st_mode & 0o777) == 0o644, path


# --- silent wrong results, read through the library -------------------------------------------
def _png16(tmp_path: Path, values: np.ndarray) -> Path:
    from PIL import Image

    path = tmp_path / "map16.png"
    Image.fromarray(values.astype(np.uint16)).save(path)
    return path


def test_16_bit_maps_are_scaled_by_their_type_range(tmp_path):
    from topoeval.maps import FREE, OCCUPIED, UNKNOWN, load_map

    # walls (0) and unknown grey (205 of 255, scaled to 16 bits) only: nothing may read as free
    grey = round(205 / 255 * 65535)
    pixels = np.full((4, 6), grey)
    pixels[:, 0] = 0
    m = load_map(_png16(tmp_path, pixels), resolution=0.1)
    assert not (m.grid == FREE).any()
    assert (m.grid == OCCUPIED).sum() == 4 and (m.grid == UNKNOWN).sum() == 20
    # and full white is free
    m = load_map(_png16(tmp_path, np.full((3, 3), 65535)), resolution=0.1)
    assert (m.grid == FREE).all()


def test_a_16_bit_pgm_reads_like_its_8_bit_twin(tmp_path):
    from topoeval.maps import load_map

    levels8 = np.array([[0, 100, 205, 254, 255]], np.uint8)
    levels16 = levels8.astype(np.int64) * 257
    (tmp_path / "a.pgm").write_bytes(b"P5\n5 1\n255\n" + levels8.tobytes())
    (tmp_path / "b.pgm").write_bytes(b"P5\n5 1\n65535\n" + levels16.astype(">u2").tobytes())
    a = load_map(tmp_path / "a.pgm", resolution=0.1)
    b = load_map(tmp_path / "b.pgm", resolution=0.1)
    assert np.array_equal(a.grid, b.grid)


def test_duplicate_ids_are_refused_by_every_reader_that_has_ids(tmp_path):
    from topoeval.errors import TopoevalError
    from topoeval.graphio import load_graph

    names = ("dup-native.json", "dup-nodelink.json", "dup.graphml", "mp3d-dup.json", "csv-dup.csv")
    for name in names:
        path = tmp_path / name
        blob = FILES[name]()
        path.write_bytes(blob.encode() if isinstance(blob, str) else blob)
        if name.endswith(".csv"):
            (tmp_path / "edges.csv").write_text("u,v\n")
        with pytest.raises(TopoevalError, match="duplicate"):
            load_graph(path)


def test_episode_members_are_bounded_before_reading(tmp_path):
    """A member declaring 1e11 doubles is refused from its header, without allocating."""
    import resource

    from topoeval.errors import FormatError
    from topoeval.sim import open_episode

    path = tmp_path / "e.episode"
    path.write_bytes(FILES["npy-1e11.episode"]())
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    with pytest.raises(FormatError, match="timestamps.npy"):
        open_episode(path).timestamps
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 200 * 1024  # KiB


def test_a_valid_episode_of_the_hostile_kind_reads(tmp_path):
    """The generator of hostile episodes makes a valid one when nothing is patched."""
    from topoeval.sim import open_episode

    path = tmp_path / "ok.episode"
    from hostile import _episode

    path.write_bytes(_episode())
    ep = open_episode(path)
    assert len(ep) == 2 and len(list(ep.frames())) == 2 and ep.gt_map.shape == (4, 4)
