"""Consistency (docs/methodology.md, "Consistency"): do vertices close in reality stay close in the method's own map?"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


def close_pairs(gt_positions: np.ndarray, delta: float) -> np.ndarray:
    """(P, 2) index pairs i < j with ground-truth distance strictly below delta."""
    if len(gt_positions) < 2:
        return np.zeros((0, 2), np.int64)
    pairs = cKDTree(gt_positions).query_pairs(delta, output_type="ndarray").astype(np.int64)
    if len(pairs) == 0:
        return np.zeros((0, 2), np.int64)
    d = np.linalg.norm(gt_positions[pairs[:, 0]] - gt_positions[pairs[:, 1]], axis=1)
    pairs = pairs[d < delta]
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def pair_ratios(gt_positions: np.ndarray, est_positions: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """min(d, d~) / d~ per pair (1 where d~ = 0)."""
    d = np.linalg.norm(gt_positions[pairs[:, 0]] - gt_positions[pairs[:, 1]], axis=1)
    de = np.linalg.norm(est_positions[pairs[:, 0]] - est_positions[pairs[:, 1]], axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(de > 0, np.minimum(d, de) / np.where(de > 0, de, 1.0), 1.0)
    return r


def consistency(gt_positions: np.ndarray, est_positions: np.ndarray, delta: float) -> tuple[float, np.ndarray, np.ndarray]:
    """(consistency_delta, pairs, ratios). With no close pairs the value is 1 (nothing is inconsistent)."""
    pairs = close_pairs(gt_positions, delta)
    if len(pairs) == 0:
        return 1.0, pairs, np.zeros(0)
    r = pair_ratios(gt_positions, est_positions, pairs)
    return float(np.mean(r)), pairs, r
