"""Time coverage, and every other per-graph stage of the evaluation, on big real and SLAM-like maps.

Coverage is timed both ways in the same process, alternating, on the same viewpoints: as
`coverage_mask` computes it (on these maps with the visibility sweep, `_kernels.coverage_sweep`;
the line says which it chose) and with the per-cell form the sweep replaced here
(`_kernels.coverage_blocks`: each 16 x 16 tile tests its candidate viewpoints, nearest first,
with a segment test per cell). The two masks must be the same, cell for cell.

Then the whole evaluation with a prebuilt ground truth (`build_ground_truth`, timed apart), stage
by stage: CPU (time.process_time, all threads) beside wall time.

Cases: the SLAM-like 2000x2000 floor of bench_metrics.py (5,000 vertices, 10,000 edges) and, when
../shared/data is present, the Willow Garage map (greys not free) and the ACES3 map rebuilt from
the log's scans at 0.05 m (620 vertices, 1,200 edges); 1000 pairs, `coverage_radius` 5 m.

    python benchmarks/bench_coverage.py                 # every case
    python benchmarks/bench_coverage.py --only Willow   # the cases whose name holds this
    python benchmarks/bench_coverage.py --coverage-only # only the two coverage kernels
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from bench_metrics import aces_map, available, random_graph, slam_like, willow_map
from topoeval.config import EvalConfig
from topoeval.metrics import (build_ground_truth, connectivity_family, consistency_family, coverage_family,
                              evaluate, navigation_family, safety_family)
from topoeval import metrics
from topoeval.metrics import _kernels as k
from topoeval.metrics.connectivity import coverage_mask, sweep_chunks, sweep_is_cheaper


def timed(f, *args, **kwargs):
    t0, c0 = time.perf_counter(), time.process_time()
    out = f(*args, **kwargs)
    return out, time.perf_counter() - t0, time.process_time() - c0


def tiled_coverage(world, viewpoints, region, radius_m):
    """The per-cell form: 16 x 16 tiles, each testing its candidate viewpoints nearest first."""
    pts = world.to_cells(viewpoints)
    h, w = region.shape
    radius = min(radius_m / world.map.resolution, float(np.hypot(h, w)) + 2.0)
    ptr, idx = k.tile_candidates(pts, h, w, 16, radius + 16 * 0.7072)
    return k.coverage_blocks(world.raw_blocked, world.raw_clear, np.ascontiguousarray(region), pts, radius, 16,
                             ptr, idx)


def best(runs):
    return f"{min(r[0] for r in runs):.3f} s wall / {min(r[1] for r in runs):.3f} s CPU"


def run(name, m, n_vertices, n_edges, repeats, coverage_only):
    graph = random_graph(m, n_vertices, n_edges)
    cfg = EvalConfig(nav_pairs=1000, run_height_sweep="never")
    print(f"\n== {name}: {m.width}x{m.height} cells at {m.resolution} m, {graph.num_vertices} vertices, "
          f"{graph.num_edges} edges")
    truth, tw, tc = timed(build_ground_truth, m, cfg)
    print(f"  ground truth (built once, not counted below): {tw:.2f} s wall / {tc:.2f} s CPU")
    world, region = truth.world, truth.region_mask
    gt_xy = np.column_stack([graph.positions[:, :2], np.zeros(graph.num_vertices)])
    fam = connectivity_family(graph, cfg)
    main = gt_xy[fam[2]["component"] == 0, :2]
    new = coverage_mask(world, main, region, cfg.coverage_radius)  # compile / load outside the timing
    old = tiled_coverage(world, main, region, cfg.coverage_radius)
    same = np.array_equal(new, old)
    pts = world.to_cells(main)
    chosen = "sweep" if sweep_is_cheaper(world, np.ascontiguousarray(region), pts,
                                         cfg.coverage_radius / m.resolution, sweep_chunks(pts, 1, region.size)[0]) else "tiles"
    runs = {"sweep": [], "tiles": []}
    for _ in range(repeats):  # alternating
        _, w, c = timed(coverage_mask, world, main, region, cfg.coverage_radius)
        runs["sweep"].append((w, c))
        _, w, c = timed(tiled_coverage, world, main, region, cfg.coverage_radius)
        runs["tiles"].append((w, c))
    print(f"  coverage of {int(region.sum()):,} cells from {len(main):,} viewpoints, best of {repeats}: "
          f"per-cell tiles {best(runs['tiles'])}, coverage_mask ({chosen}) {best(runs['sweep'])}; "
          f"{'the same mask' if same else 'MASKS DIFFER'} ({int(new.sum()):,} cells covered)")
    if coverage_only:
        return
    evaluate(graph, m, config=cfg, ground_truth=truth)
    whole = {"sweep": [], "tiles": []}
    values = {}
    for _ in range(repeats):  # alternating: the evaluation as it is, and with the per-cell coverage
        for form in ("sweep", "tiles"):
            metrics.coverage_mask = coverage_mask if form == "sweep" else tiled_coverage
            try:
                r, w, c = timed(evaluate, graph, m, config=cfg, ground_truth=truth)
            finally:
                metrics.coverage_mask = coverage_mask
            whole[form].append((w, c))
            values[form] = r.values
    print(f"  whole evaluation with the ground truth given, best of {repeats}: with the per-cell coverage "
          f"{best(whole['tiles'])}, with the sweep {best(whole['sweep'])}; "
          f"{'every value the same' if values['sweep'] == values['tiles'] else 'VALUES DIFFER'}")
    stages = {}
    for _ in range(repeats):
        fam, w, c = timed(connectivity_family, graph, cfg)
        stages.setdefault("components", []).append((w, c))
        main = gt_xy[fam[2]["component"] == 0, :2]
        _, w, c = timed(lambda: truth.region_mask)
        stages.setdefault("scored region mask", []).append((w, c))
        _, w, c = timed(coverage_family, world, main, region, cfg, truth.summary["scored"])
        stages.setdefault("coverage", []).append((w, c))
        _, w, c = timed(consistency_family, graph, gt_xy, gt_xy, cfg)
        stages.setdefault("consistency", []).append((w, c))
        safety, w, c = timed(safety_family, graph, world, gt_xy)
        stages.setdefault("p_obstacle (edges crossing)", []).append((w, c))
        _, w, c = timed(navigation_family, graph, world, gt_xy, safety[2]["edge_blocked"], truth.pairs, cfg)
        stages.setdefault("navigation (paths, legs)", []).append((w, c))
    for stage, r in stages.items():
        print(f"    {stage:<28} {best(r)}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="", help="only the cases whose name contains this")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--coverage-only", action="store_true", help="only the two coverage kernels")
    args = ap.parse_args()
    import numba

    print(f"numba threads: {numba.get_num_threads()}")
    cases = {"SLAM-like floor": (lambda: slam_like(2000, 2000, 0.05, seed=0), 5000, 10000),  # make, vertices, edges
             "Willow Garage (gmapping, greys not free)": (willow_map, 620, 1200),
             "ACES3 from scans, 0.05 m": (lambda: aces_map(0.05), 620, 1200)}
    for name, m in available(((name, c[0]) for name, c in cases.items()), args.only):
        run(name, m, *cases[name][1:], args.repeats, args.coverage_only)


if __name__ == "__main__":
    main()
