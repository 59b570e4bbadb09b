"""Running a benchmark's cases on one machine (`jobs` processes) or on a Dask cluster."""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

from .. import __version__
from .spec import BenchSpec
from .stages import case_id, case_stage, simulate_stage
from .store import Store

Progress = Callable[[str, int, int], None]  # (stage, done, total)


def _init_worker(threads: int) -> None:
    import numba

    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))


class _Inline:
    """The executor interface, running each task at once in this process."""

    def submit(self, fn, *args) -> Future:
        f: Future = Future()
        f.set_result(fn(*args))
        return f

    def shutdown(self) -> None:
        pass


def _executor(backend: str, jobs: int, scheduler: str | None):
    if backend == "dask":
        try:
            from distributed import Client, LocalCluster
        except ImportError as err:
            from ..errors import TopoevalError

            raise TopoevalError("the dask backend needs the 'dask' extra: pip install 'topoeval[dask]'") from err
        if scheduler:
            client = Client(scheduler)
        else:
            cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True, dashboard_address=None)
            client = Client(cluster)
        return client
    if jobs <= 1:
        return _Inline()
    import multiprocessing as mp

    threads = max(1, (os.cpu_count() or 1) // jobs)
    return ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("spawn"), initializer=_init_worker,
                               initargs=(threads,))


def _close(executor) -> None:
    if hasattr(executor, "shutdown"):
        executor.shutdown()
    if hasattr(executor, "close"):  # dask Client (and its LocalCluster)
        cluster = getattr(executor, "cluster", None)
        executor.close()
        if cluster is not None:
            cluster.close()


def _gather(futures: Iterable, backend: str):
    if backend == "dask":
        from distributed import as_completed as dask_completed

        for f in dask_completed(list(futures)):
            yield f
    else:
        yield from as_completed(list(futures))


def run_bench(spec: BenchSpec, root: str | os.PathLike, *, jobs: int = 1, backend: str = "local",
              scheduler: str | None = None, progress: Progress | None = None) -> list[dict[str, Any]]:
    """Run every case of `spec` into the results folder `root` (resuming what is stored there).

    Returns the case records (status "ok" or "failed" with the error); tables and figures are made
    by `topoeval.bench.report.write_outputs`.
    """
    root = Path(root)
    store = Store(root)
    store.write_json(root / "spec.json", {"format": "topoeval-bench", "topoeval_version": __version__,
                                          "spec": spec.to_dict(), "started": time.strftime("%Y-%m-%dT%H:%M:%S")})
    episodes = sorted({(scene, seed) for scene, _, _, seed in spec.cases()})
    cases = spec.cases()
    tell = progress or (lambda stage, done, total: None)
    executor = _executor(backend, jobs, scheduler)
    records: dict[str, dict] = {}
    try:
        sim: dict[tuple[str, int], dict] = {}
        futures = {executor.submit(simulate_stage, str(root), spec, scene, seed): (scene, seed) for scene, seed in episodes}
        tell("simulate", 0, len(futures))
        for done, f in enumerate(_gather(futures, backend), 1):
            sim[futures[f]] = f.result()
            tell("simulate", done, len(futures))
        todo = []
        for scene, method, condition, seed in cases:
            ep = sim[(scene, seed)]
            if not ep["ok"]:
                cid = case_id(scene, method, condition, seed)
                rec = {"case": cid, "scene": scene, "method": method, "condition": condition, "seed": seed,
                       "status": "failed", "stage": "simulate", "error": ep["error"], "trace": ep.get("trace", "")}
                store.write_json(store.case_path(cid), rec)
                records[cid] = rec
            else:
                todo.append((scene, method, condition, seed))
        futures = {executor.submit(case_stage, str(root), spec, *c): c for c in todo}
        tell("cases", 0, len(futures))
        for done, f in enumerate(_gather(futures, backend), 1):
            rec = f.result()
            records[rec["case"]] = rec
            tell("cases", done, len(futures))
    finally:
        _close(executor)
    order = {case_id(*c): i for i, c in enumerate(cases)}
    return sorted(records.values(), key=lambda r: order.get(r["case"], 0))
