"""The topological graph: vertices with positions (and anchor timestamps), undirected edges."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Hashable, Iterable, Literal

import numpy as np

from .errors import InputError

#: vertex coordinates beyond this (metres) are refused: no indoor map is that large, and the grid
#: arithmetic of the metrics must never see such numbers
MAX_COORDINATE = 1e7

Frame = Literal["estimate", "ground_truth"]


@dataclass(frozen=True, eq=False)
class TopoGraph:
    """A graph of locations.

    ids: (N,) vertex ids (int or str), unique.
    positions: (N, 3) metres, in the frame the method used (`frame="estimate"`), or already in the
        ground-truth frame (`frame="ground_truth"`: e.g. a method run on ground-truth poses).
    anchor_times: (N,) seconds, the time of the pose each vertex was anchored to; NaN where absent.
    edges: (M, 2) int indices into the vertex arrays, undirected, unique, no self-loops
        (duplicates and self-loops are dropped on construction and counted in `meta`).
    weights: (M,) optional edge weights; NaN where absent.
    vertex_attrs / edge_attrs: free per-vertex / per-edge attributes (JSON-serialisable dicts).
    """

    ids: tuple
    positions: np.ndarray
    anchor_times: np.ndarray
    edges: np.ndarray
    weights: np.ndarray
    frame: Frame = "estimate"
    vertex_attrs: tuple = ()
    edge_attrs: tuple = ()
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        src = self.meta.get("source", "")
        where = f"{src}: " if src else ""
        ids = tuple(self.ids)
        n = len(ids)
        pos = np.asarray(self.positions, dtype=np.float64).reshape(-1, 3) if n else np.zeros((0, 3))
        if len(pos) != n:
            raise InputError(f"{where}{n} vertex ids but {len(pos)} positions")
        if n and not np.all(np.isfinite(pos)):
            bad = ids[int(np.argmax(~np.all(np.isfinite(pos), axis=1)))]
            raise InputError(f"{where}vertex {bad!r} has a NaN or infinite position")
        if n and np.abs(pos).max() > MAX_COORDINATE:
            bad = ids[int(np.argmax(np.abs(pos).max(axis=1)))]
            raise InputError(f"{where}vertex {bad!r} lies {np.abs(pos).max():.3g} m from the origin "
                             f"(positions beyond {MAX_COORDINATE:.0e} m are refused: a unit or parsing error)")
        t = np.asarray(self.anchor_times, dtype=np.float64).reshape(-1) if n else np.zeros(0)
        if len(t) == 0 and n:
            t = np.full(n, np.nan)
        if len(t) != n:
            raise InputError(f"{where}{n} vertices but {len(t)} anchor times")
        if len(set(ids)) != n:
            seen: set = set()
            dup = next(i for i in ids if i in seen or seen.add(i))  # type: ignore[func-returns-value]
            raise InputError(f"{where}duplicate vertex id {dup!r}")
        e = np.asarray(self.edges, dtype=np.int64).reshape(-1, 2) if len(self.edges) else np.zeros((0, 2), np.int64)
        w = np.asarray(self.weights, dtype=np.float64).reshape(-1) if len(self.weights) else np.full(len(e), np.nan)
        if len(w) != len(e):
            raise InputError(f"{where}{len(e)} edges but {len(w)} weights")
        if len(e) and (e.min() < 0 or e.max() >= n):
            raise InputError(f"{where}edge refers to a vertex index outside 0..{n - 1}")
        if self.frame not in ("estimate", "ground_truth"):
            raise InputError(f"{where}frame must be 'estimate' or 'ground_truth', got {self.frame!r}")
        vattrs = tuple(self.vertex_attrs) if self.vertex_attrs else tuple({} for _ in range(n))
        eattrs = tuple(self.edge_attrs) if self.edge_attrs else tuple({} for _ in range(len(e)))
        if len(vattrs) != n or len(eattrs) != len(e):
            raise InputError(f"{where}attribute lists do not match vertex / edge counts")
        # undirected, unique, no self-loops
        lo, hi = np.minimum(e[:, 0], e[:, 1]), np.maximum(e[:, 0], e[:, 1])
        keep = lo != hi
        meta = dict(self.meta)
        if not np.all(keep):
            meta["dropped_self_loops"] = int(np.sum(~keep))
        key = lo * max(n, 1) + hi
        _, first = np.unique(np.where(keep, key, -1), return_index=True)
        first = np.sort(first[keep[first]])
        if len(first) != int(keep.sum()):
            meta["dropped_duplicate_edges"] = int(keep.sum()) - len(first)
        e = np.column_stack([lo[first], hi[first]]).astype(np.int64) if len(first) else np.zeros((0, 2), np.int64)
        w = w[first]
        eattrs = tuple(eattrs[i] for i in first)
        for a in (pos, t, e, w):
            a.setflags(write=False)
        object.__setattr__(self, "ids", ids)
        object.__setattr__(self, "positions", pos)
        object.__setattr__(self, "anchor_times", t)
        object.__setattr__(self, "edges", e)
        object.__setattr__(self, "weights", w)
        object.__setattr__(self, "vertex_attrs", vattrs)
        object.__setattr__(self, "edge_attrs", eattrs)
        object.__setattr__(self, "meta", meta)

    # --- construction -----------------------------------------------------------------------
    @classmethod
    def from_lists(
        cls,
        vertices: Iterable[tuple[Hashable, Iterable[float]]] | Iterable[dict],
        edges: Iterable[tuple[Hashable, Hashable]] = (),
        *,
        frame: Frame = "estimate",
        meta: dict | None = None,
    ) -> "TopoGraph":
        """Build from (id, (x, y[, z])) pairs or dicts {id, position, t?, attributes?}, and id pairs."""
        ids, pos, times, attrs = [], [], [], []
        for v in vertices:
            if isinstance(v, dict):
                ids.append(v["id"])
                p = list(v["position"])
                times.append(v.get("t", math.nan))
                attrs.append(dict(v.get("attributes", {})))
            else:
                ids.append(v[0])
                p = list(v[1])
                times.append(math.nan)
                attrs.append({})
            pos.append(p + [0.0] * (3 - len(p)))
        index = {vid: i for i, vid in enumerate(ids)}
        e, w = [], []
        for item in edges:
            u, v = item[0], item[1]
            if u not in index or v not in index:
                missing = u if u not in index else v
                src = (meta or {}).get("source", "")
                raise InputError(f"{src + ': ' if src else ''}edge ({u!r}, {v!r}) refers to unknown vertex {missing!r}")
            e.append((index[u], index[v]))
            w.append(float(item[2]) if len(item) > 2 and item[2] is not None else math.nan)
        return cls(tuple(ids), np.array(pos, float).reshape(-1, 3), np.array(times, float), np.array(e, np.int64).reshape(-1, 2),
                   np.array(w, float), frame, tuple(attrs), (), dict(meta or {}))

    # --- basic queries ----------------------------------------------------------------------
    @property
    def num_vertices(self) -> int:
        return len(self.ids)

    @property
    def num_edges(self) -> int:
        return len(self.edges)

    def has_anchor_times(self) -> bool:
        return bool(self.num_vertices) and bool(np.all(np.isfinite(self.anchor_times)))

    def index_of(self, vid: Hashable) -> int:
        try:
            return self.ids.index(vid)
        except ValueError:
            raise InputError(f"no vertex with id {vid!r}") from None

    def replace(self, **changes: Any) -> "TopoGraph":
        fields = dict(ids=self.ids, positions=self.positions, anchor_times=self.anchor_times, edges=self.edges,
                      weights=self.weights, frame=self.frame, vertex_attrs=self.vertex_attrs,
                      edge_attrs=self.edge_attrs, meta=self.meta)
        fields.update(changes)
        return TopoGraph(**fields)

    def subgraph(self, keep: np.ndarray) -> "TopoGraph":
        """The graph induced on vertices where the boolean (N,) `keep` is true."""
        keep = np.asarray(keep, dtype=bool)
        new_index = np.full(self.num_vertices, -1, np.int64)
        new_index[keep] = np.arange(int(keep.sum()))
        ekeep = keep[self.edges[:, 0]] & keep[self.edges[:, 1]] if self.num_edges else np.zeros(0, bool)
        sel = np.flatnonzero(keep)
        meta = {k: v for k, v in self.meta.items() if not k.startswith("dropped_")}
        return TopoGraph(
            tuple(self.ids[i] for i in sel), self.positions[sel], self.anchor_times[sel],
            new_index[self.edges[ekeep]], self.weights[ekeep], self.frame,
            tuple(self.vertex_attrs[i] for i in sel), tuple(a for a, k in zip(self.edge_attrs, ekeep) if k), meta,
        )

    # --- networkx ---------------------------------------------------------------------------
    def to_networkx(self):
        """An undirected networkx.Graph with node attributes x, y, z, t (if set) and the free attributes."""
        import networkx as nx

        g = nx.Graph(**{k: v for k, v in self.meta.items() if isinstance(v, (str, int, float, bool))})
        g.graph["frame"] = self.frame
        for i, vid in enumerate(self.ids):
            a = dict(self.vertex_attrs[i])
            x, y, z = self.positions[i]
            a.update(x=float(x), y=float(y), z=float(z))
            if math.isfinite(self.anchor_times[i]):
                a["t"] = float(self.anchor_times[i])
            g.add_node(vid, **a)
        for k, (u, v) in enumerate(self.edges):
            a = dict(self.edge_attrs[k])
            if math.isfinite(self.weights[k]):
                a["weight"] = float(self.weights[k])
            g.add_edge(self.ids[u], self.ids[v], **a)
        return g

    @classmethod
    def from_networkx(cls, g, *, frame: Frame | None = None, source: str = "") -> "TopoGraph":
        """From a networkx graph whose nodes carry x, y[, z][, t] (or a 'pos' sequence)."""
        ids, pos, times, attrs = [], [], [], []
        where = f"{source}: " if source else ""
        for vid, data in g.nodes(data=True):
            data = dict(data)
            if "x" in data and "y" in data:
                p = [data.pop("x"), data.pop("y"), data.pop("z", 0.0)]
            elif "pos" in data:
                p = list(data.pop("pos"))
                p = p + [0.0] * (3 - len(p))
            elif "position" in data:
                p = list(data.pop("position"))
                p = p + [0.0] * (3 - len(p))
            else:
                raise InputError(f"{where}vertex {vid!r} has no position (attributes x, y[, z])")
            try:
                pos.append([float(c) for c in p[:3]])
            except (TypeError, ValueError, OverflowError):
                raise InputError(f"{where}vertex {vid!r} has a non-numeric position {p!r}") from None
            t = data.pop("t", None)
            try:
                times.append(math.nan if t is None else float(t))
            except (TypeError, ValueError, OverflowError):
                raise InputError(f"{where}vertex {vid!r} has a non-numeric anchor time {t!r}") from None
            ids.append(vid)
            attrs.append(data)
        index = {vid: i for i, vid in enumerate(ids)}
        e, w, eattrs = [], [], []
        for u, v, data in g.edges(data=True):
            data = dict(data)
            e.append((index[u], index[v]))
            wt = data.pop("weight", None)
            w.append(math.nan if wt is None else float(wt))
            eattrs.append(data)
        meta = {k: v for k, v in g.graph.items() if k != "frame"}
        if source:
            meta["source"] = source
        fr = frame or g.graph.get("frame", "estimate")
        return cls(tuple(ids), np.array(pos, float).reshape(-1, 3), np.array(times, float),
                   np.array(e, np.int64).reshape(-1, 2), np.array(w, float), fr, tuple(attrs), tuple(eattrs), meta)
