"""Ground-truth vertex positions (SPEC §3): v = T(p_t) · T(p~_t)^-1 · v~ at each vertex's anchor time."""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..graph import TopoGraph
from ..trajectory import Trajectory


def _se2(traj: Trajectory, times: np.ndarray, tol: float) -> np.ndarray:
    pos, quat = traj.poses_at(times, tolerance=tol)
    yaw = np.arctan2(2 * (quat[:, 3] * quat[:, 2] + quat[:, 0] * quat[:, 1]),
                     1 - 2 * (quat[:, 1] ** 2 + quat[:, 2] ** 2))
    m = np.zeros((len(times), 3, 3))
    c, s = np.cos(yaw), np.sin(yaw)
    m[:, 0, 0], m[:, 0, 1], m[:, 1, 0], m[:, 1, 1] = c, -s, s, c
    m[:, :2, 2] = pos[:, :2]
    m[:, 2, 2] = 1.0
    return m


def reconstruct_positions(
    graph: TopoGraph,
    gt: Trajectory | None,
    est: Trajectory | None,
    *,
    mode: str = "auto",
    time_tolerance: float = 0.05,
) -> tuple[np.ndarray, str]:
    """(N, 3) ground-truth positions of the vertices and the method used ("identity", "se2", "se3").

    A graph in the ground-truth frame, or one given without trajectories, keeps its positions.
    SE(2) moves x, y and keeps z; SE(3) moves all three.
    """
    if graph.frame == "ground_truth" or graph.num_vertices == 0:
        return graph.positions.copy(), "identity"
    if gt is None and est is None:
        return graph.positions.copy(), "identity"
    if gt is None or est is None:
        raise InputError("reconstruction needs both the ground-truth and the estimated trajectory (or neither)")
    t = graph.anchor_times
    if not np.all(np.isfinite(t)):
        bad = graph.ids[int(np.argmax(~np.isfinite(t)))]
        raise InputError(f"{graph.meta.get('source', 'graph')}: vertex {bad!r} has no anchor time 't', "
                         "needed to reconstruct ground-truth positions from the trajectories")
    if mode == "auto":
        mode = "se2" if gt.is_planar() and est.is_planar() else "se3"
    v = graph.positions
    if mode == "se2":
        m = _se2(gt, t, time_tolerance) @ np.linalg.inv(_se2(est, t, time_tolerance))
        xy = np.einsum("nij,nj->ni", m[:, :2, :2], v[:, :2]) + m[:, :2, 2]
        return np.column_stack([xy, v[:, 2]]), "se2"
    m = gt.matrices_at(t, tolerance=time_tolerance) @ np.linalg.inv(est.matrices_at(t, tolerance=time_tolerance))
    out = np.einsum("nij,nj->ni", m[:, :3, :3], v) + m[:, :3, 3]
    return out, "se3"
