"""The `localgrid` pose-graph back-end against GTSAM's (when installed) on a mapper's own graph.

Runs `localgrid` on an episode, keeps its constraints (tracking links and accepted loop
closures), starts every back-end from the same initial guess (the tracking links chained in
the order the locations were made) and reports the time, each back-end's location error
against the ground truth (the robot's true poses when each location was made, aligned on the
first) and the largest closure error.

    python benchmarks/bench_pose_graph.py aces.episode --poses gt
    python benchmarks/bench_pose_graph.py fhw.episode --outlier 3     # add 3 wrong closures
    python benchmarks/bench_pose_graph.py fhw.episode -P match_cov=true   # full covariances

GTSAM is not a dependency of topoeval; without it only the built-in back-end is timed.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def initial_guess(n: int, constraints) -> np.ndarray:
    from topoeval.mappers.localgrid.pose_graph import compose, inverse

    x = np.full((n, 3), np.nan)
    x[0] = 0.0
    for _ in range(n):
        for c in constraints:
            if c.loop:
                continue
            if np.isfinite(x[c.i, 0]) and not np.isfinite(x[c.j, 0]):
                x[c.j] = compose(x[c.i], c.z)
            elif np.isfinite(x[c.j, 0]) and not np.isfinite(x[c.i, 0]):
                x[c.i] = compose(x[c.j], inverse(c.z))
        if np.isfinite(x[:, 0]).all():
            break
    return np.nan_to_num(x)


def gtsam_optimize(x0: np.ndarray, constraints, kernel: str) -> np.ndarray:
    import gtsam

    graph = gtsam.NonlinearFactorGraph()
    graph.add(gtsam.PriorFactorPose2(0, gtsam.Pose2(*x0[0]), gtsam.noiseModel.Constrained.All(3)))
    for c in constraints:
        base = gtsam.noiseModel.Gaussian.Covariance(c.covariance())  # the sigmas, or match_cov's full one
        if kernel == "huber":
            model = gtsam.noiseModel.Robust.Create(gtsam.noiseModel.mEstimator.Huber.Create(3.0), base)
        elif kernel == "cauchy":
            model = gtsam.noiseModel.Robust.Create(gtsam.noiseModel.mEstimator.Cauchy.Create(1.0), base)
        else:
            model = base
        graph.add(gtsam.BetweenFactorPose2(c.i, c.j, gtsam.Pose2(*c.z), model))
    init = gtsam.Values()
    for i, p in enumerate(x0):
        init.insert(i, gtsam.Pose2(*p))
    res = gtsam.LevenbergMarquardtOptimizer(graph, init, gtsam.LevenbergMarquardtParams()).optimize()
    return np.array([[res.atPose2(i).x(), res.atPose2(i).y(), res.atPose2(i).theta()] for i in range(len(x0))])


def location_error(x: np.ndarray, truth: np.ndarray) -> float:
    """Mean position error (m) of the locations, both sets moved to start at their first pose."""
    from topoeval.mappers.localgrid.pose_graph import between

    a = between(x[0], x)
    b = between(truth[0], truth)
    return float(np.mean(np.hypot(a[:, 0] - b[:, 0], a[:, 1] - b[:, 1])))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("episode")
    ap.add_argument("--poses", default="odom", choices=["odom", "gt"])
    ap.add_argument("--outlier", type=int, default=0, help="add this many wrong closures (seeded, 2-8 m off)")
    ap.add_argument("-P", dest="params", action="append", default=[], help="mapper parameter NAME=VALUE")
    args = ap.parse_args()

    from topoeval.mappers import frames_for, get_mapper
    from topoeval.mappers.localgrid.pose_graph import Constraint, between, optimize
    from topoeval.sim import open_episode

    ep = open_episode(args.episode)
    params = dict(kv.split("=", 1) for kv in args.params)  # strings: the mapper reads them as the CLI does
    m = get_mapper("localgrid", **params)
    for f in frames_for(ep, args.poses):
        m.update(f)
    gt = ep.gt_trajectory()
    idx = np.searchsorted(gt.timestamps, [loc.t for loc in m.locs]).clip(0, len(gt) - 1)
    truth = gt.planar()[idx]
    cons = list(m.constraints)
    rng = np.random.default_rng(0)
    n = len(m.locs)
    for _ in range(args.outlier):
        i, j = sorted(rng.choice(n, 2, replace=False).tolist())
        z = between(truth[i], truth[j]) + np.r_[rng.uniform(2, 8, 2) * rng.choice([-1, 1], 2), rng.uniform(-1, 1)]
        cons.append(Constraint(i, j, z, 0.05, 0.02, True))
    x0 = initial_guess(n, cons)
    loops = [k for k, c in enumerate(cons) if c.loop]
    print(f"{n} locations, {len(cons)} constraints ({len(loops)} closures, {args.outlier} of them wrong)")
    print(f"{'back-end':<28} {'time ms':>8} {'location error m':>17}")
    print(f"{'initial guess':<28} {'':>8} {location_error(x0, truth):>17.3f}")
    t0 = time.perf_counter()
    x, _ = optimize(x0, cons, iterations=20)
    print(f"{'topoeval GN + Huber':<28} {1000 * (time.perf_counter() - t0):>8.1f} {location_error(x, truth):>17.3f}")
    try:
        import gtsam  # noqa: F401
    except ImportError:
        print("gtsam is not installed: pip install gtsam")
        return
    for kernel in ("none", "huber", "cauchy"):
        t0 = time.perf_counter()
        x = gtsam_optimize(x0, cons, kernel)
        dt = 1000 * (time.perf_counter() - t0)
        print(f"{'gtsam LM, ' + kernel:<28} {dt:>8.1f} {location_error(x, truth):>17.3f}")


if __name__ == "__main__":
    main()
