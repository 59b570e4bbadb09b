"""Sensor-resolution study: the mappers' metrics at several panoramic depth-camera resolutions.

For each scene, one episode per resolution (the same route, noise and seed; only the four cameras'
pixel count changes), every mapper under each condition (ground-truth poses, the paper's odometry),
scored against the scene's ground truth, which is built once per scene. Prints a table per
resolution and, per mapper and condition, the largest absolute difference of any metric from the
finest resolution.

With --phases N each resolution is also simulated N times with the whole rig yawed by k/N of a
pixel's angle (hfov / width), k = 0..N-1: the same scene, route and resolution, sampled at another
sub-pixel phase. What that changes in a metric carries no information about resolution, so the
largest difference between phases (printed per mapper, condition and resolution) is the noise floor
of a one-route comparison. --json writes every value for later analysis.

    python benchmarks/sensor_study.py --scene v2-house-01 --max-length 30
    python benchmarks/sensor_study.py --scene v2-house-01 --scene v2-house-02 --resolution 64x36 --resolution 640x360
    python benchmarks/sensor_study.py --scene v2-house-02 --resolution 64x36 --phases 4 --json phases.json

The 640x360 rig casts 921,600 rays per frame (100 times the default 64x36): on a CPU expect a few
frames per second there, so keep --max-length short on a laptop.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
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


_YAWED: list[type] = []


def _rig(w: int, h: int, yaw_offset_deg: float):
    """The panoramic rig at w x h per camera, turned by yaw_offset_deg about the vertical axis."""
    from topoeval.sim.sensors import PanoramicDepth

    if not _YAWED:
        @dataclasses.dataclass(frozen=True)
        class YawedPanoramicDepth(PanoramicDepth):
            yaw_offset_deg: float = 0.0

            def rays(self):
                d, near, far = super().rays()
                a = math.radians(self.yaw_offset_deg)
                c, s = math.cos(a), math.sin(a)
                turned = d.copy()
                turned[:, 0] = c * d[:, 0] - s * d[:, 1]
                turned[:, 1] = s * d[:, 0] + c * d[:, 1]
                return turned, near, far

        _YAWED.append(YawedPanoramicDepth)
    return _YAWED[0](width=w, image_height=h, yaw_offset_deg=yaw_offset_deg)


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
    ap.add_argument("--phases", type=int, default=1,
                    help="sub-pixel yaw phases per resolution (default 1: the rig as it is)")
    ap.add_argument("--json", type=Path, help="write every value to this file")
    args = ap.parse_args(argv)
    if args.phases < 1:
        ap.error(f"--phases must be at least 1, got {args.phases}")

    from topoeval.bench.spec import default_methods
    from topoeval.config import load_config
    from topoeval.mappers import run_mapper
    from topoeval.metrics import evaluate
    from topoeval.metrics.ground_truth import build_ground_truth
    from topoeval.scenes import open_scene
    from topoeval.sim import get_sensor, open_episode, simulate

    scenes = args.scene or ["v2-house-01"]
    resolutions = args.resolution or [_resolution(r) for r in RESOLUTIONS]
    methods = args.method or list(default_methods())
    conditions = args.condition or ["gt", "paper"]
    cfg = load_config(None, []).replace(outside_vertices="allow")
    out = args.out or Path(tempfile.mkdtemp(prefix="sensor-study-"))
    hfov = get_sensor("panoramic").hfov_deg
    out.mkdir(parents=True, exist_ok=True)

    rows: dict[tuple[str, str, str], dict[tuple[int, int, int], dict[str, float]]] = {}
    for scene_name in scenes:
        scene = open_scene(scene_name)
        truth = None
        for w, h in resolutions:
            for k in range(args.phases):
                yaw = k * hfov / (w * args.phases)
                tag = f"{w}x{h}" + (f"-p{k}of{args.phases}" if args.phases > 1 else "")
                path = out / f"{scene_name}-{tag}-s{args.seed}.episode"
                t0, c0 = time.perf_counter(), time.process_time()
                sensor = _rig(w, h, yaw) if yaw else None
                simulate(scene, out=path, sensor=sensor or "panoramic",
                         sensor_options=None if sensor else {"width": w, "image_height": h},
                         seed=args.seed, max_length_m=args.max_length)
                episode = open_episode(path)
                sim_s, sim_cpu = time.perf_counter() - t0, time.process_time() - c0
                print(f"{scene_name} {tag} (yaw {yaw:.4f} deg): {len(episode)} frames simulated in {sim_s:.1f} s "
                      f"({sim_cpu:.1f} s CPU, {len(episode) / sim_s:.1f} fps)", flush=True)
                if truth is None:  # the same map and route at every resolution
                    truth = build_ground_truth(episode.gt_map, cfg, episode.gt_trajectory())
                for method in methods:
                    for condition in conditions:
                        t0, c0 = time.perf_counter(), time.process_time()
                        graph = run_mapper(episode, method, poses="gt" if condition == "gt" else "odom")
                        est = episode.gt_trajectory() if condition == "gt" else episode.odom_trajectory()
                        result = evaluate(graph, episode.gt_map, episode.gt_trajectory(), est, cfg,
                                          ground_truth=truth)
                        values = {m: _value(result.values, m) for m in METRICS}
                        values["map_s"] = time.perf_counter() - t0
                        values["map_cpu_s"] = time.process_time() - c0
                        values["sim_cpu_s"] = sim_cpu
                        print(f"  {method} {condition}: mapped and scored in {values['map_s']:.1f} s "
                              f"({values['map_cpu_s']:.1f} s CPU)", flush=True)
                        rows.setdefault((scene_name, method, condition), {})[(w, h, k)] = values

    finest = max(resolutions, key=lambda r: r[0] * r[1])
    scored = [m for m in METRICS if m != "components"]
    for w, h in resolutions:
        print(f"\n== {w}x{h} per camera ==")
        print(f"{'scene':<14} {'method':<18} {'cond':<6} " + " ".join(f"{m:>11}" for m in METRICS) + f" {'max |d|':>8}")
        for (scene_name, method, condition), by_res in rows.items():
            v, ref = by_res[(w, h, 0)], by_res[(*finest, 0)]
            print(f"{scene_name:<14} {method:<18} {condition:<6} " + " ".join(f"{v[m]:>11.3f}" for m in METRICS)
                  + f" {_worst(v, ref, scored):>8.3f}")
    print(f"\nmax |d|: the largest absolute difference of coverage, consistency, P_obstacle, success or SPL "
          f"from {finest[0]}x{finest[1]}" + (" (phase 0)" if args.phases > 1 else "") + f". Episodes in {out}")

    if args.phases > 1:
        print(f"\n== noise floor: the largest difference between {args.phases} yaw phases ==")
        print(f"{'scene':<14} {'method':<18} {'cond':<6} " + " ".join(f"{w}x{h}".rjust(9) for w, h in resolutions))
        for (scene_name, method, condition), by_res in rows.items():
            cells = [_spread([by_res[(w, h, k)] for k in range(args.phases)], scored) for w, h in resolutions]
            print(f"{scene_name:<14} {method:<18} {condition:<6} " + " ".join(f"{c:>9.3f}" for c in cells))
        print("the largest (max - min) over the phases of coverage, consistency, P_obstacle, success or SPL")

    if args.json:
        from topoeval._io import atomic_write_text

        records = [{"scene": sc, "method": me, "condition": co, "width": w, "height": h, "phase": k,
                    "phases": args.phases, **v}
                   for (sc, me, co), by_res in rows.items() for (w, h, k), v in by_res.items()]
        atomic_write_text(args.json, json.dumps(records, indent=1, allow_nan=True) + "\n")
    return 0


def _worst(v: dict, ref: dict, names: list[str]) -> float:
    diffs = [abs(v[m] - ref[m]) for m in names if not math.isnan(v[m] - ref[m])]
    return max(diffs) if diffs else math.nan


def _spread(runs: list[dict], names: list[str]) -> float:
    spans = []
    for m in names:
        vals = [r[m] for r in runs if not math.isnan(r[m])]
        if vals:
            spans.append(max(vals) - min(vals))
    return max(spans) if spans else math.nan


if __name__ == "__main__":
    raise SystemExit(main())
