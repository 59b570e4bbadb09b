"""Frames per second of the `localgrid` mapper on one core, against the sensor's 15 Hz.

Simulates an episode (the suite's largest scene, office-5, by default), pins the process to one
core, then times the mapper three ways: its own work per frame (the frames decoded beforehand),
the whole `run_mapper` call (decoding included), and the final `graph()` call.

    python benchmarks/bench_localgrid.py                         # office-5, panoramic RGB-D
    python benchmarks/bench_localgrid.py --sensor lidar
    python benchmarks/bench_localgrid.py --scene house:101 --max-length 60
    python benchmarks/bench_localgrid.py --episode run.episode -P match_cov=true
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="office-5")
    ap.add_argument("--sensor", default="panoramic", choices=["panoramic", "lidar"])
    ap.add_argument("--max-length", type=float, default=None, help="cut the trajectory after this many metres")
    ap.add_argument("--poses", default="odom", choices=["odom", "gt"])
    ap.add_argument("--episode", default=None, help="time on this episode file instead of simulating one")
    ap.add_argument("-P", dest="params", action="append", default=[], help="mapper parameter NAME=VALUE")
    args = ap.parse_args()
    params = {}
    for kv in args.params:
        k, _, v = kv.partition("=")
        params[k] = json.loads(v) if v[:1] in "-0123456789[{tf" else v

    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")

    from topoeval.mappers import frames_for, get_mapper, run_mapper
    from topoeval.sim import open_episode, simulate

    with tempfile.TemporaryDirectory() as tmp:
        if args.episode:
            path = Path(args.episode)
        else:
            from topoeval.scenes import get_scene

            path = simulate(get_scene(args.scene), out=Path(tmp) / "bench.episode", sensor=args.sensor, noise="paper",
                            seed=0, max_length_m=args.max_length)
        ep = open_episode(path)
        n = len(ep)
        duration = float(ep.timestamps[-1] - ep.timestamps[0])
        rate = (n - 1) / duration if duration > 0 else float("nan")

        # warm-up: compile the kernels on a few frames
        warm = get_mapper("localgrid", **params)
        for i, f in enumerate(frames_for(ep, args.poses)):
            warm.update(f)
            if i == 30:
                break
        warm.graph()

        frames = list(frames_for(ep, args.poses))
        mapper = get_mapper("localgrid", **params)
        t0, c0 = time.perf_counter(), time.process_time()
        for f in frames:
            mapper.update(f)
        t_update, c_update = time.perf_counter() - t0, time.process_time() - c0
        t0 = time.perf_counter()
        graph = mapper.graph()
        t_graph = time.perf_counter() - t0
        del frames

        t0, c0 = time.perf_counter(), time.process_time()
        run_mapper(ep, "localgrid", poses=args.poses, params=params)
        t_run, c_run = time.perf_counter() - t0, time.process_time() - c0

    print(f"episode: {args.episode or args.scene}, {args.sensor}, {n} frames over {duration:.0f} s "
          f"({rate:.1f} Hz), poses {args.poses}; one core")
    print(f"graph: {graph.num_vertices} vertices, {graph.num_edges} edges; {mapper.stats}")
    # wall clock, and CPU time (the wall clock is noisy on a shared machine)
    print("| what | seconds | frames/s | x real time | CPU seconds | frames/s by CPU |")
    print("|---|---:|---:|---:|---:|---:|")
    for label, secs, cpu in (("update() per frame", t_update, c_update),
                             ("run_mapper (decoding + update + graph)", t_run, c_run)):
        print(f"| {label} | {secs:.1f} | {n / secs:.0f} | {n / secs / rate:.1f} | {cpu:.1f} | {n / cpu:.0f} |")
    print(f"| graph() once at the end | {t_graph:.2f} | | |")


if __name__ == "__main__":
    main()
