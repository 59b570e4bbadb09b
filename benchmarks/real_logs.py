"""A mapper on real CARMEN logs: one row per log and condition (the paper's odometry noise with
seeds 0, 1, 2, and the log's exact poses), with the graph metrics that matter for navigation.

    python benchmarks/real_logs.py ../shared/data/carmen/*.log.gz
    python benchmarks/real_logs.py aces-corrected.log.gz --seeds 0 --work episodes/ -P loop_global=0
    python benchmarks/real_logs.py LOG --method skeleton --json results.json

Episodes are made with `topoeval.recorded.carmen_episode` (noise `paper`, the given seed) and kept
in `--work` (a temporary folder by default) so that reruns skip that step. The exact-poses row
runs the mapper on the ground-truth poses of the seed-0 episode (`poses="gt"`).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

COLUMNS = ("components", "consistency", "p_obstacle", "success", "spl", "success_strict", "spl_strict")


def log_episode(log: Path, work: Path, seed: int, noise: str = "paper") -> Path:
    """The episode of a CARMEN log with `noise` (seeded) added to its odometry, made once in `work`."""
    from topoeval.recorded import carmen_episode

    name = log.name.split(".")[0]
    out = work / f"{name}-{noise}-{seed}.episode"
    if not out.exists():
        carmen_episode(log, out, noise=noise, seed=seed)
    return out


def run_case(episode: Path, method: str, poses: str, params: dict, nav_pairs: int) -> dict:
    from topoeval.config import EvalConfig
    from topoeval.mappers import run_mapper
    from topoeval.metrics import evaluate
    from topoeval.sim import open_episode

    ep = open_episode(episode)
    t0 = time.perf_counter()
    graph = run_mapper(ep, method, poses=poses, params=params)
    t_map = time.perf_counter() - t0
    est = ep.odom_trajectory() if poses == "odom" else ep.gt_trajectory()
    res = evaluate(graph, ep.gt_map, ep.gt_trajectory(), est, EvalConfig(nav_pairs=nav_pairs))
    row = {k: float(res.values[k]) for k in COLUMNS}
    # without the pairs that one anchor's frame makes consistent by construction (docs/metrics.md)
    row["consistency_across"] = float(res.diagnostics["consistency"].get("across_anchors", {}).get("consistency", row["consistency"]))
    row["vertices"] = graph.num_vertices
    stats = graph.meta.get("stats", {})
    row["loops"] = stats.get("loops", 0)
    row["fps"] = len(ep) / t_map if t_map > 0 else float("nan")
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("logs", nargs="+", type=Path)
    ap.add_argument("--method", default="localgrid")
    ap.add_argument("--seeds", default="0,1,2", help="noise seeds, comma-separated")
    ap.add_argument("--no-exact", action="store_true", help="skip the exact-poses row")
    ap.add_argument("--only-exact", action="store_true", help="only the exact-poses row")
    ap.add_argument("--work", type=Path, default=None, help="keep the episodes here")
    ap.add_argument("--nav-pairs", type=int, default=500)
    ap.add_argument("-P", dest="params", action="append", default=[], help="mapper parameter NAME=VALUE")
    ap.add_argument("--json", type=Path, default=None, help="also write the rows here")
    args = ap.parse_args()
    params = {}
    for kv in args.params:
        k, _, v = kv.partition("=")
        params[k] = json.loads(v) if v[:1] in "-0123456789[{tf" else v
    seeds = [int(s) for s in args.seeds.split(",") if s != ""]

    import tempfile

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = args.work or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        print("| log | condition | " + " | ".join(COLUMNS) + " | consistency_across | vertices | loops | frames/s |")
        print("|---|---|" + "---:|" * (len(COLUMNS) + 4))
        for log in args.logs:
            cases = [] if args.only_exact else [(f"paper:{s}", s, "odom") for s in seeds]
            if not args.no_exact:
                cases.append(("exact", 0, "gt"))
            for cond, seed, poses in cases:
                row = run_case(log_episode(log, work, seed), args.method, poses, params, args.nav_pairs)
                row.update(log=log.name.split(".")[0], condition=cond)
                rows.append(row)
                cells = [f"{row['components']:.0f}"] + [f"{row[k]:.3f}" for k in COLUMNS[1:]]
                print(f"| {row['log']} | {cond} | " + " | ".join(cells)
                      + f" | {row['consistency_across']:.3f} | {row['vertices']} | {row['loops']} | {row['fps']:.0f} |",
                      flush=True)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
