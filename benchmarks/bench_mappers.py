"""Frames per second of each mapper on a large scene of the default suite, on one core.

The episode (panoramic depth, `paper` odometry noise) is simulated once into a temporary folder
(or read with --episode); its frames are loaded into memory first, so the times are the mappers'
own: every `update()` and the final `graph()`. The target is the paper's simulator rate, 15 Hz.

    python benchmarks/bench_mappers.py                       # office-5, 600 frames
    python benchmarks/bench_mappers.py --frames 0            # the whole trajectory
    python benchmarks/bench_mappers.py --scene house-5 --methods skeleton gvd3d
    python benchmarks/bench_mappers.py --episode run.episode
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

# one core: pin the process before NumPy starts its thread pools
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")
if hasattr(os, "sched_setaffinity"):
    os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})

from topoeval.mappers import frames_for, get_mapper, list_mappers  # noqa: E402
from topoeval.sim import open_episode, simulate  # noqa: E402

RATE_HZ = 15.0


def bench(frames: list, method: str, poses: str) -> tuple[float, float, int, int]:
    """(frames/s over all updates and the final graph, worst single update in ms, vertices, edges)."""
    # a short warm-up run compiles the Numba kernels outside the timing
    warm = get_mapper(method)
    for f in frames[:30]:
        warm.update(f)
    warm.graph()
    mapper = get_mapper(method)
    worst = 0.0
    t0 = time.perf_counter()
    for f in frames:
        t = time.perf_counter()
        mapper.update(f)
        worst = max(worst, time.perf_counter() - t)
    g = mapper.graph()
    total = time.perf_counter() - t0
    return len(frames) / total, worst * 1000, g.num_vertices, g.num_edges


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", default="office-5", help="suite scene (default: office-5, the largest)")
    ap.add_argument("--episode", type=Path, help="use this episode instead of simulating one")
    ap.add_argument("--frames", type=int, default=600, help="frames to run (0: all)")
    ap.add_argument("--methods", nargs="*", help="mappers to time (default: all)")
    ap.add_argument("--poses", default="odom", choices=("odom", "gt"))
    args = ap.parse_args()
    methods = args.methods or [n for n, _ in list_mappers()]
    with tempfile.TemporaryDirectory() as tmp:
        path = args.episode
        if path is None:
            path = Path(tmp) / f"{args.scene}.episode"
            t = time.perf_counter()
            simulate(args.scene, out=path, noise="paper", seed=0)
            print(f"simulated {args.scene} in {time.perf_counter() - t:.1f} s")
        ep = open_episode(path)
        frames = list(frames_for(ep, args.poses))
        if args.frames > 0:
            frames = frames[: args.frames]
        points = sum(len(f.points) for f in frames) / max(len(frames), 1)
        print(f"{path.name}: {len(frames)} frames of {len(ep)}, {points:.0f} points per frame, one core\n")
        print(f"{'mapper':12s} {'frames/s':>9s} {'x 15 Hz':>8s} {'worst ms':>9s} {'vertices':>9s} {'edges':>7s}")
        for m in methods:
            fps, worst, nv, ne = bench(frames, m, args.poses)
            print(f"{m:12s} {fps:9.1f} {fps / RATE_HZ:8.1f} {worst:9.1f} {nv:9d} {ne:7d}")


if __name__ == "__main__":
    main()
