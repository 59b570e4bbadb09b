"""Sensor-resolution study: the mappers' metrics at several panoramic depth-camera resolutions.

For each scene, one episode per resolution (the same route, noise and seed; only the four cameras'
pixel count changes), every mapper under each condition (ground-truth poses, the paper's odometry),
scored against the scene's ground truth, which is built once per scene. Prints a table per
resolution and, per mapper and condition, the largest absolute difference of any metric from the
finest resolution.

    python benchmarks/sensor_study.py --scene v2-house-01 --max-length 30
    python benchmarks/sensor_study.py --scene v2-house-01 --scene v2-house-02 --resolution 64x36 --resolution 640x360

The 640x360 rig casts 921,600 rays per frame (100 times the default 64x36): on a CPU expect a few
frames per second there, so keep --max-length short on a laptop.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

RESOLUTIONS = ("64x36", "160x90", "320x180", "640x360")
METRICS = ("components", "coverage", "consistency", "p_obstacle", "success", "spl")


def _resolution(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"resolution {text!r}: use WIDTHxHEIGHT, e.g. 160x90") from None
    if w <= 0 or h <= 0:
        raise argparse.ArgumentTypeError(f"resolution {text!r}: both sides must be positive")
    return w, h


def _value(values: dict, name: str) -> float:
    """A metric by name, matched case-insensitively against the result's keys (nan when absent)."""
    for key, v in values.items():
        if key.lower() == name:
            return float(v)
    return math.nan


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", action="append", help="scene name (repeat; default v2-house-01)")
    ap.add_argument("--resolution", action="append", type=_resolution, help="WIDTHxHEIGHT per camera (repeat)")
    ap.add_argument("--method", action="append", help="mapper (repeat; default: the bench's default mappers)")
    ap.add_argument("--condition", action="append", choices=("gt", "paper"), help="poses (repeat; default both)")
    ap.add_argument("--max-length", type=float, default=30.0, help="metres of each scene's route (default 30)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, help="folder for the episodes (default: a temporary one)")
    args = ap.parse_args(argv)

    from topoeval.bench.spec import default_methods
    from topoeval.config import load_config
    from topoeval.mappers import run_mapper
    from topoeval.metrics import evaluate
    from topoeval.metrics.ground_truth import build_ground_truth
    from topoeval.scenes import open_scene
    from topoeval.sim import open_episode, simulate

    scenes = args.scene or ["v2-house-01"]
    resolutions = args.resolution or [_resolution(r) for r in RESOLUTIONS]
    methods = args.method or list(default_methods())
    conditions = args.condition or ["gt", "paper"]
    cfg = load_config(None, []).replace(outside_vertices="allow")
    out = args.out or Path(tempfile.mkdtemp(prefix="sensor-study-"))
    out.mkdir(parents=True, exist_ok=True)

    rows: dict[tuple[str, str, str], dict[tuple[int, int], dict[str, float]]] = {}
    for scene_name in scenes:
        scene = open_scene(scene_name)
        truth = None
        for w, h in resolutions:
            path = out / f"{scene_name}-{w}x{h}-s{args.seed}.episode"
            t0, c0 = time.perf_counter(), time.process_time()
            simulate(scene, out=path, sensor="panoramic", sensor_options={"width": w, "image_height": h},
                     seed=args.seed, max_length_m=args.max_length)
            episode = open_episode(path)
            sim_s = time.perf_counter() - t0
            print(f"{scene_name} {w}x{h}: {len(episode)} frames simulated in {sim_s:.1f} s "
                  f"({time.process_time() - c0:.1f} s CPU, {len(episode) / sim_s:.1f} fps)", flush=True)
            if truth is None:  # the same map and route at every resolution
                truth = build_ground_truth(episode.gt_map, cfg, episode.gt_trajectory())
            for method in methods:
                for condition in conditions:
                    t0 = time.perf_counter()
                    graph = run_mapper(episode, method, poses="gt" if condition == "gt" else "odom")
                    est = episode.gt_trajectory() if condition == "gt" else episode.odom_trajectory()
                    result = evaluate(graph, episode.gt_map, episode.gt_trajectory(), est, cfg, ground_truth=truth)
                    values = {m: _value(result.values, m) for m in METRICS}
                    values["map_s"] = time.perf_counter() - t0
                    print(f"  {method} {condition}: mapped and scored in {values['map_s']:.1f} s", flush=True)
                    rows.setdefault((scene_name, method, condition), {})[(w, h)] = values

    finest = max(resolutions, key=lambda r: r[0] * r[1])
    for w, h in resolutions:
        print(f"\n== {w}x{h} per camera ==")
        print(f"{'scene':<14} {'method':<18} {'cond':<6} " + " ".join(f"{m:>11}" for m in METRICS) + f" {'max |d|':>8}")
        for (scene_name, method, condition), by_res in rows.items():
            v, ref = by_res[(w, h)], by_res[finest]
            diffs = [abs(v[m] - ref[m]) for m in METRICS if m != "components" and not math.isnan(v[m] - ref[m])]
            worst = max(diffs) if diffs else math.nan
            print(f"{scene_name:<14} {method:<18} {condition:<6} " + " ".join(f"{v[m]:>11.3f}" for m in METRICS)
                  + f" {worst:>8.3f}")
    print(f"\nmax |d|: the largest absolute difference of coverage, consistency, P_obstacle, success or SPL "
          f"from {finest[0]}x{finest[1]}. Episodes in {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
