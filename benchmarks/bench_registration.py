"""Scan registration on real laser logs: localgrid's matcher against small_gicp's ICP variants.

    pip install small_gicp
    python benchmarks/bench_registration.py aces-corrected.log.gz fhw-corrected.log.gz   # CARMEN logs
    python benchmarks/bench_registration.py LOG --pairs 100 --json registration.json

Each case aligns one scan (the source) to a small map of five scans around another (the target:
scans j-2 .. j+2 put into scan j's frame with the log's corrected poses), from the true relative
pose disturbed by a seeded error of three sizes: tracking-sized (5 cm, 0.02 rad), one scan of a
drifting robot (0.3 m, 0.1 rad) and a loop closure's guess (1 m, 0.3 rad). Two kinds of pairs:
consecutive scans (what tracking matches) and revisits (scans more than 30 s apart whose true poses
lie within 1.5 m and 60 degrees: what loop closure matches). A result counts as right within
0.1 m and 0.02 rad of the corrected relative pose. localgrid's matchers work on the target's
distance field (5 cm cells, 20 m square): `gn` is its Gauss-Newton refinement alone (the tracker's
first step), `search+gn` the correlative search over a window three error sizes wide followed by
Gauss-Newton from the best peaks, the lowest truncated cost winning (the tracker's and loop
closure's pipeline). small_gicp gets the same points, each scan extruded to three layers 0.2 m
apart so that walls are planes (its 3-D covariances and normals need a surface), and its result
is read back as a planar pose. Timing is CPU time per alignment on one thread, the distance
field's or small_gicp's preprocessing of the target included.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

ERRORS = {"small": (0.05, 0.02), "medium": (0.3, 0.1), "large": (1.0, 0.3)}
RIGHT_XY, RIGHT_YAW = 0.1, 0.02
RES, HALF_SIZE, RANGE = 0.05, 10.0, 10.0


def wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def relative(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pose b in a's frame."""
    c, s = math.cos(a[2]), math.sin(a[2])
    dx, dy = b[0] - a[0], b[1] - a[1]
    return np.array([c * dx + s * dy, -s * dx + c * dy, wrap(b[2] - a[2])])


def transform(pose: np.ndarray, pts: np.ndarray) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.c_[pose[0] + c * pts[:, 0] - s * pts[:, 1], pose[1] + s * pts[:, 0] + c * pts[:, 1]]


def scan_points(log, i: int) -> np.ndarray:
    r = log.ranges[i].astype(np.float64)
    a = np.linspace(-log.fov() / 2, log.fov() / 2, log.beams)
    ok = (r > 0.05) & (r < min(log.max_range() * 0.999, RANGE))
    return np.c_[r[ok] * np.cos(a[ok]), r[ok] * np.sin(a[ok])]


def target_points(log, j: int) -> np.ndarray:
    poses = log.laser_poses
    parts = [transform(relative(poses[j], poses[k]), scan_points(log, k))
             for k in range(max(j - 2, 0), min(j + 3, len(log)))]
    pts = np.concatenate(parts)
    return pts[np.all(np.abs(pts) < HALF_SIZE - RES, axis=1)]


def pairs_of(log, n: int, rng) -> dict:
    poses = log.laser_poses
    idx = np.arange(2, len(log) - 3)
    consecutive = [(int(i) + 1, int(i)) for i in rng.choice(idx, min(n, len(idx)), replace=False)]
    d = np.linalg.norm(poses[:, None, :2] - poses[None, :, :2], axis=2)
    dt = np.abs(log.timestamps[:, None] - log.timestamps[None, :])
    dyaw = np.abs(wrap(poses[:, None, 2] - poses[None, :, 2]))
    ok = (d < 1.5) & (dt > 30.0) & (dyaw < math.radians(60))
    ok[:2], ok[:, :2], ok[-3:], ok[:, -3:] = False, False, False, False
    cand = np.argwhere(np.triu(ok))
    pick = rng.choice(len(cand), min(n, len(cand)), replace=False) if len(cand) else []
    revisits = [(int(cand[k][1]), int(cand[k][0])) for k in pick]
    return {"consecutive": consecutive, "revisit": revisits}


def ours(src: np.ndarray, tgt: np.ndarray, init: np.ndarray, err: tuple, search: bool) -> np.ndarray:
    from topoeval.mappers.localgrid.matching import distance_field, fit_cost, refine
    from topoeval.mappers.localgrid.matching import search as corr_search

    n = int(round(2 * HALF_SIZE / RES))
    occ = np.zeros((n, n), np.float32)
    c = np.floor(tgt / RES + n / 2).astype(int)
    occ[c[:, 1], c[:, 0]] = 1.0
    field = distance_field(occ, 0.5, RES, 1.0)
    none = np.zeros(3)
    if not search:
        return refine(field, src, init, RES, 0.3, 12, none)[0]
    peaks = corr_search(field, src, init, res=RES, xy_window=3 * err[0], yaw_window=3 * err[1],
                        xy_step=max(RES, err[0] / 4), yaw_step=max(0.005, err[1] / 8), sigma=0.1, peaks=3,
                        separation=0.3, yaw_separation=0.1)
    fits = [refine(field, src, start, RES, 0.3, 12, none)[0] for start in [init] + [p for p, _ in peaks]]
    costs = [fit_cost(field, src, f, RES, 0.3) for f in fits]
    return fits[int(np.argmin(costs))]


