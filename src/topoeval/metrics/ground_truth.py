"""What the metrics need from the map alone: the scored free region and the navigation pairs.

Coverage's denominator, the start-goal pairs and their exact shortest path lengths depend on the
map, `unknown_as`, `inflate` and `robot_radius`, `region`, `nav_pairs`, `seed` and the ground-truth
trajectory, never on the graph. Build them once and pass them to every evaluation on that map:

    gt = build_ground_truth(occupancy_map, config, gt_trajectory)
    for graph in graphs:
        evaluate(graph, occupancy_map, gt_trajectory, est, config, ground_truth=gt)
"""

from __future__ import annotations

import functools
import hashlib
import io
import json
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..assets.regions import MIN_REGION_AREA, RegionWarning
from ..config import EvalConfig
from ..errors import InputError, TopoevalError
from ..maps import OccupancyMap
from ..trajectory import Trajectory
from .navigation import NavPairs, draw_pairs
from .world import GridWorld

#: the configuration values the ground truth depends on
SETTINGS = ("unknown_as", "inflate", "robot_radius", "region", "nav_pairs", "seed")
_FORMAT = "topoeval-ground-truth/1"


def map_digest(occupancy_map: OccupancyMap) -> str:
    """A hash of a map's cells, resolution and origin."""
    h = hashlib.sha256(np.ascontiguousarray(occupancy_map.grid).tobytes())
    h.update(json.dumps([occupancy_map.grid.shape, float(occupancy_map.resolution),
                         [float(v) for v in np.ravel(occupancy_map.origin)]]).encode())
    return h.hexdigest()[:24]


def _trajectory_digest(gt_xy: np.ndarray | None) -> str | None:
    return None if gt_xy is None else hashlib.sha256(np.ascontiguousarray(gt_xy, float).tobytes()).hexdigest()[:24]


@dataclass(eq=False)
class GroundTruth:
    """The scored free region (raw map labels of `world.raw_regions`) and the navigation pairs."""

    world: GridWorld
    regions: np.ndarray  # raw region labels scored by coverage
    pairs: NavPairs
    settings: dict
    map_digest: str
    trajectory_digest: str | None
    summary: dict  # what the diagnostics report about the regions

    @functools.cached_property
    def region_mask(self) -> np.ndarray:
        """(H, W) bool, read-only: the scored cells, computed once for every graph scored with it."""
        mask = np.isin(self.world.raw_regions[0], self.regions) if len(self.regions) else \
            np.zeros(self.world.map.shape, bool)
        mask.flags.writeable = False
        return mask

    def check(self, occupancy_map: OccupancyMap, config: EvalConfig, gt_xy: np.ndarray | None) -> None:
        """Refuse to score with a ground truth built for another map, settings or trajectory."""
        want = {k: config.to_dict()[k] for k in SETTINGS}
        if want != self.settings:
            diff = ", ".join(f"{k}={self.settings.get(k)!r} (now {want[k]!r})" for k in SETTINGS
                             if want[k] != self.settings.get(k))
            raise TopoevalError(f"the ground truth was built with other settings: {diff}")
        if occupancy_map is not self.world.map and map_digest(occupancy_map) != self.map_digest:
            raise TopoevalError(f"the ground truth was built for another map than {occupancy_map.source or 'this one'}")
        if _trajectory_digest(gt_xy) != self.trajectory_digest:
            raise TopoevalError("the ground truth was built with another ground-truth trajectory")

    # --- storage (the benchmark caches it per scene) ---------------------------------------------
    def to_bytes(self) -> bytes:
        buf = io.BytesIO()
        meta = {"format": _FORMAT, "settings": self.settings, "map": self.map_digest,
                "trajectory": self.trajectory_digest, "summary": self.summary,
                "region_cells": self.pairs.region_cells}
        np.savez(buf, starts=self.pairs.starts, goals=self.pairs.goals, lengths=self.pairs.gt_lengths,
                 regions=np.asarray(self.regions, np.int64), meta=np.array(json.dumps(meta)))
        return buf.getvalue()

    def save(self, path: str | Path) -> None:
        from .._io import atomic_write_bytes

        atomic_write_bytes(path, self.to_bytes())

    @classmethod
    def load(cls, path: str | Path, occupancy_map: OccupancyMap) -> "GroundTruth":
        """Read a stored ground truth for `occupancy_map` (refused when it was built for another)."""
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                arrays = {k: z[k] for k in ("starts", "goals", "lengths", "regions")}
        except (OSError, ValueError, KeyError) as err:
            raise TopoevalError(f"{path}: not a stored ground truth ({err})") from None
        if meta.get("format") != _FORMAT or meta.get("map") != map_digest(occupancy_map):
            raise TopoevalError(f"{path}: a ground truth for another map or version")
        s = meta["settings"]
        world = GridWorld(occupancy_map, s["unknown_as"], s["robot_radius"] if s["inflate"] else 0.0)
        pairs = NavPairs(arrays["starts"], arrays["goals"], arrays["lengths"], int(meta["region_cells"]))
        return cls(world, arrays["regions"].astype(np.int32), pairs, s, meta["map"], meta["trajectory"],
                   meta["summary"])


