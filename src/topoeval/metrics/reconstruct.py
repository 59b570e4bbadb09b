"""Ground-truth vertex positions (docs/methodology.md, "Ground-truth positions"): v = T(p_t) · T(p~_t)^-1 · v~ at each vertex's anchor time."""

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


def anchor_poses(graph: TopoGraph) -> np.ndarray | None:
    """(N, 7) poses (x, y, z, qx, qy, qz, qw) from the vertices' `anchor_pose` attributes, or None.

    A method with its own pose estimate (SLAM, pose-graph optimisation) states, per vertex, where it
    believed the robot was at the anchor time, as [x, y, yaw] or [x, y, z, qx, qy, qz, qw] in the
    graph's frame; that replaces the lookup in the estimated trajectory.
    """
    if graph.num_vertices == 0 or not all("anchor_pose" in a for a in graph.vertex_attrs):
        return None
    out = np.zeros((graph.num_vertices, 7))
    for i, a in enumerate(graph.vertex_attrs):
        p = a["anchor_pose"]
        if not isinstance(p, (list, tuple)) or len(p) not in (3, 7) or not all(isinstance(v, (int, float)) for v in p):
            raise InputError(f"{graph.meta.get('source', 'graph')}: vertex {graph.ids[i]!r}: anchor_pose must be "
                             "[x, y, yaw] or [x, y, z, qx, qy, qz, qw]")
        if len(p) == 3:
            out[i] = [p[0], p[1], 0.0, 0.0, 0.0, np.sin(p[2] / 2), np.cos(p[2] / 2)]
        else:
            out[i] = p
    if not np.all(np.isfinite(out)):
        raise InputError(f"{graph.meta.get('source', 'graph')}: an anchor_pose has NaN or infinite values")
    return out


def anchor_groups(graph: TopoGraph) -> np.ndarray | None:
    """(N,) the rigid group of each vertex, or None where positions are not reconstructed.

    Vertices anchored at the same time (with the same `anchor_pose`, where given) are moved by one
    transform, so their distances are kept exactly: their pairs are consistent by construction.
    """
    if graph.frame == "ground_truth" or not graph.has_anchor_times():
        return None
    key = graph.anchor_times.reshape(-1, 1)
    own = anchor_poses(graph)
    if own is not None:
        key = np.column_stack([key, own])
    return np.unique(key, axis=0, return_inverse=True)[1].reshape(-1)


def _matrices(pose7: np.ndarray, planar: bool) -> np.ndarray:
    from ..trajectory import quat_to_matrix, quat_to_yaw

    n = len(pose7)
    if planar:
        yaw = quat_to_yaw(pose7[:, 3:])
        m = np.zeros((n, 3, 3))
        c, s = np.cos(yaw), np.sin(yaw)
        m[:, 0, 0], m[:, 0, 1], m[:, 1, 0], m[:, 1, 1] = c, -s, s, c
        m[:, :2, 2] = pose7[:, :2]
        m[:, 2, 2] = 1.0
        return m
    m = np.zeros((n, 4, 4))
    m[:, :3, :3] = quat_to_matrix(pose7[:, 3:])
    m[:, :3, 3] = pose7[:, :3]
    m[:, 3, 3] = 1.0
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
    own = anchor_poses(graph)
    if gt is None and (est is None or own is not None):
        if own is not None:
            raise InputError("vertices carry anchor poses: reconstruction needs the ground-truth trajectory")
        return graph.positions.copy(), "identity"
    if gt is None or (est is None and own is None):
        raise InputError("reconstruction needs both the ground-truth and the estimated trajectory (or neither)")
    t = graph.anchor_times
    if not np.all(np.isfinite(t)):
        bad = graph.ids[int(np.argmax(~np.isfinite(t)))]
        raise InputError(f"{graph.meta.get('source', 'graph')}: vertex {bad!r} has no anchor time 't', "
                         "needed to reconstruct ground-truth positions from the trajectories")
    if mode == "auto":
        own_planar = own is None or bool(np.all(np.abs(own[:, 3:5]) < 1e-6))
        mode = "se2" if gt.is_planar() and (est is None or est.is_planar()) and own_planar else "se3"
    v = graph.positions
    if own is not None:
        suffix = "+anchor_poses"
        g = _se2(gt, t, time_tolerance) if mode == "se2" else gt.matrices_at(t, tolerance=time_tolerance)
        m = g @ np.linalg.inv(_matrices(own, mode == "se2"))
        if mode == "se2":
            xy = np.einsum("nij,nj->ni", m[:, :2, :2], v[:, :2]) + m[:, :2, 2]
            return np.column_stack([xy, v[:, 2]]), mode + suffix
        return np.einsum("nij,nj->ni", m[:, :3, :3], v) + m[:, :3, 3], mode + suffix
    if mode == "se2":
        m = _se2(gt, t, time_tolerance) @ np.linalg.inv(_se2(est, t, time_tolerance))
        xy = np.einsum("nij,nj->ni", m[:, :2, :2], v[:, :2]) + m[:, :2, 2]
        return np.column_stack([xy, v[:, 2]]), "se2"
    m = gt.matrices_at(t, tolerance=time_tolerance) @ np.linalg.inv(est.matrices_at(t, tolerance=time_tolerance))
    out = np.einsum("nij,nj->ni", m[:, :3, :3], v) + m[:, :3, 3]
    return out, "se3"
