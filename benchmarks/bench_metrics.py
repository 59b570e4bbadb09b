"""Time every metric on synthetic floors and real SLAM maps, against the original approach.

The baseline is what the original evaluation notebooks did, in pure Python, in two parts timed
separately in the same run as each case, on a subset of pairs and extrapolated to all of them:

* "A* only": an 8-connected A* per start-goal pair (returning its cell path) and Bresenham line
  checks per graph edge;
* "A* + smoothing": the same, then the path's line-of-sight smoothing as the authors' evaluator
  does it: from the current path cell, jump to the farthest later path cell in sight (a Bresenham
  check of the cells between, tried from the path's end backwards), summing the straight jumps.

Both ratios are printed; the second is the faithful port of the authors' evaluator.

Cases: a clean 600x300 floor, a clean 2000x2000 floor, a generated SLAM-like 2000x2000 map (jagged
walls, speckle, grey fringes), and, when ../shared/data is present, the Willow Garage gmapping map
(greys as not free) and a map rebuilt from the ACES3 log's scans (`topoeval episode from-carmen`,
then the episode's map).

    python benchmarks/bench_metrics.py            # every case
    python benchmarks/bench_metrics.py --small    # the 600x300 map only
    python benchmarks/bench_metrics.py --real     # the real maps only
    python benchmarks/bench_metrics.py --slam     # the SLAM-like 2000x2000 map only
    python benchmarks/bench_metrics.py --slam --size 1000   # the SLAM-like map at 1000x1000
    python benchmarks/bench_metrics.py --real --stages   # and the ground truth's stages of each
    python benchmarks/bench_metrics.py --real --threads 1,2   # the evaluation on 1 and on 2 threads
    python benchmarks/bench_metrics.py --paths both    # only the ground-truth lengths, on the SLAM-like
                                                       # and real maps: visibility graph and Polyanya
"""

from __future__ import annotations

import argparse
import heapq
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from topoeval.config import EvalConfig
from topoeval.graph import TopoGraph
from topoeval.maps import OCCUPIED, OccupancyMap
from topoeval.metrics import evaluate

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"


def office_floor(width: int, height: int, resolution: float, seed: int = 0) -> OccupancyMap:
    """Rooms of 4-8 m along corridors, 0.15 m walls, 0.9 m doors, furniture boxes."""
    rng = np.random.default_rng(seed)
    g = np.zeros((height, width), np.uint8)
    wall = max(1, int(round(0.15 / resolution)))
    door = int(round(0.9 / resolution))
    g[:wall, :] = g[-wall:, :] = OCCUPIED
    g[:, :wall] = g[:, -wall:] = OCCUPIED
    corridor = int(round(2.0 / resolution))
    y = 0
    while y < height - 1:
        band = int(rng.integers(int(5 / resolution), int(9 / resolution)))
        y1 = min(height - 1, y + band)
        g[y1 - wall:y1, :] = OCCUPIED if y1 < height - corridor else g[y1 - wall:y1, :]
        x = 0
        while x < width - 1:
            room = int(rng.integers(int(4 / resolution), int(8 / resolution)))
            x1 = min(width - 1, x + room)
            g[y:y1, x1 - wall:x1] = OCCUPIED
            # a door in the room's lower wall and one in its side wall
            dx = int(rng.integers(x + wall + 1, max(x + wall + 2, x1 - door - 1)))
            g[max(0, y1 - wall):y1, dx:dx + door] = 0
            dy = int(rng.integers(y + wall + 1, max(y + wall + 2, y1 - door - 1)))
            g[dy:dy + door, max(0, x1 - wall):x1] = 0
            for _ in range(int(rng.integers(1, 4))):  # furniture
                fw, fh = rng.integers(int(0.6 / resolution), int(1.6 / resolution), 2)
                fx = int(rng.integers(x + wall + 2, max(x + wall + 3, x1 - fw - 2)))
                fy = int(rng.integers(y + wall + 2, max(y + wall + 3, y1 - fh - 2)))
                g[fy:fy + fh, fx:fx + fw] = OCCUPIED
            x = x1
        y = y1 + corridor
    g[:wall, :] = g[-wall:, :] = OCCUPIED
    g[:, :wall] = g[:, -wall:] = OCCUPIED
    return OccupancyMap(g, resolution)


