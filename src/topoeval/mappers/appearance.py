"""`appearance`: a graph of places recognized by appearance alone, without positions.

After N. Kim et al., "Topological Semantic Graph Memory for Image-Goal Navigation", CoRL 2022
(TSGM), whose graph building follows O. Kwon et al., "Visual Graph Memory with Unsupervised
Representation for Visual Navigation", ICCV 2021. Each step the current observation's descriptor
is compared with every node's; the robot is localized at the most similar node when the
similarity reaches `threshold` (and an edge joins it to the node it was at before), otherwise a
new node is made from this observation and linked to the previous node. Positions play no part,
so the graph stays connected, but places that look alike are linked however far apart they are.
For evaluation the vertices carry their ground-truth positions at their anchor times (the time
of the observation that made them), as the paper did.

What differs from the original: the learned image embedding is replaced by a Scan Context
descriptor of the point cloud (G. Kim and A. Kim, "Scan Context: Egocentric Spatial Descriptor
for Place Recognition within 3D Point Cloud Map", IROS 2018): a polar grid of `rings` x
`sectors` cells around the robot holding the highest point below `max_height`, compared at the
best rotation (column shift) by the mean cosine similarity of its sector columns. No semantics,
no object nodes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..graph import TopoGraph
from .base import Mapper, MapperFrame, check, param
from .registry import register_mapper


@dataclass(frozen=True)
class AppearanceParams:
    rings: int = param(20, "radial cells of the descriptor")
    sectors: int = param(60, "angular cells of the descriptor")
    max_range: float = param(8.0, "the descriptor covers points up to this far, m")
    max_height: float = param(2.0, "points higher than this (ceilings) are left out, m")
    min_height: float = param(0.05, "points lower than this (the floor) are left out, m")
    threshold: float = param(0.5, "similarity (0..1) at which the robot is localized at a node; below it a node is made")

    def __post_init__(self) -> None:
        check(self.rings >= 2 and self.sectors >= 4, "need at least 2 rings and 4 sectors")
        check(self.max_range > 0 and self.max_height > self.min_height, "need max_range > 0 and max_height > min_height")
        check(0 < self.threshold <= 1, f"threshold must lie in (0, 1], got {self.threshold}")


def scan_context(points: np.ndarray, p: AppearanceParams) -> np.ndarray:
    """(rings, sectors) descriptor: the highest point (m above the floor) per polar cell, 0 if empty."""
    pts = np.asarray(points, np.float64).reshape(-1, 3)
    z = pts[:, 2]
    r = np.hypot(pts[:, 0], pts[:, 1])
    ok = (r < p.max_range) & (z >= p.min_height) & (z <= p.max_height)
    ring = np.minimum((r[ok] / p.max_range * p.rings).astype(np.int64), p.rings - 1)
    sec = ((np.arctan2(pts[ok, 1], pts[ok, 0]) + np.pi) / (2 * np.pi) * p.sectors).astype(np.int64) % p.sectors
    d = np.zeros(p.rings * p.sectors)
    np.maximum.at(d, ring * p.sectors + sec, z[ok])
    return d.reshape(p.rings, p.sectors)


class _Store:
    """Descriptors of the nodes, kept as FFTs of their unit sector columns for fast rotation search."""

    def __init__(self, rings: int, sectors: int) -> None:
        self.sectors = sectors
        self.spec = np.zeros((64, rings, sectors // 2 + 1), np.complex128)
        self.nonempty = np.zeros(64)
        self.n = 0

    @staticmethod
    def _unit(desc: np.ndarray) -> tuple[np.ndarray, int]:
        norm = np.linalg.norm(desc, axis=0)
        return np.where(norm > 0, desc / np.where(norm > 0, norm, 1.0), 0.0), int(np.count_nonzero(norm))

    def add(self, desc: np.ndarray) -> None:
        if self.n == len(self.spec):
            self.spec = np.concatenate([self.spec, np.zeros_like(self.spec)])
            self.nonempty = np.concatenate([self.nonempty, np.zeros_like(self.nonempty)])
        u, k = self._unit(desc)
        self.spec[self.n] = np.fft.rfft(u, axis=1)
        self.nonempty[self.n] = k
        self.n += 1

    def similarity(self, desc: np.ndarray) -> np.ndarray:
        """(n,) best-rotation similarity of `desc` to each stored descriptor, in [0, 1]."""
        if self.n == 0:
            return np.zeros(0)
        u, k = self._unit(desc)
        q = np.fft.rfft(u, axis=1)
        # circular cross-correlation over sectors, summed over rings: sum of column cosines per shift
        corr = np.fft.irfft((np.conj(q)[None] * self.spec[: self.n]).sum(axis=1), n=self.sectors, axis=1)
        denom = np.maximum(np.maximum(self.nonempty[: self.n], k), 1)
        return np.clip(corr.max(axis=1) / denom, 0.0, 1.0)


@register_mapper
class AppearanceMapper(Mapper):
    name = "appearance"
    description = "TSGM: nodes by descriptor similarity (Scan Context), no positions, linked to the previous node (Kim et al. 2022)"
    Params = AppearanceParams
    positions_from_ground_truth = True

    def __init__(self, params=None, **overrides) -> None:
        super().__init__(params, **overrides)
        p = self.params
        self.store = _Store(p.rings, p.sectors)
        self.t: list[float] = []
        self.where: list[np.ndarray] = []  # the pose each node was made at, for display only
        self.edges: set[tuple[int, int]] = set()
        self.current = -1
        self._graph: TopoGraph | None = None

    def update(self, frame: MapperFrame) -> None:
        desc = scan_context(frame.points, self.params)
        sim = self.store.similarity(desc)
        best = int(np.argmax(sim)) if len(sim) else -1
        if best >= 0 and sim[best] >= self.params.threshold:
            node = best
        else:
            self.store.add(desc)
            self.t.append(frame.timestamp)
            self.where.append(np.asarray(frame.pose[:3], float).copy())
            node = self.store.n - 1
        if self.current >= 0 and node != self.current:
            self.edges.add((min(node, self.current), max(node, self.current)))
        if node != self.current:
            self._graph = None
        self.current = node

    def graph(self) -> TopoGraph:
        if self._graph is None:
            n = self.store.n
            e = np.array(sorted(self.edges), np.int64).reshape(-1, 2)
            pos = np.array(self.where, float).reshape(-1, 3)
            self._graph = TopoGraph(tuple(range(n)), pos, np.array(self.t, float), e, np.full(len(e), np.nan),
                                    "estimate", (), (), {"method": self.name, "positions": "poses at creation (display only)"})
        return self._graph
