"""The paper's metrics (docs/methodology.md) as plain functions, and `evaluate`, which computes them all.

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
from ..graph import MAX_COORDINATE, TopoGraph
from ..maps import OccupancyMap
from ..result import METRICS, EvalResult
from ..trajectory import Trajectory
from .connectivity import component_labels, count_components, coverage_mask
from .consistency import consistency, pair_ratios, close_pairs
from .ground_truth import GroundTruth, build_ground_truth
from .navigation import NavPairs, navigate, sample_pairs
from .reconstruct import anchor_groups, reconstruct_positions
from .safety import edges_blocked
from .world import GridWorld

__all__ = ["evaluate", "evaluate_positions", "GridWorld", "GroundTruth", "build_ground_truth", "reconstruct_positions", "component_labels",
           "count_components", "coverage_mask", "consistency", "edges_blocked", "sample_pairs", "navigate",
           "height_mask", "METRICS"]


def height_mask(gt_positions: np.ndarray, threshold: float | None, floor_z: float = 0.0) -> np.ndarray:
    """(N,) bool: vertices at most `threshold` above the floor (all of them for None); docs/methodology.md, "Height thresholding"."""
    if threshold is None:
        return np.ones(len(gt_positions), bool)
    return gt_positions[:, 2] - floor_z <= threshold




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


Family = tuple[dict[str, float], dict[str, Any], dict[str, Any]]  # values, diagnostics, details


def connectivity_family(graph: TopoGraph, cfg: EvalConfig) -> Family:
    """components, and the main component's labels for coverage."""
    labels, sizes = component_labels(graph)
    diag = {"sizes": sizes.tolist(), "counted_sizes": sizes[sizes >= cfg.min_component_size].tolist(),
            "outlier_vertices": int(sizes[sizes < cfg.min_component_size].sum()),
            "main_component_size": int(sizes[0]) if len(sizes) else 0}
    return {"components": count_components(sizes, cfg.min_component_size)}, {"components": diag}, {"component": labels}


def coverage_family(world: GridWorld, main_xy: np.ndarray, region_mask: np.ndarray, cfg: EvalConfig,
                    regions: list[int]) -> Family:
    """coverage of the scored free region by the main component."""
    covered = coverage_mask(world, main_xy, region_mask, cfg.coverage_radius)
    n_region = int(region_mask.sum())
    n_cov = int(covered.sum())
    diag = {"covered_cells": n_cov, "region_cells": n_region, "covered_area_m2": n_cov * world.map.cell_area,
            "region_area_m2": n_region * world.map.cell_area, "regions": regions}
    return ({"coverage": n_cov / n_region if n_region else 0.0}, {"coverage": diag},
            {"covered": covered, "region_mask": region_mask})


def consistency_family(graph: TopoGraph, gt_xy: np.ndarray, est_xy: np.ndarray, cfg: EvalConfig) -> Family:
    """consistency and its pair count, the worst pairs, and the sweep over delta."""
    ids = graph.ids
    value, pairs, ratios = consistency(gt_xy, est_xy, cfg.consistency_delta)
    worst = np.argsort(ratios, kind="stable")[: cfg.worst_pairs]
    diag = {"delta": cfg.consistency_delta, "worst_pairs": [
        {"u": ids[pairs[i, 0]], "v": ids[pairs[i, 1]], "ratio": float(ratios[i]),
         "d_gt": float(np.linalg.norm(gt_xy[pairs[i, 0]] - gt_xy[pairs[i, 1]])),
         "d_est": float(np.linalg.norm(est_xy[pairs[i, 0]] - est_xy[pairs[i, 1]]))}
        for i in worst if ratios[i] < 1.0]}
    sweep = []
    for delta in cfg.delta_sweep:
        p = close_pairs(gt_xy, delta)
        sweep.append({"delta": delta, "consistency": float(np.mean(pair_ratios(gt_xy, est_xy, p))) if len(p) else 1.0,
                      "pairs": len(p)})
    diag["sweep"] = sweep
    groups = anchor_groups(graph)
    if groups is not None:  # pairs of one rigid group are consistent by construction: the rest alone
        across = groups[pairs[:, 0]] != groups[pairs[:, 1]]
        diag["across_anchors"] = {"consistency": float(np.mean(ratios[across])) if across.any() else 1.0,
                                  "pairs": int(across.sum())}
    return {"consistency": value, "consistency_pairs": len(pairs)}, {"consistency": diag}, {}


def safety_family(graph: TopoGraph, world: GridWorld, gt_xy: np.ndarray) -> Family:
    """p_obstacle: the share of edges crossing an obstacle of the plain map."""
    blocked = edges_blocked(world, gt_xy, graph.edges)
    ids = graph.ids
    diag = {"blocked_edges": [[ids[u], ids[v]] for u, v in graph.edges[blocked]], "blocked_count": int(blocked.sum())}
    return ({"p_obstacle": float(blocked.mean()) if len(blocked) else 0.0}, {"p_obstacle": diag},
            {"edge_blocked": blocked})