def slam_like(width: int, height: int, resolution: float, seed: int = 0) -> OccupancyMap:
    """An office floor as a 2D-laser SLAM would map it: walls pushed in and out by 0-2 cells at
    random along their length, 0.3% speckle in free space, and a fringe of grey (unknown) cells
    along half of the wall boundary."""
    from scipy import ndimage

    from topoeval.maps import UNKNOWN

    rng = np.random.default_rng(seed)
    g = office_floor(width, height, resolution, seed).grid.copy()
    wall = g == OCCUPIED
    grown = ndimage.binary_dilation(wall, iterations=2)
    noise = ndimage.uniform_filter(rng.random(g.shape), 3)
    g[grown & ~wall & (noise < 0.45)] = OCCUPIED  # jagged: walls grow by up to 2 cells here and there
    g[wall & ~ndimage.binary_erosion(wall) & (noise > 0.6)] = 0  # and shrink elsewhere
    g[(g == 0) & (rng.random(g.shape) < 0.003)] = OCCUPIED  # speckle
    fringe = ndimage.binary_dilation(g == OCCUPIED) & (g == 0) & (rng.random(g.shape) < 0.5)
    g[fringe] = UNKNOWN
    g[:2, :] = g[-2:, :] = OCCUPIED
    g[:, :2] = g[:, -2:] = OCCUPIED
    return OccupancyMap(g, resolution)


def willow_map() -> OccupancyMap | None:
    from topoeval.maps import load_map

    path = SHARED / "rosmap" / "willow-2010-02-18-0.10.yaml"
    return load_map(path, unknown_as="occupied") if path.exists() else None


def aces_map(resolution: float) -> OccupancyMap | None:
    """The ACES3 building rebuilt from the log's scans: an episode from the CARMEN log, then its map."""
    from topoeval.recorded.carmen import carmen_episode
    from topoeval.sim import open_episode

    log = SHARED / "carmen" / "aces-corrected.log.gz"
    if not log.exists():
        return None
    with tempfile.TemporaryDirectory() as tmp:
        ep = carmen_episode(path=log, out=Path(tmp) / "aces.episode", map_resolution=resolution)
        return open_episode(ep).gt_map


# the real maps of --real, each made on demand (None without ../shared/data)
REAL_MAPS = (("Willow Garage (gmapping, greys not free)", willow_map), ("ACES3 from scans, 0.1 m", lambda: aces_map(0.1)),
             ("ACES3 from scans, 0.05 m", lambda: aces_map(0.05)))


def available(maps, only: str = ""):
    """(name, map) of each (name, make) whose name contains `only` and whose data is present."""
    for name, make in maps:
        if only and only not in name:
            continue
        m = make()
        if m is None:
            print(f"\n== {name}: skipped (../shared/data is not present)")
            continue
        yield name, m


def random_graph(m: OccupancyMap, n_vertices: int, n_edges: int, seed: int = 0) -> TopoGraph:
    """Vertices at random free cells; each edge joins a vertex to one of its nearest neighbours."""
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(seed)
    free = np.argwhere(m.grid == 0)
    n_vertices = min(n_vertices, len(free))
    cells = free[rng.choice(len(free), n_vertices, replace=False)]
    xy = m.cell_centers(cells[:, 0], cells[:, 1]) + rng.uniform(-0.4, 0.4, (n_vertices, 2)) * m.resolution
    _, nn = cKDTree(xy).query(xy, k=6)
    edges = set()
    while len(edges) < n_edges:
        u = int(rng.integers(n_vertices))
        v = int(nn[u, rng.integers(1, 6)])
        edges.add((min(u, v), max(u, v)))
    pos = np.column_stack([xy, np.zeros(n_vertices)])
    return TopoGraph(tuple(range(n_vertices)), pos, np.full(n_vertices, np.nan), np.array(sorted(edges)),
                     np.full(len(edges), np.nan), frame="ground_truth")


# --- the pure-Python baseline -----------------------------------------------------------------
def bresenham_blocked(blocked: np.ndarray, a, b) -> bool:
    (x0, y0), (x1, y1) = (int(a[0]), int(a[1])), (int(b[0]), int(b[1]))
    dx, dy = abs(x1 - x0), -abs(y1 - y0)
    sx, sy = (1 if x0 < x1 else -1), (1 if y0 < y1 else -1)
    err = dx + dy
    while True:
        if blocked[y0][x0]:
            return True
        if x0 == x1 and y0 == y1:
            return False
        e2 = 2 * err
        if e2 >= dy:
            err += dy
            x0 += sx
        if e2 <= dx:
            err += dx
            y0 += sy


