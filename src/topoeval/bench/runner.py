"""Running a benchmark's cases on one machine (`jobs` processes) or on a Dask cluster.

A worker process that dies (killed, out of memory, a crash in compiled code) takes down only the
cases it was running: they are recorded as failed, the pool is started again and the other cases go
on. When several cases were running beside the one that died, each is rerun alone once, so that only
the case that kills its worker is blamed. A case record that cannot be written (a full disk) stops
the run with one error: what is stored resumes on the next run.
"""

from __future__ import annotations

import os
import time
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import closing
from typing import Any

from .. import __version__
from .._io import check_output_dir, remove_stale_temp
from ..errors import TopoevalError
from .spec import BenchSpec
from .stages import case_id, case_stage, episode_path, scene_fields, simulate_stage
from .store import Store

Progress = Callable[[str, int, int], None]  # (stage, done, total)
Task = tuple[Any, Callable, tuple]  # (key, function, arguments)
Outcome = tuple[Any, Any, "str | None"]  # (key, result, why it has none)

WORKER_DIED = "the worker process running this case died (killed by a signal, out of memory, or a crash)"


def _init_worker(threads: int) -> None:
    import numba

    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))


def run_case(root: str, spec: BenchSpec, scene: str, method: str, condition: str, seed: int) -> dict[str, Any]:
    """One case (see `stages.case_stage`), with matplotlib's mathtext off: a '$' in a scene or
    method name is a character of the overlay's title, not a formula that fails the case."""
    if not spec.overlays:
        return case_stage(root, spec, scene, method, condition, seed)
    from .report import no_mathtext

    with no_mathtext():
        return case_stage(root, spec, scene, method, condition, seed)


def _why(err: BaseException) -> str:
    return str(err) if isinstance(err, TopoevalError) else f"{type(err).__name__}: {err}"


class _Inline:
    """Each task at once, in this process (jobs = 1)."""

    def run(self, tasks: list[Task]) -> Iterator[Outcome]:
        for key, fn, args in tasks:
            try:
                result = fn(*args)
            except Exception as err:  # reported as this task's failure; the others go on
                yield key, None, _why(err)
            else:
                yield key, result, None

    def close(self) -> None:
        pass


