"""The benchmark's stages as plain functions of their inputs: simulate -> map -> evaluate.

Each stage returns what it produced and skips the work when its output is already stored under the
key of its inputs. They are top-level functions so that process pools and Dask workers can run them.
"""

from __future__ import annotations

import time
import traceback
from pathlib import Path
from typing import Any

from .. import __version__
from .recorded import base_name, content_hash, episode_settings, is_log_scene, make_log_episode, scene_labels
from .spec import BenchSpec
from .store import Store, key_of, method_label, precomputed_digest, safe, unique_name


def episode_key(spec: BenchSpec, scene: str, seed: int) -> str:
    if is_log_scene(scene):  # the log's content, not its path; its own sensor, not spec.sensor
        return key_of("log-episode", __version__, content_hash(scene), seed, spec.noise, spec.max_length_m,
                      spec.map_resolution, episode_settings())
    return key_of("episode", __version__, scene, seed, spec.sensor, spec.noise, spec.max_length_m, spec.map_resolution)


def truth_key(spec: BenchSpec, scene: str, seed: int, ekey: str) -> tuple[str, int | None]:
    """(key, seed) of what an episode's ground truth depends on: the episode, except for a log,
    whose map and corrected poses are the same for every seed and noise (only its odometry differs)."""
    if is_log_scene(scene):
        return key_of("log-truth", __version__, content_hash(scene), spec.max_length_m, spec.map_resolution,
                      episode_settings()), None
    return ekey, seed


def scene_label(spec: BenchSpec, scene: str) -> str:
    """The scene's name in records and tables (a log's base name; see recorded.scene_labels)."""
    return scene_labels(spec.scenes).get(scene, scene) if is_log_scene(scene) else scene


def episode_path(store: Store, spec: BenchSpec, scene: str, seed: int) -> Path:
    name = safe(scene_label(spec, scene))
    return store.path("episodes", f"{name}-s{seed}-{episode_key(spec, scene, seed)}.episode")


def _warnings_path(path: Path) -> Path:
    return path.with_name(path.name + ".warnings.json")


def simulate_stage(root: str, spec: BenchSpec, scene: str, seed: int) -> dict[str, Any]:
    """Simulate one episode, or make it from a recorded log (if not stored yet).
    Returns {ok, path, seconds, cached, warnings, error}; warnings: a log's clock warnings (stored
    beside the episode, so that a resumed run shows them too; the runner shows each once)."""
    from ..scenes import open_scene
    from ..sim import simulate

    store = Store(root)
    path = episode_path(store, spec, scene, seed)
    if path.exists():
        return {"ok": True, "path": str(path), "cached": True, "seconds": 0.0,
                "warnings": store.read_json(_warnings_path(path)) or []}
    t0 = time.perf_counter()
    notes: list[str] = []
    try:
        if is_log_scene(scene):
            notes = make_log_episode(scene, path, noise=spec.noise, seed=seed, map_resolution=spec.map_resolution,
                                     max_length_m=spec.max_length_m)
            store.write_json(_warnings_path(path), notes)
        else:
            simulate(open_scene(scene), out=path, sensor=spec.sensor, noise=spec.noise, seed=seed,
                     max_length_m=spec.max_length_m, map_resolution=spec.map_resolution)
    except Exception as err:  # recorded, and the other cases go on
        return {"ok": False, "error": f"simulate: {type(err).__name__}: {err}", "trace": traceback.format_exc()}
    return {"ok": True, "path": str(path), "cached": False, "seconds": time.perf_counter() - t0, "warnings": notes}


def _precomputed(method: str, scene: str, condition: str):
    """The user's graph (and trajectory, if any) for a 'graphs:DIR' method."""
    from ..errors import InputError
    from ..graphio import load_graph
    from ..trajectory import read_tum

    folder = Path(method.split(":", 1)[1]) / scene
    graphs = sorted(p for p in folder.glob(f"{condition}.*") if p.suffix != ".tum") if folder.is_dir() else []
    if not graphs:
        raise InputError(f"{folder}: no graph file named {condition}.<ext> for scene {scene!r}")
    tum = folder / f"{condition}.tum"
    return load_graph(graphs[0]), (read_tum(tum) if tum.exists() else None)


