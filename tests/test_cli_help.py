"""The help of every command, through the installed executable: it shows, uses one vocabulary,
shows no value placeholder on flags, and keeps the old spellings working but out of sight."""

from __future__ import annotations

import re

import pytest

from test_hostile_inputs import run_cli

COMMANDS = [[], ["example"], ["eval"], ["plot"], ["config"], ["bench"], ["compare"], ["simulate"], ["episode"],
            ["episode", "info"], ["episode", "export"], ["episode", "from-carmen"], ["episode", "from-bag"],
            ["map"], ["methods"], ["convert"], ["formats"], ["scenes"], ["scenes", "list"], ["scenes", "show"],
            ["scenes", "export"]]
#: short letters and what each means, wherever it appears
LETTERS = {"-o": "--out", "-c": "--config", "-s": "--set", "-m": "--map", "-g": "--graph", "-e": "--episode",
           "-q": "--quiet", "-j": "--jobs", "-f": "--from", "-t": "--to"}
OLD = ["--condition", "-P", "-S", "-N", "--gt-tum", "--trajectory ", "-p "]


@pytest.fixture(scope="module")
def helps(tmp_path_factory):
    cwd = tmp_path_factory.mktemp("help")
    out = {}
    for cmd in COMMANDS:
        rc, stdout, stderr, _ = run_cli([*cmd, "--help"], cwd, timeout=60)
        assert rc == 0, (cmd, stderr)
        out[" ".join(cmd)] = stdout
    return out


def _rows(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln.lstrip("│ ").startswith(("-", "*"))]


@pytest.mark.parametrize("cmd", [" ".join(c) for c in COMMANDS])
def test_help_shows_usage_and_options(helps, cmd):
    text = helps[cmd]
    assert "Usage: topoeval" in text and "--help" in text
    assert "SPEC" not in text


@pytest.mark.parametrize("cmd", [" ".join(c) for c in COMMANDS])
def test_flags_show_no_value_placeholder(helps, cmd):
    assert "<bool>" not in helps[cmd]


def test_each_letter_means_one_thing(helps):
    for cmd, text in helps.items():
        for row in _rows(text):
            for letter in re.findall(r"(?<![\w-])-[a-zA-Z](?![\w-])", row):
                assert letter in LETTERS, f"{cmd}: unexpected short option {letter}"
                assert LETTERS[letter] in row, f"{cmd}: {letter} is not {LETTERS[letter]}: {row}"


def test_old_spellings_are_hidden(helps):
    for cmd, text in helps.items():
        for spelling in OLD:
            assert not any(spelling.strip() == w for row in _rows(text) for w in row.replace("│", " ").split()), \
                f"{cmd} shows {spelling}"
    assert "--poses" in helps["bench"] and "--poses" in helps["map"]


def test_old_spellings_still_work(tmp_path):
    rc, _, err, _ = run_cli(["bench", "--out", str(tmp_path / "r"), "--condition", "sideways"], tmp_path, timeout=60)
    assert rc == 1 and "sideways" in err
    rc, _, err, _ = run_cli(["bench", "--out", str(tmp_path / "r"), "--poses", "sideways"], tmp_path, timeout=60)
    assert rc == 1 and "--poses must be gt or odom" in err
    rc, _, err, _ = run_cli(["bench", "--out", str(tmp_path / "r"), "--poses", "gt", "--condition", "gt"], tmp_path,
                            timeout=60)
    assert rc == 1 and "same option" in err
    rc, _, err, _ = run_cli(["map", "-e", str(tmp_path / "none.episode"), "-m", "skeleton", "-o", str(tmp_path / "g.json")],
                            tmp_path, timeout=60)
    assert rc == 1 and "none.episode" in err  # -m still names the mapper here; the missing episode is the error
    rc, _, err, _ = run_cli(["map", "-e", str(tmp_path / "none.episode"), "-o", str(tmp_path / "g.json")], tmp_path,
                            timeout=60)
    assert rc == 2 and "--method" in err