class _Local:
    """`jobs` worker processes, never more tasks at once than workers, so that the tasks a dying
    worker takes down are known; the pool is started again after a death."""

    def __init__(self, jobs: int) -> None:
        self.jobs = jobs
        self.threads = max(1, (os.cpu_count() or 1) // jobs)
        self.pool = self._new_pool()

    def _new_pool(self) -> ProcessPoolExecutor:
        import multiprocessing as mp

        return ProcessPoolExecutor(max_workers=self.jobs, mp_context=mp.get_context("spawn"),
                                   initializer=_init_worker, initargs=(self.threads,))

    def run(self, tasks: list[Task]) -> Iterator[Outcome]:
        queue: deque[Task] = deque(tasks)
        alone: deque[Task] = deque()  # running beside a worker that died: rerun one at a time
        rerun: set = set()
        running: dict[Future, Task] = {}
        try:
            while queue or alone or running:
                broken = False
                source, limit = (alone, 1) if alone else (queue, self.jobs)
                while source and len(running) < limit:
                    task = source.popleft()
                    try:
                        running[self.pool.submit(task[1], *task[2])] = task
                    except BrokenProcessPool:  # it never ran: it goes first on the next pool
                        source.appendleft(task)
                        broken = True
                        break
                lost: list[Task] = []
                outcomes: list[Outcome] = []
                for f in wait(running, return_when=FIRST_COMPLETED)[0] if running and not broken else ():
                    outcomes += _outcome(f, running.pop(f), lost)
                if broken or lost:  # the pool is broken: whatever still runs on it ends the same way
                    for f in wait(running)[0]:
                        outcomes += _outcome(f, running.pop(f), lost)
                    self.pool.shutdown(wait=True)
                    self.pool = self._new_pool()
                if len(lost) == 1:
                    key = lost[0][0]
                    outcomes.append((key, None, WORKER_DIED + ("; it died again when rerun alone" if key in rerun else "")))
                elif lost:
                    rerun.update(t[0] for t in lost)
                    alone.extend(lost)
                yield from outcomes
        finally:
            for f in running:
                f.cancel()

    def close(self) -> None:
        self.pool.shutdown(wait=False, cancel_futures=True)


def _outcome(f: Future, task: Task, lost: list[Task]) -> list[Outcome]:
    try:
        return [(task[0], f.result(), None)]
    except BrokenProcessPool:
        lost.append(task)
        return []
    except Exception as err:  # raised by the task itself, or its result could not be sent back
        return [(task[0], None, _why(err))]


class _Dask:
    """A Dask cluster: the scheduler's, or a local one of `jobs` workers."""

    def __init__(self, jobs: int, scheduler: str | None) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise TopoevalError("the dask backend needs the 'dask' extra: pip install 'topoeval[dask]'") from None
        self.cluster = None
        if scheduler:
            self.client = Client(scheduler)
        else:
            # each worker's compiled kernels get cores / jobs threads (set before numba starts there)
            threads = max(1, (os.cpu_count() or 1) // jobs)
            threads = min(threads, int(os.environ.get("NUMBA_NUM_THREADS") or threads))
            self.cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True, dashboard_address=None,
                                        env={"NUMBA_NUM_THREADS": str(threads)})
            self.client = Client(self.cluster)

    def run(self, tasks: list[Task]) -> Iterator[Outcome]:
        from distributed import as_completed as dask_completed

        futures = {self.client.submit(fn, *args): key for key, fn, args in tasks}
        for f in dask_completed(list(futures)):
            try:
                yield futures[f], f.result(), None
            except Exception as err:  # a task's own error, or a worker the cluster lost (KilledWorker)
                yield futures[f], None, _why(err)

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def _executor(backend: str, jobs: int, scheduler: str | None):
    if backend == "dask":
        return _Dask(jobs, scheduler)
    return _Inline() if jobs <= 1 else _Local(jobs)


def _warn_once(notes) -> None:
    """Each distinct warning of making the episodes (a log's re-timed clock), once: the seeds of a
    log share it, and its cases give none."""
    import warnings

    from ..recorded.carmen_clock import ClockWarning

    seen: set[str] = set()
    for message in (m for ms in notes for m in ms):
        if message not in seen:
            seen.add(message)
            warnings.warn(message, ClockWarning, stacklevel=2)


def _save(store: Store, record: dict[str, Any]) -> None:
    """Write a case record; when even that fails the results folder is unusable, and the run stops."""
    try:
        store.write_json(store.case_path(record["case"]), record)
    except TopoevalError as err:
        raise TopoevalError(f"{err} (the bench stopped; rerun it to resume once this is fixed)") from None


def run_bench(spec: BenchSpec, root: str | os.PathLike, *, jobs: int = 1, backend: str = "local",
              scheduler: str | None = None, progress: Progress | None = None) -> list[dict[str, Any]]:
    """Run every case of `spec` into the results folder `root` (resuming what is stored there).

    Returns the case records (status "ok" or "failed" with the error); tables and figures are made
    by `topoeval.bench.report.write_outputs`. Raises TopoevalError before any work when `root`
    cannot be written, and stops with one when a case record cannot be written.
    """
    if backend not in ("local", "dask"):
        raise TopoevalError(f"backend must be local or dask, got {backend!r}")
    root = check_output_dir(root, "results folder")
    store = Store(root)
    store.remove_stale_temps()
    store.write_json(root / "spec.json", {"format": "topoeval-bench", "topoeval_version": __version__,
                                          "spec": spec.to_dict(), "started": time.strftime("%Y-%m-%dT%H:%M:%S")})
    cases = spec.cases()
    episodes = sorted({(scene, seed) for scene, _, _, seed in cases})
    for scene, seed in episodes:  # an episode whose simulation was killed is simulated again, from scratch
        remove_stale_temp(episode_path(store, spec, scene, seed))
    tell = progress or (lambda stage, done, total: None)
    records: dict[str, dict] = {}

    with closing(_executor(backend, jobs, scheduler)) as executor:
        sim: dict[tuple[str, int], dict] = {}
        tell("simulate", 0, len(episodes))
        tasks = [((scene, seed), simulate_stage, (str(root), spec, scene, seed)) for scene, seed in episodes]
        with closing(executor.run(tasks)) as results:
            for done, (key, result, why) in enumerate(results, 1):
                sim[key] = result if why is None else {"ok": False, "error": f"simulate: {why}"}
                tell("simulate", done, len(episodes))
        _warn_once(sim[key].get("warnings") or [] for key in episodes)
        todo = []
        for scene, method, condition, seed in cases:
            ep = sim[(scene, seed)]
            if ep["ok"]:
                todo.append((scene, method, condition, seed))
                continue
            cid = case_id(scene, method, condition, seed)
            records[cid] = {"case": cid, **scene_fields(spec, scene), "method": method, "condition": condition, "seed": seed,
                            "status": "failed", "stage": "simulate", "error": ep["error"], "trace": ep.get("trace", "")}
            _save(store, records[cid])
        tell("cases", 0, len(todo))
        tasks = [(c, run_case, (str(root), spec, *c)) for c in todo]
        with closing(executor.run(tasks)) as results:
            for done, (key, rec, why) in enumerate(results, 1):
                if why is not None:
                    scene, method, condition, seed = key
                    rec = {"case": case_id(*key), **scene_fields(spec, scene), "method": method, "condition": condition,
                           "seed": seed, "status": "failed", "stage": "worker", "error": why}
                    _save(store, rec)
                records[rec["case"]] = rec
                tell("cases", done, len(todo))
    order = {case_id(*c): i for i, c in enumerate(cases)}
    return sorted(records.values(), key=lambda r: order.get(r["case"], 0))
