"""Mutation testing of the core modules and the metrics: run mutmut, print the kill rate per module.

    python benchmarks/mutation.py                 # everything in [tool.mutmut] only_mutate
    python benchmarks/mutation.py --group core    # graph.py, maps.py, trajectory.py, graphio readers
    python benchmarks/mutation.py --group metrics # metrics/
    python benchmarks/mutation.py --keep 'topoeval.graph.*'   # rerun some mutants in the last copy

The run happens in a scratch copy of src/, tests/ and pyproject.toml (default under the system's
temporary folder), so the checkout is never mutated. In that copy numba's decorators are stripped:
mutmut leaves decorated functions alone, and with NUMBA_DISABLE_JIT=1 (set here too) a kernel is
its plain Python function anyway. Equivalent mutants are listed in docs/testing.md and left out of
the rate. docs/testing.md gives the run times.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from collections import Counter, defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
KILLED = {"killed", "timeout", "segfault"}


def equivalent_mutants() -> dict[str, str]:
    """Mutant name -> reason, from the list in docs/testing.md (lines "- `name`: reason")."""
    text = (ROOT / "docs" / "testing.md").read_text(encoding="utf-8") if (ROOT / "docs" / "testing.md").exists() else ""
    return {m.group(1): m.group(2).strip() for m in re.finditer(r"^- `(topoeval\.[^`]+__mutmut_\d+)`:?(.*)$", text, re.M)}


def mutmut_section(only_mutate: list[str], tests: list[str], base: dict) -> str:
    lines = ["[tool.mutmut]"]
    for key, value in base.items():
        if key == "only_mutate":
            value = only_mutate
        elif key == "pytest_add_cli_args_test_selection":
            value = tests
        lines.append(f"{key} = {json.dumps(value)}")
    return "\n".join(lines) + "\n"


def prepare(work: Path, group: str) -> None:
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc", "*.egg-info", ".hypothesis")
    shutil.copytree(ROOT / "src", work / "src", ignore=ignore)
    shutil.copytree(ROOT / "tests", work / "tests", ignore=ignore)
    for path in (work / "src").rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        stripped = re.sub(r"^[ \t]*@njit\b.*\n", "", text, flags=re.M)
        if stripped != text:
            path.write_text(stripped, encoding="utf-8")
    pyproject = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    base = tomllib.loads(pyproject)["tool"]["mutmut"]
    only = [p for p in base["only_mutate"] if group == "all" or (group == "metrics") == ("/metrics/" in p)]
    tests = [t for t in base["pytest_add_cli_args_test_selection"] if (ROOT / t).exists()]
    if group == "core":
        tests = [t for t in tests if "metrics" not in t]
    start = pyproject.index("[tool.mutmut]")
    rest = re.search(r"^\[", pyproject[start + 1:], re.M)
    end = start + 1 + rest.start() if rest else len(pyproject)
    (work / "pyproject.toml").write_text(pyproject[:start] + mutmut_section(only, tests, base) + pyproject[end:],
                                         encoding="utf-8")


def module_of(name: str) -> str:
    return re.split(r"\.x[_ǁ]", name, maxsplit=1)[0]


def summarise(results: str, equivalent: dict[str, str]) -> dict:
    per: dict[str, Counter] = defaultdict(Counter)
    survivors = []
    for line in results.splitlines():
        name, _, status = line.strip().rpartition(": ")
        if not name.startswith("topoeval."):
            continue
        mod = module_of(name)
        if name in equivalent:
            per[mod]["equivalent"] += 1
        elif status in KILLED:
            per[mod]["killed"] += 1
        elif status in ("skipped", "not checked"):
            per[mod][status] += 1
        else:
            per[mod]["alive"] += 1
            survivors.append(f"{name}: {status}")
    return {"modules": {m: dict(c) for m, c in sorted(per.items())}, "survivors": survivors}


def report(summary: dict, seconds: float | None) -> None:
    total = Counter()
    print(f"{'module':38} {'mutants':>8} {'equiv':>6} {'killed':>7} {'alive':>6} {'kill rate':>9}")
    for mod, c in summary["modules"].items():
        total.update(c)
        n = sum(c.values())
        tested = c.get("killed", 0) + c.get("alive", 0)
        rate = 100.0 * c.get("killed", 0) / tested if tested else 100.0
        print(f"{mod:38} {n:8d} {c.get('equivalent', 0):6d} {c.get('killed', 0):7d} {c.get('alive', 0):6d} {rate:8.1f}%")
    tested = total["killed"] + total["alive"]
    rate = 100.0 * total["killed"] / tested if tested else 100.0
    print(f"{'all':38} {sum(total.values()):8d} {total['equivalent']:6d} {total['killed']:7d} {total['alive']:6d} "
          f"{rate:8.1f}%")
    if seconds is not None:
        print(f"run time {seconds:.0f} s")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("mutants", nargs="*", help="mutant names or globs to (re)run; default all")
    ap.add_argument("--group", choices=("all", "core", "metrics"), default="all")
    ap.add_argument("--workdir", type=Path, default=Path(tempfile.gettempdir()) / "topoeval-mutation")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--keep", action="store_true", help="reuse the last copy and its results (rerun survivors)")
    ap.add_argument("--report-only", action="store_true", help="only summarise the last run's results")
    args = ap.parse_args(argv)
    work = args.workdir.resolve()
    mutmut = [sys.executable, "-m", "mutmut"]
    env = dict(os.environ, NUMBA_DISABLE_JIT="1", HYPOTHESIS_PROFILE="ci")
    seconds = None
    if not args.report_only:
        if not args.keep:
            prepare(work, args.group)
        else:  # new and changed tests join the copy; the sources stay as they were mutated
            ignore = shutil.ignore_patterns("__pycache__", ".hypothesis")
            shutil.copytree(ROOT / "tests", work / "tests", ignore=ignore, dirs_exist_ok=True)
            shutil.copytree(ROOT / "tests", work / "mutants" / "tests", ignore=ignore, dirs_exist_ok=True)
        t0 = time.perf_counter()
        subprocess.run([*mutmut, "run", "--max-children", str(args.jobs), *args.mutants], cwd=work, env=env,
                       check=False)
        seconds = time.perf_counter() - t0
    out = subprocess.run([*mutmut, "results", "--all", "true"], cwd=work, env=env, capture_output=True, text=True,
                         check=True).stdout
    summary = summarise(out, equivalent_mutants())
    (work / "summary.json").write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")
    report(summary, seconds)
    print(f"{len(summary['survivors'])} surviving mutants: {work / 'summary.json'}; "
          f"'cd {work} && mutmut show NAME' shows one")
    return 0


if __name__ == "__main__":
    sys.exit(main())