def extrude(pts: np.ndarray) -> np.ndarray:
    return np.concatenate([np.c_[pts, np.full(len(pts), z)] for z in (-0.2, 0.0, 0.2)])


def gicp(src: np.ndarray, tgt: np.ndarray, init: np.ndarray, kind: str) -> np.ndarray:
    import small_gicp

    t = np.eye(4)
    c, s = math.cos(init[2]), math.sin(init[2])
    t[:2, :2] = [[c, -s], [s, c]]
    t[:2, 3] = init[:2]
    r = small_gicp.align(extrude(tgt), extrude(src), t, registration_type=kind, downsampling_resolution=RES,
                         max_correspondence_distance=1.0, num_threads=1, max_iterations=30)
    m = r.T_target_source
    return np.array([m[0, 3], m[1, 3], math.atan2(m[1, 0], m[0, 0])])


METHODS = {
    "gn": lambda s, t, i, e: ours(s, t, i, e, False),
    "search+gn": lambda s, t, i, e: ours(s, t, i, e, True),
    "ICP": lambda s, t, i, e: gicp(s, t, i, "ICP"),
    "PLANE_ICP": lambda s, t, i, e: gicp(s, t, i, "PLANE_ICP"),
    "GICP": lambda s, t, i, e: gicp(s, t, i, "GICP"),
}


def run_log(path: Path, n_pairs: int, seed: int) -> list[dict]:
    from topoeval.recorded import read_carmen

    log = read_carmen(path)
    rng = np.random.default_rng(seed)
    rows = []
    for f in METHODS.values():  # load the compiled kernels before timing
        f(scan_points(log, 3), target_points(log, 3), np.zeros(3), ERRORS["small"])
    for kind, pairs in pairs_of(log, n_pairs, rng).items():
        for size, err in ERRORS.items():
            noise = rng.normal(size=(len(pairs), 3)) * [err[0] / math.sqrt(2), err[0] / math.sqrt(2), err[1]]
            stats = {m: {"right": 0, "xy": [], "yaw": [], "cpu": 0.0} for m in METHODS}
            for (i, j), e in zip(pairs, noise):
                truth = relative(log.laser_poses[j], log.laser_poses[i])
                src, tgt = scan_points(log, i), target_points(log, j)
                if len(src) < 10 or len(tgt) < 10:
                    continue
                init = truth + e
                for m, f in METHODS.items():
                    t0 = time.process_time()
                    got = f(src, tgt, init, err)
                    stats[m]["cpu"] += time.process_time() - t0
                    dxy, dyaw = float(np.hypot(*(got[:2] - truth[:2]))), abs(float(wrap(got[2] - truth[2])))
                    stats[m]["xy"].append(dxy)
                    stats[m]["yaw"].append(dyaw)
                    stats[m]["right"] += dxy <= RIGHT_XY and dyaw <= RIGHT_YAW
            for m, st in stats.items():
                k = len(st["xy"])
                if k == 0:
                    continue
                rows.append({"log": path.name.split(".")[0], "pairs": kind, "error": size, "method": m, "n": k,
                             "right": st["right"] / k, "median_xy": float(np.median(st["xy"])),
                             "median_yaw": float(np.median(st["yaw"])), "ms": 1000 * st["cpu"] / k})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("logs", nargs="+", type=Path)
    ap.add_argument("--pairs", type=int, default=60, help="pairs of each kind per log (default 60)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", type=Path, help="write every row here")
    args = ap.parse_args()
    rows = []
    for path in args.logs:
        got = run_log(path, args.pairs, args.seed)
        rows += got
        for r in got:
            print(f"{r['log']:14s} {r['pairs']:11s} {r['error']:6s} {r['method']:10s} n={r['n']:3d} "
                  f"right {r['right']:.2f}  median {100 * r['median_xy']:.1f} cm {1000 * r['median_yaw']:.1f} mrad  "
                  f"{r['ms']:.1f} ms", flush=True)
    print("\nover every log (mean of the logs' shares right; CPU ms per alignment):")
    for kind in ("consecutive", "revisit"):
        for size in ERRORS:
            cells = []
            for m in METHODS:
                sel = [r for r in rows if r["pairs"] == kind and r["error"] == size and r["method"] == m]
                if sel:
                    cells.append(f"{m} {np.mean([r['right'] for r in sel]):.2f} ({np.mean([r['ms'] for r in sel]):.1f})")
            print(f"  {kind:11s} {size:6s} " + "  ".join(cells))
    if args.json:
        tmp = args.json.with_suffix(".tmp")
        tmp.write_text(json.dumps(rows, indent=1))
        tmp.replace(args.json)


if __name__ == "__main__":
    main()