def ground_truth_stage(store: Store, spec: BenchSpec, scene: str, seed: int | None, ekey: str, episode,
                       timings: dict):
    """The episode's ground truth (scored region, navigation pairs and their lengths), shared by
    every method and condition of the scene: read from the store, or built and stored. ekey: the
    key of what it depends on; seed None: the same for every seed (see `truth_key`)."""
    from ..errors import TopoevalError
    from ..metrics.ground_truth import SETTINGS, GroundTruth, build_ground_truth

    cfg = spec.eval
    tkey = key_of("ground-truth", ekey, {k: cfg.to_dict()[k] for k in SETTINGS}, __version__)
    tpath = store.path("ground_truth", f"{safe(scene)}{'' if seed is None else f'-s{seed}'}-{tkey}.npz")
    if tpath.exists():
        try:
            truth = GroundTruth.load(tpath, episode.gt_map)
            truth.check(episode.gt_map, cfg, episode.gt_trajectory().positions[:, :2])
            return truth
        except TopoevalError:
            pass  # damaged or stale: built again below
    t0 = time.perf_counter()
    truth = build_ground_truth(episode.gt_map, cfg, episode.gt_trajectory())
    timings["ground_truth"] = time.perf_counter() - t0
    truth.save(tpath)
    return truth


def scene_fields(spec: BenchSpec, scene: str) -> dict[str, str]:
    """A case record's scene: its name in tables, and for a log the scene as given ("carmen:PATH")."""
    name = scene_label(spec, scene)
    return {"scene": name} if name == scene else {"scene": name, "scene_source": scene}


def case_id(scene: str, method: str, condition: str, seed: int) -> str:
    name = f"{safe(base_name(scene))[:64]}-{key_of(scene)[:8]}" if is_log_scene(scene) else unique_name(scene)
    return f"{name}__{method_label(method)}__{condition}__s{seed}"


def case_stage(root: str, spec: BenchSpec, scene: str, method: str, condition: str, seed: int) -> dict[str, Any]:
    """Map (if needed) and evaluate (if needed) one case; write and return its record."""
    from ..graphio import load_graph, save_graph
    from ..metrics import evaluate
    from ..result import EvalResult
    from ..sim import open_episode

    store = Store(root)
    cid = case_id(scene, method, condition, seed)
    name = scene_label(spec, scene)
    record: dict[str, Any] = {"case": cid, **scene_fields(spec, scene), "method": method, "condition": condition,
                              "seed": seed}
    timings: dict[str, float] = {}
    stage = "episode"
    try:
        ep_path = episode_path(store, spec, scene, seed)
        episode = open_episode(ep_path)
        ekey = episode_key(spec, scene, seed)
        stage = "map"
        params = spec.method_params.get(method, {})
        est = episode.odom_trajectory() if condition == "paper" else episode.gt_trajectory()
        if method.startswith("graphs:"):
            graph, user_traj = _precomputed(method, name, condition)
            est = user_traj or est
            gkey = key_of("user-graph", ekey, method, condition, precomputed_digest(method, name, condition))
        else:
            gkey = key_of("graph", ekey, method, params, condition)
            gpath = store.path("graphs", f"{cid}-{gkey}.json")
            if gpath.exists():
                graph = load_graph(gpath)
            else:
                from ..mappers import run_mapper

                t0 = time.perf_counter()
                graph = run_mapper(episode, method, poses="gt" if condition == "gt" else "odom", params=params)
                timings["map"] = time.perf_counter() - t0
                timings["map_fps"] = len(episode) / max(timings["map"], 1e-9)
                save_graph(graph, gpath)
        stage = "evaluate"
        vkey = key_of("eval", gkey, spec.eval.to_dict(), __version__)
        vpath = store.path("evals", f"{cid}-{vkey}.json")
        opath = store.path("overlays", f"{cid}-{vkey}.png")
        if vpath.exists() and (opath.exists() or not spec.overlays):
            result = EvalResult.load(vpath)
        else:
            tkey, tseed = truth_key(spec, scene, seed, ekey)
            truth = ground_truth_stage(store, spec, name, tseed, tkey, episode, timings)
            t0 = time.perf_counter()
            result = evaluate(graph, episode.gt_map, episode.gt_trajectory(), est, spec.eval,
                              inputs={"scene": name, "method": method, "condition": condition, "seed": seed,
                                      "episode": str(ep_path)}, ground_truth=truth)
            timings["evaluate"] = time.perf_counter() - t0
            if spec.overlays:
                from ..plot import plot_result

                plot_result(result, episode.gt_map, opath, title=f"{name} · {method} · {condition}",
                            trajectory=episode.gt_trajectory())
            result.save(vpath)
        record.update(status="ok", keys={"episode": ekey, "graph": gkey, "eval": vkey}, eval=str(vpath),
                      overlay=str(opath) if spec.overlays else None, values=result.values,
                      height_sweep=result.sweeps.get("height"), timings=timings)
    except Exception as err:  # one failed case is recorded, and the rest go on
        record.update(status="failed", stage=stage, error=f"{type(err).__name__}: {err}", trace=traceback.format_exc())
    store.write_json(store.case_path(cid), record)
    return record