def navigation_family(graph: TopoGraph, world: GridWorld, gt_xy: np.ndarray, blocked: np.ndarray,
                      pairs: NavPairs, cfg: EvalConfig) -> Family:
    """success, spl and their strict forms over the pairs, with every failed pair and its reason."""
    ids = graph.ids
    nav_blocked = blocked if not cfg.inflate else (
        world.segments_blocked(gt_xy[graph.edges[:, 0], :2], gt_xy[graph.edges[:, 1], :2], inflated=True)
        if graph.num_edges else np.zeros(0, bool))
    out = navigate(world, gt_xy, graph.edges, nav_blocked, pairs)
    n_pairs = len(pairs.starts)
    values = {name: float(getattr(out, name).mean()) if n_pairs else 0.0
              for name in ("success", "spl", "success_strict", "spl_strict")}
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
    diag = {"pairs": n_pairs, "region_cells": pairs.region_cells, "failure_reasons": reasons,
            "strict_leg_failures": int(np.sum(out.success & ~out.success_strict)), "failed_pairs": failed}
    return values, {"navigation": diag}, {"pairs": pairs, "nav": out}


def evaluate_positions(
    graph: TopoGraph,
    gt_positions: np.ndarray,
    world: GridWorld,
    cfg: EvalConfig,
    gt_traj_xy: np.ndarray | None = None,
    pairs: NavPairs | None = None,
    ground_truth: GroundTruth | None = None,
) -> tuple[dict[str, float], dict[str, Any], dict[str, Any], dict[str, float]]:
    """Every metric for a graph whose ground-truth positions are known: (values, diagnostics, details, timings)."""
    timings: dict[str, float] = {}
    tick = time.perf_counter()
    values: dict[str, float] = {"vertices": graph.num_vertices, "edges": graph.num_edges}
    diag: dict[str, Any] = {}
    gt_xy = np.column_stack([gt_positions[:, :2], np.zeros(len(gt_positions))])
    est_xy = np.column_stack([graph.positions[:, :2], np.zeros(graph.num_vertices)])
    details: dict[str, Any] = {"positions": gt_xy[:, :2]}

    def add(name: str, family: Family) -> None:
        nonlocal tick
        values.update(family[0])
        diag.update(family[1])
        details.update(family[2])
        now = time.perf_counter()
        timings[name] = round(now - tick, 6)
        tick = now

    if ground_truth is None:
        ground_truth = build_ground_truth(world.map, cfg, gt_traj_xy, world=world)
        timings["nav_ground_truth_paths"] = round(time.perf_counter() - tick, 6)
        tick = time.perf_counter()
    pairs = ground_truth.pairs if pairs is None else pairs
    add("components", connectivity_family(graph, cfg))
    main = details["component"] == 0
    add("coverage", coverage_family(world, gt_xy[main, :2], ground_truth.region_mask, cfg,
                                    ground_truth.summary["scored"]))
    add("consistency", consistency_family(graph, gt_xy, est_xy, cfg))
    add("p_obstacle", safety_family(graph, world, gt_xy))
    add("navigation", navigation_family(graph, world, gt_xy, details["edge_blocked"], pairs, cfg))
    return values, diag, details, timings


