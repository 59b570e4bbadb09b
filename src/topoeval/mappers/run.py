"""Running a mapper over an episode."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable
from typing import Any

import numpy as np

from ..errors import TopoevalError
from ..graph import TopoGraph
from ..metrics.reconstruct import anchor_poses
from ..sim.episode import Episode, open_episode
from .base import Mapper, MapperError, MapperFrame
from .registry import get_mapper

Progress = Callable[[int, int], None]
POSES = ("odom", "gt")


def frames_for(episode: Episode, poses: str = "odom"):
    """The episode's frames as a mapper sees them: odometry poses unless `poses="gt"`."""
    if poses not in POSES:
        raise MapperError(f"poses must be one of {', '.join(POSES)}, got {poses!r}")
    angles = episode.scan_angles()
    if angles is not None:
        angles.setflags(write=False)
    for f in episode.frames():
        yield MapperFrame(f.timestamp, f.gt_pose if poses == "gt" else f.odom_pose, f.points, f.scan, angles)


def run_mapper(
    episode: Episode | str | os.PathLike,
    method: str | Mapper,
    *,
    poses: str = "odom",
    params: dict[str, Any] | None = None,
    progress: Progress | None = None,
) -> TopoGraph:
    """Feed every frame of `episode` to a mapper and return its final graph.

    method: a registered name, an entry point name, "package.module:ClassName", or a ready Mapper
    (then `params` must be empty). poses: "odom" (the default: what a robot has) or "gt" (the
    ground-truth poses; the graph is then in the ground-truth frame, unless every vertex carries
    an `anchor_pose`: a method that estimates its own poses is reconstructed from them, whatever
    poses it was given; docs/methodology.md, "Ground-truth positions"). The mapper never sees the
    other pose, nor the ground-truth map.
    A mapper that declares `positions_from_ground_truth` gets its vertices placed at the
    ground-truth positions of their anchor times (frame "ground_truth"). meta records method,
    params, poses and episode. progress(done, total) is called after each frame.
    """
    ep = episode if isinstance(episode, Episode) else open_episode(episode)
    if isinstance(method, Mapper):
        if params:
            raise MapperError("params are given with a ready mapper; configure the mapper instead")
        mapper = method
    elif isinstance(method, str):
        mapper = get_mapper(method, **(params or {}))
    else:
        raise MapperError(f"method must be a mapper name or a Mapper, got {type(method).__name__}")
    label = mapper.name or type(mapper).__name__
    total = len(ep)
    for i, frame in enumerate(frames_for(ep, poses)):
        try:
            mapper.update(frame)
        except Exception as err:  # whatever breaks inside a mapper is reported with the frame it broke on
            detail = str(err) if isinstance(err, TopoevalError) else f"{type(err).__name__}: {err}"
            raise MapperError(f"mapper {label!r} failed on frame {i} (t = {frame.timestamp:.3f} s) "
                              f"of {ep.path}: {detail}") from err
        if progress is not None:
            progress(i + 1, total)
    try:
        graph = mapper.graph()
    except Exception as err:
        detail = str(err) if isinstance(err, TopoevalError) else f"{type(err).__name__}: {err}"
        raise MapperError(f"mapper {label!r} failed to build its graph for {ep.path}: {detail}") from err
    if not isinstance(graph, TopoGraph):
        raise MapperError(f"mapper {label!r} returned a {type(graph).__name__}, not a TopoGraph")
    if graph.num_vertices and not graph.has_anchor_times():
        raise MapperError(f"mapper {label!r} returned vertices without anchor times")
    frame_name = "ground_truth" if poses == "gt" and anchor_poses(graph) is None else "estimate"
    positions = graph.positions
    if mapper.positions_from_ground_truth and graph.num_vertices:
        pos, _ = ep.gt_trajectory().poses_at(graph.anchor_times, tolerance=0.05)
        positions = np.asarray(pos, dtype=np.float64)
        frame_name = "ground_truth"
    p = mapper.params
    meta = dict(graph.meta)
    meta.update({
        "source": f"{label} on {ep.path.name}",
        "method": label,
        "params": dataclasses.asdict(p) if dataclasses.is_dataclass(p) else {},
        "poses": poses,
        "episode": {"path": str(ep.path), "frames": total, "scene": (ep.meta.get("scene") or {}).get("name"),
                    "source": ep.meta.get("source"), "noise": (ep.meta.get("noise") or {}).get("name"),
                    "seed": ep.meta.get("seed")},
    })
    if mapper.positions_from_ground_truth:
        meta["positions"] = "ground truth at the anchor times"
    return graph.replace(positions=positions, frame=frame_name, meta=meta)
