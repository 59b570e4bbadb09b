"""From a one-pixel-wide skeleton image to a graph: junctions and ends as vertices, branches as edges.

`trace_skeleton` (compiled) finds the node pixels (not exactly two skeleton neighbours), clusters
touching ones, and walks every branch between them; closed loops without a node get one.
`simplify` then prunes short spurs, joins branches through degree-2 vertices and splits a joined
branch again only where its straight chord would leave the skeleton's clearance.
"""

from __future__ import annotations

import numba
import numpy as np

_DR = np.array([-1, -1, -1, 0, 0, 1, 1, 1], np.int64)
_DC = np.array([-1, 0, 1, -1, 1, -1, 0, 1], np.int64)


@numba.njit(cache=True, nogil=True)
def _find(parent, i):  # pragma: no cover - compiled
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@numba.njit(cache=True, nogil=True)
def trace_skeleton(skel, pix):  # pragma: no cover - compiled
    """Trace the skeleton `skel` (H, W) uint8, whose pixels are the linear indices `pix` (sorted).

    Returns (cluster_of_pixel (P,) int64 with -1 for branch pixels, n_clusters, ends (B, 2) cluster
    ids, ptr (B + 1,), path (ptr[-1],) linear pixel indices of each branch from end 0 to end 1).
    """
    h, w = skel.shape
    n = pix.shape[0]
    index = np.full(h * w, -1, np.int64) if n > 0 else np.full(1, -1, np.int64)
    for i in range(n):
        index[pix[i]] = i
    deg = np.zeros(n, np.int64)
    for i in range(n):
        r, c = pix[i] // w, pix[i] % w
        for k in range(8):
            rr, cc = r + _DR[k], c + _DC[k]
            if 0 <= rr < h and 0 <= cc < w and skel[rr, cc]:
                deg[i] += 1
    # clusters of touching node pixels
    parent = np.arange(n)
    for i in range(n):
        if deg[i] == 2:
            continue
        r, c = pix[i] // w, pix[i] % w
        for k in range(8):
            rr, cc = r + _DR[k], c + _DC[k]
            if 0 <= rr < h and 0 <= cc < w and skel[rr, cc]:
                j = index[rr * w + cc]
                if deg[j] != 2:
                    a, b = _find(parent, i), _find(parent, j)
                    if a != b:
                        parent[max(a, b)] = min(a, b)
    cluster = np.full(n, -1, np.int64)
    root_id = np.full(n, -1, np.int64)
    n_clusters = 0
    for i in range(n):
        if deg[i] != 2:
            root = _find(parent, i)
            if root_id[root] < 0:
                root_id[root] = n_clusters
                n_clusters += 1
            cluster[i] = root_id[root]
    cap_b = 8 * n + 8
    ends = np.empty((cap_b, 2), np.int64)
    ptr = np.zeros(cap_b + 1, np.int64)
    path = np.empty(3 * n + 2 * cap_b + 8, np.int64)
    visited = np.zeros(n, np.bool_)
    nb = 0
    np_ = 0
    for pass_ in range(2):
        for i in range(n):
            if pass_ == 0 and cluster[i] < 0:
                continue
            if pass_ == 1:
                # a closed loop of branch pixels: its first unvisited pixel becomes a node
                if cluster[i] >= 0 or visited[i]:
                    continue
                cluster[i] = n_clusters
                n_clusters += 1
            r, c = pix[i] // w, pix[i] % w
            for k in range(8):
                rr, cc = r + _DR[k], c + _DC[k]
                if not (0 <= rr < h and 0 <= cc < w and skel[rr, cc]):
                    continue
                j = index[rr * w + cc]
                if cluster[j] >= 0:
                    # two node pixels of different clusters touching: a branch of one step
                    if cluster[j] != cluster[i] and pix[i] < pix[j]:
                        ends[nb, 0], ends[nb, 1] = cluster[i], cluster[j]
                        path[np_], path[np_ + 1] = pix[i], pix[j]
                        np_ += 2
                        nb += 1
                        ptr[nb] = np_
                    continue
                if visited[j]:
                    continue
                path[np_] = pix[i]
                np_ += 1
                prev, cur = i, j
                end = -1
                while True:
                    visited[cur] = True
                    path[np_] = pix[cur]
                    np_ += 1
                    cr, cc2 = pix[cur] // w, pix[cur] % w
                    nxt = -1
                    for kk in range(8):
                        r2, c2 = cr + _DR[kk], cc2 + _DC[kk]
                        if 0 <= r2 < h and 0 <= c2 < w and skel[r2, c2]:
                            m = index[r2 * w + c2]
                            if m == prev:
                                continue
                            if cluster[m] >= 0:
                                if nxt < 0 or cluster[nxt] < 0:
                                    nxt = m
                            elif not visited[m] and nxt < 0:
                                nxt = m
                    if nxt < 0:
                        # ran into a pixel already traced (thinning leftovers): end on a new node here
                        cluster[cur] = n_clusters
                        n_clusters += 1
                        end = cluster[cur]
                        break
                    if cluster[nxt] >= 0:
                        end = cluster[nxt]
                        path[np_] = pix[nxt]
                        np_ += 1
                        break
                    prev, cur = cur, nxt
                ends[nb, 0], ends[nb, 1] = cluster[i], end
                nb += 1
                ptr[nb] = np_
    cluster_of_pixel = cluster
    return cluster_of_pixel, n_clusters, ends[:nb].copy(), ptr[:nb + 1].copy(), path[:np_].copy()


