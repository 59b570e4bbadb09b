"""The paper's metrics (SPEC §3-4) as plain functions, and `evaluate`, which computes them all.

    result = evaluate(graph, occupancy_map, gt_trajectory, est_trajectory, config)

Every metric runs on the xy projection of the reconstructed ground-truth vertex positions
(consistency also on the method's own positions).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..config import EvalConfig
from ..errors import InputError
from ..graph import TopoGraph
from ..maps import OccupancyMap
from ..result import METRICS, EvalResult
from ..trajectory import Trajectory
from .connectivity import component_labels, count_components, coverage_mask, trajectory_regions
from .consistency import consistency, pair_ratios, close_pairs
from .navigation import NavPairs, navigate, sample_pairs
from .reconstruct import reconstruct_positions
from .safety import edges_blocked
from .world import GridWorld

__all__ = ["evaluate", "evaluate_positions", "GridWorld", "reconstruct_positions", "component_labels",
           "count_components", "coverage_mask", "consistency", "edges_blocked", "sample_pairs", "navigate",
           "height_mask", "METRICS"]


def height_mask(gt_positions: np.ndarray, threshold: float | None, floor_z: float = 0.0) -> np.ndarray:
    """(N,) bool: vertices at most `threshold` above the floor (all of them for None). SPEC §4.5."""
    if threshold is None:
        return np.ones(len(gt_positions), bool)
    return gt_positions[:, 2] - floor_z <= threshold


#: vertices farther than this from the map frame's origin (metres) are refused as corrupt
MAX_COORDINATE = 1e9


def check_coordinates(graph: TopoGraph, gt_positions: np.ndarray) -> None:
    """Refuse a vertex whose position (given or reconstructed) is not a number or absurdly far."""
    for what, pos in (("position", graph.positions), ("reconstructed position", gt_positions)):
        if not len(pos):
            continue
        bad = ~np.all(np.isfinite(pos) & (np.abs(pos) <= MAX_COORDINATE), axis=1)
        if bad.any():
            i = int(np.argmax(bad))
            raise InputError(f"{graph.meta.get('source', 'graph')}: vertex {graph.ids[i]!r} has {what} "
                             f"{', '.join(f'{v:g}' for v in pos[i])}: not finite or beyond {MAX_COORDINATE:g} m")


def evaluate_positions(
    graph: TopoGraph,
    gt_positions: np.ndarray,
    world: GridWorld,
    cfg: EvalConfig,
    gt_traj_xy: np.ndarray | None = None,
    pairs: NavPairs | None = None,
) -> tuple[dict[str, float], dict[str, Any], dict[str, Any], dict[str, float]]:
    """Every metric for a graph whose ground-truth positions are known: (values, diagnostics, details, timings)."""
    timings: dict[str, float] = {}
    tick = time.perf_counter()

    def lap(name: str) -> None:
        nonlocal tick
        now = time.perf_counter()
        timings[name] = round(now - tick, 6)
        tick = now

    gt_xy = np.column_stack([gt_positions[:, :2], np.zeros(len(gt_positions))])
    est_xy = np.column_stack([graph.positions[:, :2], np.zeros(graph.num_vertices)])
    values: dict[str, float] = {"vertices": graph.num_vertices, "edges": graph.num_edges}
    diag: dict[str, Any] = {}
    details: dict[str, Any] = {"positions": gt_xy[:, :2]}
    ids = graph.ids

    # connectivity
    labels, sizes = component_labels(graph)
    values["components"] = count_components(sizes, cfg.min_component_size)
    main = labels == 0 if len(sizes) else np.zeros(0, bool)
    diag["components"] = {
        "sizes": sizes.tolist(), "counted_sizes": sizes[sizes >= cfg.min_component_size].tolist(),
        "outlier_vertices": int(sizes[sizes < cfg.min_component_size].sum()),
        "main_component_size": int(sizes[0]) if len(sizes) else 0,
    }
    details["component"] = labels
    lap("components")

    regions = trajectory_regions(world, gt_traj_xy)
    region_mask = np.isin(world.raw_regions[0], regions) if len(regions) else np.zeros(world.map.shape, bool)
    covered = coverage_mask(world, gt_xy[main, :2], region_mask, cfg.coverage_radius)
    n_region = int(region_mask.sum())
    n_cov = int(covered.sum())
    values["coverage"] = n_cov / n_region if n_region else 0.0
    diag["coverage"] = {"covered_cells": n_cov, "region_cells": n_region,
                        "covered_area_m2": n_cov * world.map.cell_area, "region_area_m2": n_region * world.map.cell_area,
                        "regions": [int(r) for r in regions]}
    details["covered"] = covered
    details["region_mask"] = region_mask
    lap("coverage")

    # consistency, with its sweep
    value, pairs_c, ratios = consistency(gt_xy, est_xy, cfg.consistency_delta)
    values["consistency"] = value
    values["consistency_pairs"] = len(pairs_c)
    worst = np.argsort(ratios, kind="stable")[: cfg.worst_pairs]
    diag["consistency"] = {"delta": cfg.consistency_delta, "worst_pairs": [
        {"u": ids[pairs_c[i, 0]], "v": ids[pairs_c[i, 1]], "ratio": float(ratios[i]),
         "d_gt": float(np.linalg.norm(gt_xy[pairs_c[i, 0]] - gt_xy[pairs_c[i, 1]])),
         "d_est": float(np.linalg.norm(est_xy[pairs_c[i, 0]] - est_xy[pairs_c[i, 1]]))}
        for i in worst if ratios[i] < 1.0]}
    sweep = []
    for delta in cfg.delta_sweep:
        p = close_pairs(gt_xy, delta)
        sweep.append({"delta": delta, "consistency": float(np.mean(pair_ratios(gt_xy, est_xy, p))) if len(p) else 1.0,
                      "pairs": len(p)})
    diag["consistency"]["sweep"] = sweep
    lap("consistency")

    # safety
    blocked = edges_blocked(world, gt_xy, graph.edges)
    values["p_obstacle"] = float(blocked.mean()) if len(blocked) else 0.0
    diag["p_obstacle"] = {"blocked_edges": [[ids[u], ids[v]] for u, v in graph.edges[blocked]],
                          "blocked_count": int(blocked.sum())}
    details["edge_blocked"] = blocked
    lap("p_obstacle")

    # navigation
    if pairs is None:
        pairs = sample_pairs(world, cfg.nav_pairs, cfg.seed, gt_traj_xy)
        lap("nav_ground_truth_paths")
    nav_blocked = blocked if not cfg.inflate else (
        world.segments_blocked(gt_xy[graph.edges[:, 0], :2], gt_xy[graph.edges[:, 1], :2], inflated=True)
        if graph.num_edges else np.zeros(0, bool))
    out = navigate(world, gt_xy, graph.edges, nav_blocked, pairs)
    n_pairs = len(pairs.starts)
    values["success"] = float(out.success.mean()) if n_pairs else 0.0
    values["spl"] = float(out.spl.mean()) if n_pairs else 0.0
    values["success_strict"] = float(out.success_strict.mean()) if n_pairs else 0.0
    values["spl_strict"] = float(out.spl_strict.mean()) if n_pairs else 0.0
    failed = []
    for i in np.flatnonzero(~out.success_strict):
        f = {"pair": int(i), "start": pairs.starts[i].tolist(), "goal": pairs.goals[i].tolist(),
             "reason": out.reason[i] or out.strict_reason[i], "strict_only": out.reason[i] is None}
        if out.start_vertex[i] >= 0:
            f["u"], f["v"] = ids[out.start_vertex[i]], ids[out.goal_vertex[i]]
        if out.blocked_edge[i] >= 0:
            e = graph.edges[out.blocked_edge[i]]
            f["blocked_edge"] = [ids[e[0]], ids[e[1]]]
        failed.append(f)
    reasons: dict[str, int] = {}
    for f in failed:
        if not f["strict_only"]:
            reasons[f["reason"]] = reasons.get(f["reason"], 0) + 1
    diag["navigation"] = {
        "pairs": n_pairs, "region_cells": pairs.region_cells, "failure_reasons": reasons,
        "strict_leg_failures": int(np.sum(out.success & ~out.success_strict)),
        "failed_pairs": failed,
    }
    details["pairs"] = pairs
    details["nav"] = out
    lap("navigation")
    return values, diag, details, timings


def evaluate(
    graph: TopoGraph,
    occupancy_map: OccupancyMap,
    gt_trajectory: Trajectory | None = None,
    est_trajectory: Trajectory | None = None,
    config: EvalConfig | None = None,
    *,
    inputs: dict[str, Any] | None = None,
) -> EvalResult:
    """Compute every metric of SPEC §4 for one graph on one ground-truth map.

    Vertex positions are first reconstructed in the ground-truth frame (§3) from the trajectories
    (identity for a graph already in the ground-truth frame or given without trajectories); the
    height threshold (§4.5), when set, keeps vertices at most that high above the floor. The
    height sweep runs for 3D graphs (`run_height_sweep="auto"`).

    An empty graph is scored, not refused: 0 components, coverage 0, Success and SPL 0 (every pair
    fails with reason "empty_graph"), P_obstacle 0 (no edge crosses), consistency 1 over 0 pairs.
    """
    from .. import __version__

    cfg = config or EvalConfig()
    t0 = time.perf_counter()
    world = GridWorld(occupancy_map, cfg.unknown_as, cfg.robot_radius if cfg.inflate else 0.0)
    gt_pos, mode = reconstruct_positions(graph, gt_trajectory, est_trajectory, mode=cfg.reconstruction,
                                         time_tolerance=cfg.time_tolerance)
    t_rec = time.perf_counter() - t0
    check_coordinates(graph, gt_pos)
    inside = occupancy_map.contains(gt_pos[:, :2]) if len(gt_pos) else np.zeros(0, bool)
    if not np.all(inside):
        i = int(np.argmax(~inside))
        msg = (f"{graph.meta.get('source', 'graph')}: {int((~inside).sum())} vertices lie outside the map "
               f"{occupancy_map.source or ''} (first: {graph.ids[i]!r} at ({gt_pos[i, 0]:.3f}, {gt_pos[i, 1]:.3f}); "
               f"map extent x {occupancy_map.extent()[0]:.2f}..{occupancy_map.extent()[1]:.2f}, "
               f"y {occupancy_map.extent()[2]:.2f}..{occupancy_map.extent()[3]:.2f})")
        if cfg.outside_vertices == "error":
            raise InputError(msg + "; set outside_vertices=allow to score them as blocked")
    gt_xy = gt_trajectory.positions[:, :2] if gt_trajectory is not None else None

    keep = height_mask(gt_pos, cfg.height_threshold, cfg.floor_z)
    g_eval = graph if keep.all() else graph.subgraph(keep)
    values, diag, details, timings = evaluate_positions(g_eval, gt_pos[keep], world, cfg, gt_xy)
    timings = {"reconstruction": round(t_rec, 6), **timings}
    diag["reconstruction"] = {"mode": mode, "outside_map": int((~inside).sum())}
    diag["height"] = {"threshold": cfg.height_threshold, "kept_vertices": int(keep.sum()),
                      "dropped_vertices": int((~keep).sum())}
    details["kept"] = keep
    details["graph"] = g_eval

    sweeps: dict[str, list[dict]] = {"consistency_delta": diag["consistency"].pop("sweep")}
    z = gt_pos[:, 2] if len(gt_pos) else np.zeros(0)
    is_3d = len(z) > 0 and float(z.max() - z.min()) > 0.05
    if cfg.run_height_sweep == "always" or (cfg.run_height_sweep == "auto" and is_3d):
        t1 = time.perf_counter()
        rows = []
        pairs = details["pairs"]
        for h in cfg.height_sweep:
            k = height_mask(gt_pos, h, cfg.floor_z)
            sub = graph if k.all() else graph.subgraph(k)
            v, _, _, _ = evaluate_positions(sub, gt_pos[k], world, cfg, gt_xy, pairs=pairs)
            rows.append({"threshold": h, **{n: v[n] for n in METRICS if n in v}})
        sweeps["height"] = rows
        timings["height_sweep"] = round(time.perf_counter() - t1, 6)
    timings["total"] = round(time.perf_counter() - t0, 6)
    return EvalResult(values=values, sweeps=sweeps, diagnostics=diag, config=cfg.to_dict(), inputs=inputs or {},
                      timings=timings, version=__version__, details=details)