def astar8(blocked: list, s: tuple, g: tuple) -> list:
    """The 8-connected shortest cell path from s to g, as (row, col) cells ([] when none)."""
    h, w = len(blocked), len(blocked[0])
    dist = {s: 0.0}
    parent = {s: None}
    heap = [(math.dist(s, g), 0.0, s)]
    while heap:
        _, d, (r, c) = heapq.heappop(heap)
        if (r, c) == g:
            path, at = [], g
            while at is not None:
                path.append(at)
                at = parent[at]
            return path[::-1]
        if d > dist[(r, c)]:
            continue
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                if dr == dc == 0:
                    continue
                nr, nc = r + dr, c + dc
                if not (0 <= nr < h and 0 <= nc < w) or blocked[nr][nc]:
                    continue
                nd = d + (1.4142135623730951 if dr and dc else 1.0)
                if nd < dist.get((nr, nc), math.inf):
                    dist[(nr, nc)] = nd
                    parent[(nr, nc)] = (r, c)
                    heapq.heappush(heap, (nd + math.dist((nr, nc), g), nd, (nr, nc)))
    return []


def smooth_length(blocked: list, path: list) -> float:
    """Greedy line-of-sight smoothing of a cell path: from the current cell, jump to the farthest
    later cell in sight (Bresenham, tried from the end backwards); the jumps' summed length."""
    if not path:
        return math.inf
    total, i = 0.0, 0
    while i < len(path) - 1:
        j = len(path) - 1
        while j > i + 1 and bresenham_blocked(blocked, path[i][::-1], path[j][::-1]):
            j -= 1
        total += math.dist(path[i], path[j])
        i = j
    return total


def baseline_seconds(m: OccupancyMap, graph: TopoGraph, pairs, n_pairs: int,
                     budget_s: float) -> tuple[float, float, int]:
    """Extrapolated seconds of the baseline for all pairs and edges, A* only and A* + smoothing;
    and how many pairs were timed."""
    blocked = (m.grid != 0).tolist()
    blocked_np = m.grid != 0
    uv = m.world_to_cell_continuous(graph.positions[:, :2])
    t0 = time.perf_counter()
    sample_edges = graph.edges[: min(2000, graph.num_edges)]
    for u, v in sample_edges:
        bresenham_blocked(blocked_np, uv[u], uv[v])
    t_edges = (time.perf_counter() - t0) / len(sample_edges) * graph.num_edges
    starts = m.world_to_cell(pairs.starts)
    goals = m.world_to_cell(pairs.goals)
    t_astar = t_smooth = 0.0
    done = 0
    while done < n_pairs and (t_astar + t_smooth < budget_s or done == 0):
        t0 = time.perf_counter()
        path = astar8(blocked, tuple(starts[done]), tuple(goals[done]))
        t1 = time.perf_counter()
        smooth_length(blocked, path)
        t_astar += t1 - t0
        t_smooth += time.perf_counter() - t1
        done += 1
    a_only = t_edges + t_astar / done * n_pairs
    return a_only, a_only + t_smooth / done * n_pairs, done


def _timed(f, *args):
    t0, c0 = time.perf_counter(), time.process_time()
    out = f(*args)
    return out, time.perf_counter() - t0, time.process_time() - c0


def ground_truth_stages(m: OccupancyMap, pairs) -> None:
    """The ground-truth paths' stages, timed again on a fresh copy of the map: CPU beside wall."""
    from topoeval.metrics import _pair_search as ps
    from topoeval.metrics import _visibility as v
    from topoeval.metrics.world import LANDMARKS, GridWorld

    world = GridWorld(m)
    _ = world.blocked, world.clear  # the cells, outside the timing
    vg, tw, tc = _timed(v.VisibilityGraph, world.blocked, world.clear)
    lm, lw, lc = _timed(ps.landmarks, *vg.csr, LANDMARKS)
    _, sw, sc = _timed(vg.shortest_paths, lm, world.to_cells(pairs.starts), world.to_cells(pairs.goals))
    print(f"  stages: {len(vg.corners):,} corners, {len(vg.indices) // 2:,} edges; graph {tw:.3f} s wall / "
          f"{tc:.3f} s CPU, landmarks {lw:.3f} / {lc:.3f} s, {len(pairs.starts)} pair searches {sw:.3f} / {sc:.3f} s")