def _path_length(rc: np.ndarray) -> float:
    return float(np.sum(np.hypot(*np.diff(rc, axis=0).T))) if len(rc) > 1 else 0.0


def _split_points(rc: np.ndarray, tol: np.ndarray) -> list[int]:
    """Indices of the path pixels kept so that each chord stays within `tol` of the path it replaces
    (Douglas-Peucker with a tolerance per pixel); the ends are always kept."""
    keep = [0, len(rc) - 1]
    stack = [(0, len(rc) - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        p, q = rc[a].astype(float), rc[b].astype(float)
        seg = rc[a + 1:b].astype(float)
        d = q - p
        L = float(np.hypot(*d))
        if L < 1e-9:
            dist = np.hypot(*(seg - p).T)
        else:
            dist = np.abs(d[0] * (seg[:, 1] - p[1]) - d[1] * (seg[:, 0] - p[0])) / L
        excess = dist - tol[a + 1:b]
        k = int(np.argmax(excess))
        if excess[k] > 0:
            m = a + 1 + k
            keep.append(m)
            stack.append((a, m))
            stack.append((m, b))
    return sorted(set(keep))


def simplify(ends: np.ndarray, ptr: np.ndarray, path: np.ndarray, width: int, clearance: np.ndarray, *,
             min_branch: float, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
    """The graph of a traced skeleton: (vertex pixels (V,) linear indices, edges (E, 2) into them).

    min_branch: spurs (branches ending at a free end) shorter than this many pixels are pruned,
    as are isolated pieces shorter than it. tolerance: a chord may stray from its skeleton path by
    this fraction of the clearance (in pixels, `clearance` flat per pixel) before it is split.
    Vertices of degree 2 are removed otherwise (loops keep enough of them to stay loops).
    """
    nb = len(ends)
    if nb == 0:
        return np.zeros(0, np.int64), np.zeros((0, 2), np.int64)
    paths = [path[ptr[i]:ptr[i + 1]] for i in range(nb)]
    rcs = [np.column_stack([p // width, p % width]) for p in paths]
    length = np.array([_path_length(rc) for rc in rcs])
    alive = np.ones(nb, bool)
    ends = ends.copy()
    n_nodes = int(ends.max()) + 1
    # drop tiny self-loops (corner artefacts of thinning), then prune spurs twice
    alive &= ~((ends[:, 0] == ends[:, 1]) & (length < 2 * min_branch))
    for _ in range(2):
        deg = np.bincount(ends[alive].ravel(), minlength=n_nodes)
        d0, d1 = deg[ends[:, 0]], deg[ends[:, 1]]
        spur = alive & (length < min_branch) & (((d0 == 1) & (d1 >= 3)) | ((d1 == 1) & (d0 >= 3)) | ((d0 == 1) & (d1 == 1)))
        if not spur.any():
            break
        alive &= ~spur
    # junctions joined by a branch shorter than min_branch are one junction
    parent = np.arange(n_nodes)
    short = np.flatnonzero(alive & (length < min_branch) & (ends[:, 0] != ends[:, 1]))
    for b in short:
        a, c = int(ends[b, 0]), int(ends[b, 1])
        while parent[a] != a:
            a = parent[a]
        while parent[c] != c:
            c = parent[c]
        if a != c:
            parent[max(a, c)] = min(a, c)
    if len(short):
        root = parent.copy()
        for _ in range(64):
            nxt = root[root]
            if np.array_equal(nxt, root):
                break
            root = nxt
        ends = root[ends]
        alive &= ~((ends[:, 0] == ends[:, 1]) & (length < 2 * min_branch))
    # join branches through degree-2 nodes into chains between the other nodes
    live = np.flatnonzero(alive)
    incident: dict[int, list[int]] = {}
    for b in live:
        incident.setdefault(int(ends[b, 0]), []).append(int(b))
        incident.setdefault(int(ends[b, 1]), []).append(int(b))
    keeper = {v for v, bs in incident.items() if len(bs) != 2}
    used = np.zeros(nb, bool)
    chains: list[np.ndarray] = []
    # each node is one pixel (the first path end found on it), so chains meeting there share a vertex
    rep: dict[int, int] = {}
    for b in live:
        rep.setdefault(int(ends[b, 0]), int(paths[b][0]))
        rep.setdefault(int(ends[b, 1]), int(paths[b][-1]))

    def walk(start: int, b: int) -> np.ndarray:
        parts = []
        v = start
        while True:
            used[b] = True
            seq = paths[b] if ends[b, 0] == v else paths[b][::-1]
            parts.append(seq if not parts else seq[1:])
            v = int(ends[b, 1] if ends[b, 0] == v else ends[b, 0])
            if v in keeper or v == start:
                break
            nxt = [x for x in incident[v] if not used[x]]
            if not nxt:
                break
            b = nxt[0]
        chain = np.concatenate(parts)
        chain[0], chain[-1] = rep[start], rep[v]
        return chain

    for v in sorted(keeper):
        for b in incident[v]:
            if not used[b]:
                chains.append(walk(v, b))
    for b in live:  # loops made only of degree-2 nodes
        if not used[b]:
            v = int(ends[b, 0])
            keeper.add(v)
            chains.append(walk(v, int(b)))
    flat_clear = clearance.ravel()
    verts: dict[int, int] = {}
    edges = []
    for ch in chains:
        rc = np.column_stack([ch // width, ch % width])
        tol = np.maximum(tolerance * flat_clear[ch], 1.0)
        keep = _split_points(rc, tol)
        if ch[0] == ch[-1] and len(keep) < 4:
            # a loop needs at least two more vertices to stay a loop
            k = len(ch)
            keep = sorted(set(keep) | {k // 3, (2 * k) // 3})
        ids = [verts.setdefault(int(ch[i]), len(verts)) for i in keep]
        edges.extend((ids[i], ids[i + 1]) for i in range(len(ids) - 1) if ids[i] != ids[i + 1])
    vpix = np.fromiter(verts.keys(), np.int64, len(verts))
    e = np.array(edges, np.int64).reshape(-1, 2)
    return vpix, e