def evaluate(
    graph: TopoGraph,
    occupancy_map: OccupancyMap,
    gt_trajectory: Trajectory | None = None,
    est_trajectory: Trajectory | None = None,
    config: EvalConfig | None = None,
    *,
    inputs: dict[str, Any] | None = None,
    ground_truth: GroundTruth | None = None,
) -> EvalResult:
    """Compute every metric of docs/methodology.md for one graph on one ground-truth map.

    Vertex positions are first reconstructed in the ground-truth frame ("Ground-truth positions") from the trajectories
    (identity for a graph already in the ground-truth frame or given without trajectories); the
    height threshold ("Height thresholding"), when set, keeps vertices at most that high above the floor. The
    height sweep runs for 3D graphs (`run_height_sweep="auto"`).

    `ground_truth` (from `build_ground_truth` with the same map, configuration and ground-truth
    trajectory) saves computing the scored region and the navigation pairs again for each graph.

    An empty graph is scored, not refused: 0 components, coverage 0, Success and SPL 0 (every pair
    fails with reason "empty_graph"), P_obstacle 0 (no edge crosses), consistency 1 over 0 pairs.
    A map with nothing to score (no free region, or too few free cells for the pairs) is refused.
    """
    from .. import __version__

    cfg = config or EvalConfig()
    t0 = time.perf_counter()
    gt_xy = gt_trajectory.positions[:, :2] if gt_trajectory is not None else None
    if ground_truth is not None:
        ground_truth.check(occupancy_map, cfg, gt_xy)
        world = ground_truth.world
    else:
        world = GridWorld(occupancy_map, cfg.unknown_as, cfg.robot_radius if cfg.inflate else 0.0)
    gt_pos, mode = reconstruct_positions(graph, gt_trajectory, est_trajectory, mode=cfg.reconstruction,
                                         time_tolerance=cfg.time_tolerance)
    t_rec = time.perf_counter() - t0
    source = graph.meta.get("source", "graph")
    check_coordinates(graph, gt_pos)
    inside = occupancy_map.contains(gt_pos[:, :2]) if len(gt_pos) else np.zeros(0, bool)
    if not np.all(inside):
        i = int(np.argmax(~inside))
        msg = (f"{source}: {int((~inside).sum())} vertices lie outside the map "
               f"{occupancy_map.source or ''} (first: {graph.ids[i]!r} at ({gt_pos[i, 0]:.3f}, {gt_pos[i, 1]:.3f}); "
               f"map extent x {occupancy_map.extent()[0]:.2f}..{occupancy_map.extent()[1]:.2f}, "
               f"y {occupancy_map.extent()[2]:.2f}..{occupancy_map.extent()[3]:.2f})")
        if cfg.outside_vertices == "error":
            if graph.frame == "estimate" and gt_trajectory is None and est_trajectory is None:
                raise InputError(msg + "; the graph is in the method's estimate frame: give --gt-traj and --est-traj "
                                 "(the ground-truth and the method's trajectories) so that its positions can be put "
                                 "in the map frame")
            raise InputError(msg + "; set outside_vertices=allow to score them as blocked")
    if ground_truth is None:
        t1 = time.perf_counter()
        ground_truth = build_ground_truth(occupancy_map, cfg, gt_xy, world=world)
        t_gt = time.perf_counter() - t1
    else:
        t_gt = 0.0
    warn_split_vertices(world, gt_pos, source)

    keep = height_mask(gt_pos, cfg.height_threshold, cfg.floor_z)
    g_eval = graph if keep.all() else graph.subgraph(keep)
    values, diag, details, timings = evaluate_positions(g_eval, gt_pos[keep], world, cfg, gt_xy,
                                                        ground_truth=ground_truth)
    timings = {"reconstruction": round(t_rec, 6), "nav_ground_truth_paths": round(t_gt, 6), **timings}
    diag["reconstruction"] = {"mode": mode, "outside_map": int((~inside).sum())}
    diag["height"] = {"threshold": cfg.height_threshold, "kept_vertices": int(keep.sum()),
                      "dropped_vertices": int((~keep).sum())}
    diag["region"] = dict(ground_truth.summary)
    details["kept"] = keep
    details["graph"] = g_eval

    sweeps: dict[str, list[dict]] = {"consistency_delta": diag["consistency"].pop("sweep")}
    z = gt_pos[:, 2] if len(gt_pos) else np.zeros(0)
    is_3d = len(z) > 0 and float(z.max() - z.min()) > 0.05
    if cfg.run_height_sweep == "always" or (cfg.run_height_sweep == "auto" and is_3d):
        t1 = time.perf_counter()
        rows = []
        for h in cfg.height_sweep:
            k = height_mask(gt_pos, h, cfg.floor_z)
            sub = graph if k.all() else graph.subgraph(k)
            v, _, _, _ = evaluate_positions(sub, gt_pos[k], world, cfg, gt_xy, ground_truth=ground_truth)
            rows.append({"threshold": h, **{n: v[n] for n in METRICS if n in v}})
        sweeps["height"] = rows
        timings["height_sweep"] = round(time.perf_counter() - t1, 6)
    timings["total"] = round(time.perf_counter() - t0, 6)
    return EvalResult(values=values, sweeps=sweeps, diagnostics=diag, config=cfg.to_dict(), inputs=inputs or {},
                      timings=timings, version=__version__, details=details)


def warn_split_vertices(world: GridWorld, gt_positions: np.ndarray, source: str = "graph") -> int:
    """Warn (RegionWarning) when the vertices lie in several free regions of the map (of at least
    MIN_REGION_AREA): paths between those parts are impossible. Returns how many regions hold vertices."""
    import warnings

    from ..assets.regions import MIN_REGION_AREA, RegionWarning
    from .ground_truth import region_ids

    if not len(gt_positions):
        return 0
    labels = world.region_at(gt_positions[:, :2], raw=True)
    sizes = np.bincount(world.raw_regions[0].ravel())
    big = labels[(labels > 0) & (sizes[labels] * world.map.cell_area >= MIN_REGION_AREA)]
    used, counts = np.unique(big, return_counts=True)
    if len(used) > 1:
        rank = {int(lab): i + 1 for i, lab in enumerate(region_ids(world))}
        parts = ", ".join(f"{c} in region {rank[int(r)]}" for r, c in sorted(zip(used, counts), key=lambda t: rank[int(t[0])]))
        warnings.warn(f"{source}: the graph's vertices lie in {len(used)} separate free regions of the map ({parts}); "
                      f"paths between them count as impossible", RegionWarning, stacklevel=3)
    return int(len(used))