def compare_paths(name: str, m: OccupancyMap, n_pairs: int, which: str, landmarks: int = 16) -> None:
    """The ground-truth lengths of the evaluation's kind of pairs (centres of random cells of the
    largest free region), by the visibility graph and by Polyanya over the rectangle mesh (both
    meshes; the "runs" one with landmark bounds too), each on a fresh copy of the map: CPU beside
    wall, and the largest difference between their lengths."""
    from topoeval.metrics import _polyanya as pa
    from topoeval.metrics import _pair_search as ps
    from topoeval.metrics import _visibility as v
    from topoeval.metrics.world import LANDMARKS, GridWorld

    tiny = np.zeros((4, 4), np.uint8)  # compile / load the kernels outside the timing
    pa.Polyanya(tiny).lengths(np.array([[0.5, 0.5]]), np.array([[3.5, 3.5]]))
    GridWorld(OccupancyMap(tiny, 1.0)).shortest_path_lengths(np.array([[0.5, 0.5]]), np.array([[3.5, 3.5]]))
    world = GridWorld(m)
    labels = world.regions[0]
    cells = np.argwhere(labels == np.bincount(labels.ravel())[1:].argmax() + 1)
    pick = cells[np.random.default_rng(0).integers(0, len(cells), (n_pairs, 2))]
    starts, goals = pick[:, 0, ::-1] + 0.5, pick[:, 1, ::-1] + 0.5
    print(f"\n== {name}: {m.width}x{m.height} cells, ground-truth lengths of {n_pairs} pairs")
    got = {}
    if which in ("vg", "both"):
        w = GridWorld(m)
        b, c = w.blocked, w.clear
        vg, tw, tc = _timed(v.VisibilityGraph, b, c)
        lm, lw, lc = _timed(ps.landmarks, *vg.csr, LANDMARKS)
        got["vg"], sw, sc = _timed(vg.shortest_paths, lm, starts, goals)
        print(f"  visibility graph: {len(vg.corners):,} corners, {len(vg.indices) // 2:,} edges; graph {tw:.3f} s wall / "
              f"{tc:.3f} s CPU, landmarks {lw:.3f} / {lc:.3f} s, searches {sw:.3f} / {sc:.3f} s; "
              f"total {tw + lw + sw:.3f} s wall / {tc + lc + sc:.3f} s CPU")
    if which in ("polyanya", "both"):
        for method, k in [("runs", 0), ("grown", 0)] + ([("runs", landmarks)] if landmarks else []):
            b = GridWorld(m).blocked
            p, tw, tc = _timed(pa.Polyanya, b, method)
            key = method if not k else f"{method}, {k} landmarks"
            got[key], sw, sc = _timed(p.lengths, starts, goals, k)
            pops = p.counts[:, 1]
            print(f"  Polyanya, {key}: {p.mesh.n_polygons:,} rectangles, {p.mesh.n_vertices:,} vertices; "
                  f"mesh {tw:.3f} s wall / {tc:.3f} s CPU, searches {sw:.3f} / {sc:.3f} s ({sc / n_pairs * 1e3:.2f} ms "
                  f"CPU per pair; nodes expanded per search: mean {pops.mean():,.0f}, median {np.median(pops):,.0f}, "
                  f"max {pops.max():,}); total {tw + sw:.3f} s wall / {tc + sc:.3f} s CPU")
    if "vg" in got:
        a = got["vg"]
        for method in [k for k in got if k != "vg"]:
            if method in got:
                b = got[method]
                fin = np.isfinite(a) & np.isfinite(b)
                print(f"  {method}: max |difference| from the visibility graph's lengths "
                      f"{np.max(np.abs(a[fin] - b[fin]), initial=0.0):.3g} cells; infinite in one only: "
                      f"{int((np.isinf(a) != np.isinf(b)).sum())}")