# --- which free region is scored -------------------------------------------------------------------
def region_ids(world: GridWorld) -> np.ndarray:
    """Raw region labels ordered as the user numbers them: region 1 is the largest (ties: scan order)."""
    labels, n = world.raw_regions
    sizes = np.bincount(labels.ravel(), minlength=n + 1)[1:]
    return (np.argsort(-sizes, kind="stable") + 1).astype(np.int32)


def _largest(labels: np.ndarray, within: np.ndarray | None = None) -> int:
    """The label with most cells (inside `within`), 0 when there is none."""
    sel = labels if within is None else labels[within]
    counts = np.bincount(sel.ravel())
    counts[0] = 0
    return int(counts.argmax()) if counts.any() else 0


def select_regions(world: GridWorld, setting, gt_xy: np.ndarray | None, source: str = "") -> tuple[np.ndarray, np.ndarray, dict]:
    """(raw labels scored by coverage, labels of `world.regions` the pairs are drawn in, summary).

    auto: the regions the ground-truth trajectory passes through (navigation: the one holding most
    poses); without a trajectory the largest, with a warning when the map has others. largest,
    all, a region number (1 = the largest) or a point "x,y" in metres choose it explicitly.
    """
    raw, n_raw = world.raw_regions
    nav = world.regions[0]
    order = region_ids(world)
    sizes = np.bincount(raw.ravel(), minlength=n_raw + 1)
    free = int(sizes[1:].sum())
    significant = int(np.sum(sizes[1:] * world.map.cell_area >= MIN_REGION_AREA))
    chosen = ""
    if setting == "auto" and gt_xy is not None and len(gt_xy):
        ids = np.unique(world.region_at(gt_xy, raw=True))
        scored = ids[ids > 0].astype(np.int32)
        hit = world.region_at(gt_xy)
        hit = hit[hit > 0]
        nav_labels = [int(np.bincount(hit).argmax())] if len(hit) else [_largest(nav)]
        chosen = "the ground-truth trajectory's" if len(scored) else ""
    if chosen:
        pass
    elif setting in ("auto", "largest"):
        scored = order[:1] if n_raw else np.zeros(0, np.int32)
        nav_labels = [_largest(nav)]
        if setting == "auto" and significant > 1:
            share = sizes[scored].sum() / free if free else 0.0
            warnings.warn(f"{source or world.map.source or 'map'}: the free space is split into {significant} "
                          f"regions (of at least {MIN_REGION_AREA:g} m^2); scoring the largest, region 1, "
                          f"{share:.0%} of the free space (choose with region=all, a region number or a point "
                          f"x,y; see docs/metrics.md)", RegionWarning, stacklevel=3)
        chosen = "largest"
    elif setting == "all":
        scored = order.copy()
        nav_labels = [int(x) for x in np.unique(nav) if x > 0]
        chosen = "all"
    elif isinstance(setting, (int, np.integer)) and not isinstance(setting, bool):
        setting = int(setting)
        if not 1 <= setting <= n_raw:
            raise InputError(f"{source or world.map.source or 'map'}: region {setting} does not exist; the map has "
                             f"{n_raw} free regions, numbered from 1 (the largest)")
        scored = order[setting - 1:setting]
        nav_labels = [_largest(nav, raw == scored[0])]
        chosen = f"region {setting}"
    elif isinstance(setting, str) and setting not in ("auto",):
        x, y = (float(v) for v in setting.split(","))
        label = int(world.region_at(np.array([[x, y]]), raw=True)[0])
        if label == 0:
            raise InputError(f"{source or world.map.source or 'map'}: region point ({x:g}, {y:g}) is not on a free "
                             f"cell of the map")
        scored = np.array([label], np.int32)
        at = int(world.region_at(np.array([[x, y]]))[0])
        nav_labels = [at or _largest(nav, raw == label)]
        chosen = f"the region at ({x:g}, {y:g})"
    else:
        raise ValueError(f"region must be auto, largest, all, a region number or a point 'x,y', got {setting!r}")
    nav_labels = [v for v in nav_labels if v > 0]
    rank = {int(lab): i + 1 for i, lab in enumerate(order)}
    summary = {"setting": setting, "chosen": chosen,
               "scored": sorted(rank[int(v)] for v in scored), "regions": significant, "all_regions": int(n_raw),
               "share": float(sizes[scored].sum() / free) if free else 0.0}
    return np.asarray(scored, np.int32), np.asarray(nav_labels, np.int32), summary


