"""Mutation testing of the core modules and the metrics: run mutmut, print the kill rate per module.

    python benchmarks/mutation.py                 # everything in [tool.mutmut] only_mutate
    python benchmarks/mutation.py --group core    # graph.py, maps.py, trajectory.py, graphio readers
    python benchmarks/mutation.py --group metrics # metrics/
    python benchmarks/mutation.py --keep 'topoeval.graph.*'   # rerun some mutants in the last copy
    python benchmarks/mutation.py --group metrics --sample 300 --seed 1   # a uniform random sample
    python benchmarks/mutation.py --group core --sample 100 --fast-tests tests/test_graph.py  # quick pass first

The run happens in a scratch copy of src/, tests/ and pyproject.toml (default under the system's
temporary folder), so the checkout is never mutated. In that copy numba's decorators are stripped:
mutmut leaves decorated functions alone, and with NUMBA_DISABLE_JIT=1 (set here too) a kernel is
its plain Python function anyway. Equivalent mutants are listed in docs/testing.md and left out of
the rate. docs/testing.md gives the run times.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from collections import Counter, defaultdict
from fnmatch import fnmatch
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
        tests = [t for t in tests if "metrics" not in t and "visibility" not in t]
    start = pyproject.index("[tool.mutmut]")
    rest = re.search(r"^\[", pyproject[start + 1:], re.M)
    end = start + 1 + rest.start() if rest else len(pyproject)
    (work / "pyproject.toml").write_text(pyproject[:start] + mutmut_section(only, tests, base) + pyproject[end:],
                                         encoding="utf-8")


def module_of(name: str) -> str:
    return re.split(r"\.x[_ǁ]", name, maxsplit=1)[0]


def parse_results(results: str) -> dict[str, str]:
    """Mutant name -> status, from `mutmut results --all true`."""
    out = {}
    for line in results.splitlines():
        name, _, status = line.strip().rpartition(": ")
        if name.startswith("topoeval."):
            out[name] = status
    return out


def draw_sample(names: list[str], n: int, seed: int, patterns: list[str], exclude: set[str]) -> list[str]:
    """`n` mutant names drawn uniformly without replacement from those matching `patterns` (all when
    none) and not in `exclude`; the same names, seed and n give the same sample."""
    frame = sorted(x for x in names if x not in exclude and (not patterns or any(fnmatch(x, p) for p in patterns)))
    return sorted(random.Random(seed).sample(frame, min(n, len(frame))))


def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval (95% by default) for k successes in n trials."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def pytest_args(work: Path) -> list[str]:
    """The copy's `pytest_add_cli_args`, as mutmut passes them."""
    return tomllib.loads((work / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["mutmut"].get(
        "pytest_add_cli_args", [])


def mapped_tests(work: Path, name: str) -> list[str]:
    """The tests mutmut's stats run saw reach the mutated function (those mutmut itself would run)."""
    stats = json.loads((work / "mutants" / "mutmut-stats.json").read_text(encoding="utf-8"))
    return sorted(stats["tests_by_mangled_function_name"].get(re.sub(r"__mutmut_\d+$", "", name), []))


def run_pytest(work: Path, tests: list[str], mutant: str, env: dict, timeout: float) -> tuple[int | None, float]:
    """Exit code (None on timeout) and wall seconds of pytest -x over `tests` with `mutant` active,
    run in the copy's `mutants/` folder as mutmut runs it."""
    env = dict(env, MUTANT_UNDER_TEST=mutant, PYTHONPATH=str(work / "mutants" / "src"))
    t0 = time.perf_counter()
    try:
        rc = subprocess.run([sys.executable, "-m", "pytest", "-x", *pytest_args(work), *tests], cwd=work / "mutants",
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=timeout).returncode
    except subprocess.TimeoutExpired:
        rc = None
    return rc, time.perf_counter() - t0


def staged_run(work: Path, names: list[str], fast: list[str], more: list[str], env: dict, out: Path) -> dict:
    """Run each mutant first on the `fast` test files; the survivors then on the tests mutmut maps to
    their function (less those already run) plus `more`. A mutant is killed when any test fails, so a quick subset first
    gives the same verdicts at a fraction of the cost. Verdicts go to `out` (JSON) as they come, and
    mutants already there are not run again."""
    done = json.loads(out.read_text(encoding="utf-8")) if out.exists() else {}
    rc, base = run_pytest(work, fast, "", env, 3600)
    if rc != 0:
        raise SystemExit(f"the fast tests fail without a mutant (pytest exit {rc}): {' '.join(fast)}")
    timeout = max(60.0, 10 * base)
    print(f"fast tests without a mutant: {base:.0f} s; timeout per run {timeout:.0f} s", flush=True)
    for i, name in enumerate(names):
        if name in done:
            continue
        verdict = {}
        # the second run: what the first did not already run
        wide = sorted({t for t in mapped_tests(work, name) if t.split("::")[0] not in fast} | set(more))
        for stage, tests in (("fast", fast), ("wide", wide)):
            if not tests:
                break
            rc, sec = run_pytest(work, tests, name, env, timeout if stage == "fast" else 10 * timeout)
            verdict = {"status": "timeout" if rc is None else "killed" if rc in (1, 2) else
                       "survived" if rc == 0 else f"pytest exit {rc}", "stage": stage,
                       "seconds": round(verdict.get("seconds", 0.0) + sec, 1)}
            if verdict["status"] != "survived":
                break
        done[name] = verdict
        out.write_text(json.dumps(done, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
        print(f"{i + 1}/{len(names)} {name}: {verdict['status']} ({verdict['stage']}, "
              f"{verdict.get('seconds', 0):.0f} s)", flush=True)
    return done


def summarise(results: str, equivalent: dict[str, str], only: set[str] | None = None,
              staged: dict | None = None) -> dict:
    per: dict[str, Counter] = defaultdict(Counter)
    survivors = []
    statuses = parse_results(results)
    for name, verdict in (staged or {}).items():
        if name in statuses:
            statuses[name] = verdict["status"]
    for name, status in statuses.items():
        if only is not None and name not in only:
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
    lo, hi = wilson(total["killed"], tested)
    print(f"kill rate 95% interval (Wilson): {100 * lo:.1f}% to {100 * hi:.1f}%")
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
    ap.add_argument("--sample", type=int, metavar="N",
                    help="run N mutants drawn uniformly at random (from those matching the names given, if any)")
    ap.add_argument("--seed", type=int, default=0, help="seed of --sample (default 0)")
    ap.add_argument("--exclude", type=Path, metavar="FILE",
                    help="with --sample: leave the mutant names in FILE (one a line) out of the draw")
    ap.add_argument("--fast-tests", nargs="+", metavar="TEST",
                    help="run each mutant first on these test files (pytest -x, the mutant on); only the "
                         "survivors then on the tests mutmut maps to their function; verdicts in "
                         "<workdir>/staged.json")
    ap.add_argument("--more-tests", nargs="+", metavar="TEST", default=[],
                    help="with --fast-tests: test files added to the survivors' second run")
    args = ap.parse_args(argv)
    work = args.workdir.resolve()
    mutmut = [sys.executable, "-m", "mutmut"]
    env = dict(os.environ, NUMBA_DISABLE_JIT="1", HYPOTHESIS_PROFILE="ci")

    def results() -> str:
        return subprocess.run([*mutmut, "results", "--all", "true"], cwd=work, env=env, capture_output=True,
                              text=True, check=True).stdout

    seconds = None
    names = list(args.mutants)
    sample_file = work / "sample.txt"
    if not args.report_only:
        if not args.keep:
            prepare(work, args.group)
        else:  # new and changed tests join the copy; the sources stay as they were mutated
            ignore = shutil.ignore_patterns("__pycache__", ".hypothesis")
            shutil.copytree(ROOT / "tests", work / "tests", ignore=ignore, dirs_exist_ok=True)
            shutil.copytree(ROOT / "tests", work / "mutants" / "tests", ignore=ignore, dirs_exist_ok=True)
        t0 = time.perf_counter()
        if args.sample is not None:
            if not parse_results(results()):
                # make the mutants and map the tests; the name matches nothing, so no mutant runs yet
                subprocess.run([*mutmut, "run", "--max-children", str(args.jobs), "none.x_none__mutmut_0"],
                               cwd=work, env=env, check=False, capture_output=True)
            exclude = set(args.exclude.read_text(encoding="utf-8").split()) if args.exclude else set()
            names = draw_sample(list(parse_results(results())), args.sample, args.seed, names, exclude)
            sample_file.write_text("".join(f"{x}\n" for x in names), encoding="utf-8")
            print(f"{len(names)} mutants drawn (seed {args.seed}): {sample_file}")
        if args.fast_tests:
            if not parse_results(results()):
                subprocess.run([*mutmut, "run", "--max-children", str(args.jobs), "none.x_none__mutmut_0"],
                               cwd=work, env=env, check=False, capture_output=True)
            made = list(parse_results(results()))
            todo = [x for x in made if not names or any(fnmatch(x, p) for p in names)]
            if args.sample is not None:  # in random order: the mutants done when a run is stopped are a uniform sample too
                random.Random(args.seed).shuffle(todo)
            staged_run(work, todo, args.fast_tests, args.more_tests, env, work / "staged.json")
        elif names or args.sample is None:
            subprocess.run([*mutmut, "run", "--max-children", str(args.jobs), *names], cwd=work, env=env,
                           check=False)
        seconds = time.perf_counter() - t0
    out = results()
    only = None
    if args.sample is not None and sample_file.exists():  # with --report-only: the last sample's table
        only = set(sample_file.read_text(encoding="utf-8").split())
    staged_file = work / "staged.json"
    staged = json.loads(staged_file.read_text(encoding="utf-8")) if staged_file.exists() else None
    summary = summarise(out, equivalent_mutants(), only, staged)
    (work / "summary.json").write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")
    report(summary, seconds)
    print(f"{len(summary['survivors'])} surviving mutants: {work / 'summary.json'}; "
          f"'cd {work} && mutmut show NAME' shows one")
    return 0


if __name__ == "__main__":
    sys.exit(main())