def run(name: str, m: OccupancyMap, n_vertices: int, n_edges: int, n_pairs: int, budget_s: float,
        stages: bool = False, threads: tuple = ()) -> None:
    import numba

    graph = random_graph(m, n_vertices, n_edges)
    cfg = EvalConfig(nav_pairs=n_pairs, run_height_sweep="never")
    evaluate(graph, m, config=cfg.replace(nav_pairs=5))  # compile / load the kernels outside the timing
    print(f"\n== {name}: {m.width}x{m.height} cells at {m.resolution} m, {graph.num_vertices} vertices, "
          f"{graph.num_edges} edges, {n_pairs} pairs")
    default = numba.get_num_threads()
    rows = {}
    for t in threads or (default,):  # the thread counts alternate, run after run
        for _ in range(3):
            numba.set_num_threads(t)
            t0, c0 = time.perf_counter(), time.process_time()
            result = evaluate(graph, m, config=cfg)
            rows.setdefault(t, []).append((time.perf_counter() - t0, time.process_time() - c0))
    numba.set_num_threads(default)
    for k, v in result.timings.items():
        print(f"  {k:<24} {v:8.3f} s")
    for t, runs in rows.items():
        print(f"  whole evaluation, {t} thread(s) (best of 3): {min(r[0] for r in runs):.3f} s wall, "
              f"{min(r[1] for r in runs):.3f} s CPU (runs: {', '.join(f'{r[0]:.3f}' for r in runs)} s wall)")
    times, cpus = [r[0] for r in rows[max(rows)]], [r[1] for r in rows[max(rows)]]
    best = min(times)
    print("  values: " + ", ".join(f"{k}={v:.3f}" if isinstance(v, float) else f"{k}={v}" for k, v in result.values.items()))
    c0 = time.process_time()
    base, smoothed, timed = baseline_seconds(m, graph, result.details["pairs"], n_pairs, budget_s)
    print(f"  baseline A* only (8-connected A* per pair, Bresenham per edge): {base:.1f} s extrapolated "
          f"from {timed} pairs = {base / n_pairs:.3f} s per pair")
    print(f"  baseline A* + smoothing (the authors' evaluator): {smoothed:.1f} s = {smoothed / n_pairs:.3f} s per "
          f"pair ({time.process_time() - c0:.1f} s CPU timed)")
    print(f"  speed-up vs A* only: {base / best:,.0f}x wall, {base / min(cpus):,.0f}x CPU; "
          f"vs A* + smoothing: {smoothed / best:,.0f}x wall, {smoothed / min(cpus):,.0f}x CPU")
    if stages:
        ground_truth_stages(m, result.details["pairs"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--small", action="store_true", help="only the 600x300 map")
    ap.add_argument("--real", action="store_true", help="only the real maps")
    ap.add_argument("--slam", action="store_true", help="only the SLAM-like 2000x2000 map")
    ap.add_argument("--stages", action="store_true",
                    help="also time the ground-truth stages (graph, landmarks, searches)")
    ap.add_argument("--budget", type=float, default=20.0, help="seconds to spend timing the baseline per floor")
    ap.add_argument("--threads", default="", help="thread counts to time the evaluation with, e.g. 1,2 "
                    "(default: numba's; the ratios use the largest)")
    ap.add_argument("--paths", choices=("vg", "polyanya", "both"), default="",
                    help="time only the ground-truth lengths: the visibility graph, Polyanya or both")
    ap.add_argument("--size", type=int, default=0, help="with --paths: only the SLAM-like map of this side in cells "
                    "(default: 2000 and 1000); with --slam: its side (default 2000)")
    ap.add_argument("--landmarks", type=int, default=16, help="with --paths: Polyanya's landmarks (0: none)")
    ap.add_argument("--only", default="", help="with --real: only the maps whose name contains this")
    args = ap.parse_args()
    threads = tuple(int(t) for t in args.threads.split(",") if t)
    import numba

    print(f"numba threads: {numba.get_num_threads()}")
    if args.paths:
        sizes = (args.size,) if args.size else (2000, 1000)
        maps = [] if args.real else [(f"SLAM-like floor {n}x{n}", lambda n=n: slam_like(n, n, 0.05)) for n in sizes]
        if not args.slam:
            maps += list(REAL_MAPS)
        for name, m in available(maps, args.only):
            compare_paths(name, m, 1000, args.paths, args.landmarks)
        return
    if args.slam:
        n = args.size or 2000
        run(f"SLAM-like floor {n}x{n}", slam_like(n, n, 0.05, seed=0), 5000, 10000, 1000, args.budget, args.stages,
            threads)
        return
    if not args.real:
        run("small map", office_floor(600, 300, 0.05, seed=1), 500, 1000, 1000, args.budget, args.stages, threads)
    if args.small:
        return
    if not args.real:
        run("large office floor", office_floor(2000, 2000, 0.05, seed=0), 5000, 10000, 1000, args.budget, args.stages, threads)
        run("SLAM-like floor", slam_like(2000, 2000, 0.05, seed=0), 5000, 10000, 1000, args.budget, args.stages, threads)
    for name, m in available(REAL_MAPS, args.only):
        run(name, m, 620, 1200, 1000, args.budget, args.stages, threads)


if __name__ == "__main__":
    main()