def build_ground_truth(occupancy_map: OccupancyMap, config: EvalConfig | None = None,
                       gt_trajectory: Trajectory | np.ndarray | None = None, *, world: GridWorld | None = None,
                       source: str = "") -> GroundTruth:
    """The scored regions and the navigation pairs with their exact lengths, for every graph on the map.

    Refuses (InputError) a scored region that leaves fewer than two free cells to draw navigation
    pairs from (e.g. a robot radius that fills the free space), unless nav_pairs is 0; warns when
    the map has no free cell at all.
    """
    cfg = config or EvalConfig()
    world = world or GridWorld(occupancy_map, cfg.unknown_as, cfg.robot_radius if cfg.inflate else 0.0)
    if isinstance(gt_trajectory, Trajectory):
        gt_xy = gt_trajectory.positions[:, :2]
    else:
        gt_xy = None if gt_trajectory is None else np.asarray(gt_trajectory, float)[:, :2]
    name = source or occupancy_map.source or "map"
    scored, nav_labels, summary = select_regions(world, cfg.region, gt_xy, name)
    if not len(scored):
        warnings.warn(f"{name}: the map has no free cell (unknown_as={cfg.unknown_as}); coverage is 0",
                      RegionWarning, stacklevel=2)
    pairs = draw_pairs(world, nav_labels, cfg.nav_pairs, cfg.seed)
    if cfg.nav_pairs and len(pairs.starts) == 0:
        why = (f"inflate=true with robot_radius={cfg.robot_radius:g} m leaves" if cfg.inflate else "there are")
        raise InputError(f"{name}: {why} fewer than 2 free cells in the scored region to draw navigation pairs "
                         f"from; set nav_pairs=0 to score without navigation" +
                         (", or a smaller robot_radius" if cfg.inflate else ""))
    summary["navigation_cells"] = pairs.region_cells
    return GroundTruth(world, scored, pairs, {k: cfg.to_dict()[k] for k in SETTINGS}, map_digest(occupancy_map),
                       _trajectory_digest(gt_xy), summary)
