"""`topoeval bench` and `topoeval compare`: the paper's experiment end to end, and merging runs."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ._common import CONDITION_OF_POSES, FLAG, POSES, console, help_option, old, out, progress

FAILED_EXIT = 3  # the run finished, but some cases failed (see failures.md)


def print_summary(rows, title: str) -> None:
    from rich.table import Table
    from rich.text import Text

    from ..bench.aggregate import TABLE_METRICS
    from ..result import METRICS

    table = Table(title=title)
    for col in ("method", "condition", "scenes"):
        table.add_column(col)
    for m in TABLE_METRICS:
        table.add_column(METRICS[m].label + (" ↓" if METRICS[m].better == "lower" else " ↑"), justify="right")
    for r in rows:
        cells = []
        for m in TABLE_METRICS:
            s = r[m]
            cells.append("-" if s.n == 0 else (f"{s.mean:.2f}±{s.std:.2f}" if m == "components" else f"{s.mean:.3f}±{s.std:.3f}"))
        scenes = f"{r['scenes']}" + (f" ({r['failed']} failed)" if r.get("failed") else "")
        table.add_row(Text(r["method"]), Text(r["condition"]), scenes, *cells)  # names are text, not markup
    out.print(table)


def register(app: typer.Typer) -> None:
    @app.command("bench", add_help_option=False)
    def bench_cmd(
        out_dir: Path = typer.Option(Path("results"), "--out", "-o", help="Results folder (reused: a rerun resumes)."),
        quick: bool = typer.Option(False, "--quick", help="A first look: the suite's 3 smallest scenes, routes cut to 20 m (suite-v1: 40 m).", metavar=FLAG),
        scene: Optional[list[str]] = typer.Option(None, "--scene", help="Scene: a suite name, KIND:SEED, a mesh or map file, carmen:LOG (a CARMEN log) or real-2d:DIR "
                                          "(every *.log / *.log.gz in DIR). Repeatable; default: the suite's scenes."),
        suite: Optional[str] = typer.Option(None, "--suite", help="Scene suite run when no --scene is given: suite-v2 "
                                                                  "(default: large homes, exploration routes) or suite-v1."),
        method: Optional[list[str]] = typer.Option(
            None, "--method", help="Mapper name, 'module:Class', or 'graphs:DIR' (repeatable); default: all registered."),
        poses: Optional[list[str]] = typer.Option(
            None, "--poses", help="Poses the mappers are given: gt and/or odom (odometry with the paper's noise; "
                                  "recorded as condition 'paper'). Repeatable; default both."),
        seed: Optional[list[int]] = typer.Option(None, "--seed", help="Seed (repeatable); default 0."),
        max_length: Optional[float] = typer.Option(None, "--max-length", help="Cut trajectories to this many metres."),
        sensor: Optional[str] = typer.Option(None, "--sensor", help="Simulated sensor (default panoramic)."),
        config: Optional[Path] = typer.Option(None, "--config", "-c", help="Bench YAML (scenes, methods, eval: ...)."),
        set_: Optional[list[str]] = typer.Option(None, "--set", "-s", help="Evaluation override key=value (repeatable)."),
        jobs: int = typer.Option(1, "--jobs", "-j", min=1, help="Parallel worker processes."),
        backend: str = typer.Option("local", "--backend", help="local (processes on this machine) or dask."),
        scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Dask scheduler address (default: a local cluster)."),
        condition: Optional[list[str]] = old("--condition"),
        _help: bool = help_option(),
    ) -> None:
        """Run scenes x mappers x {ground-truth poses, odometry}: simulate, map, evaluate, tabulate.

        Writes summary.{csv,md,tex}, tables/, figures/, failures.md and report.html into --out.
        Exit code 0 when every case succeeded, 3 when some failed (the others are still reported),
        1 for a bad setting or an unwritable --out (before any work).
        """
        import time

        from .._io import check_output_dir
        from ..bench import make_spec, run_bench, summary, write_outputs
        from ..errors import TopoevalError

        if backend not in ("local", "dask"):
            raise TopoevalError(f"--backend must be local or dask, got {backend!r}")
        for p in poses or []:
            if p not in POSES:
                raise TopoevalError(f"--poses must be gt or odom, got {p!r}")
        if poses and len(set(poses)) < len(poses):
            raise TopoevalError("--poses gives the same poses twice")
        if poses and condition:
            raise TopoevalError("--poses and --condition are the same option; give one")
        if poses:
            condition = [CONDITION_OF_POSES[p] for p in poses]
        spec = make_spec(quick=quick, scenes=scene, methods=method, conditions=condition, seeds=seed,
                         config_file=config, overrides=set_ or [], max_length_m=max_length, sensor=sensor,
                         suite=suite)
        check_output_dir(out_dir, "results folder")
        n = len(spec.cases())
        console.print(f"{len(spec.scenes)} scenes x {len(spec.methods)} methods x {len(spec.conditions)} conditions "
                      f"x {len(spec.seeds)} seeds = {n} cases -> {out_dir}")
        t0 = time.perf_counter()
        with progress() as bar:
            tasks: dict[str, int] = {}

            def tell(stage: str, done: int, total: int) -> None:
                if stage not in tasks:
                    tasks[stage] = bar.add_task("simulating episodes" if stage == "simulate" else "mapping + evaluating",
                                                total=total)
                bar.update(tasks[stage], completed=done, total=total)

            records = run_bench(spec, out_dir, jobs=jobs, backend=backend, scheduler=scheduler, progress=tell)
        from ..bench.store import Store

        title = f"topoeval bench ({spec.profile}) — mean ± std over scenes"
        try:
            rows = write_outputs(records, out_dir, Store(out_dir).read_json(out_dir / "spec.json"))
        except TopoevalError:
            print_summary(summary(records), title)  # what was computed is shown, then the error
            raise
        print_summary(rows, title)
        failed = [r for r in records if r["status"] != "ok"]
        out.print(f"{n - len(failed)}/{n} cases ok in {time.perf_counter() - t0:.0f} s; report: {out_dir / 'report.html'}")
        if failed:
            for r in failed[:10]:
                out.print(f"  failed: {r['case']} ({r.get('stage')}): {r.get('error')}", markup=False)
            raise typer.Exit(FAILED_EXIT)

    @app.command("compare", add_help_option=False)
    def compare_cmd(
        runs: list[Path] = typer.Argument(..., help="Results folders of `topoeval bench` runs."),
        out_dir: Optional[Path] = typer.Option(None, "--out", "-o", help="Write compare.{csv,md} and compare.png here."),
        label: Optional[list[str]] = typer.Option(None, "--label", help="A name per run (default: folder names)."),
        _help: bool = help_option(),
    ) -> None:
        """Merge benchmark results into one table and one plot, e.g. a method across parameter settings."""
        from ..bench.compare import compare_runs

        rows, files = compare_runs(runs, labels=label, out_dir=out_dir)
        print_summary([{**r, "method": f"{r['run']}: {r['method']}"} for r in rows], "topoeval compare")
        for f in files:
            out.print(f"written {f}")
