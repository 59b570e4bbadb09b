"""What the recorded-data readers share: odometry on top of a log and the episode writing loop."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import TopoevalError
from ..maps import OccupancyMap
from ..sim.episode import EpisodeWriter
from ..sim.odometry import NOISE, NoiseModel, integrate_odometry
from ..sim.poses import planar_to_pose7
from ..sim.seeds import STREAM_ODOMETRY, rng_stream

Progress = Callable[[int, int], None]


def resolve_noise(noise: str | NoiseModel, options: dict[str, Any] | None) -> tuple[str, NoiseModel]:
    if isinstance(noise, str):
        return noise, NOISE.create(noise, **(options or {}))
    if options:
        raise TopoevalError("noise options need a noise model name")
    return type(noise).__name__, noise


def odometry_poses(timestamps: np.ndarray, gt7: np.ndarray, reference: np.ndarray, model: NoiseModel,
                   seed: int) -> np.ndarray:
    """(N, 7) odometry: the motion of planar `reference` poses with the model's noise, started at
    the first ground-truth pose (so both share a frame) and at the ground-truth heights."""
    from ..sim.poses import pose7_to_planar

    start = pose7_to_planar(gt7[:1])[0]
    planar = integrate_odometry(reference, timestamps, model, rng_stream(seed, STREAM_ODOMETRY), start=start)
    return planar_to_pose7(planar, gt7[:, 2])


def write_episode(
    out: str | os.PathLike,
    *,
    timestamps: np.ndarray,
    gt7: np.ndarray,
    odom7: np.ndarray,
    readings: Iterable[tuple[np.ndarray, np.ndarray | None]],
    meta: dict[str, Any],
    scan_spec: dict[str, Any] | None,
    gt_map: Callable[[], OccupancyMap],
    chunk_size: int = 64,
    progress: Progress | None = None,
) -> Path:
    """Write frames from (points, scan) `readings`, one per timestamp; `gt_map` is called after
    the last frame (so a map can accumulate while the readings stream)."""
    n = len(timestamps)
    with EpisodeWriter(out, meta=meta, scan_spec=scan_spec, chunk_size=chunk_size) as writer:
        i = -1
        for i, (points, scan) in enumerate(readings):
            if i >= n:
                raise TopoevalError(f"{out}: more readings than timestamps")
            writer.add(timestamps[i], gt7[i], odom7[i], points, scan)
            if progress is not None and (i % 16 == 15 or i == n - 1):
                progress(i + 1, n)
        if i + 1 != n:
            raise TopoevalError(f"{out}: {i + 1} readings for {n} timestamps")
        writer.set_map(gt_map())
    return Path(out)


def trajectory_stats(timestamps: np.ndarray, gt7: np.ndarray) -> dict[str, float | int]:
    seg = np.linalg.norm(np.diff(gt7[:, :2], axis=0), axis=1)
    return {"frames": int(len(timestamps)), "length_m": float(seg.sum()),
            "duration_s": float(timestamps[-1] - timestamps[0]) if len(timestamps) else 0.0}
