"""A navigation mesh of the free cells: axis-aligned rectangles that share whole edges.

Free cells are merged into rectangles, in one of two ways: "runs", maximal runs along each row,
where a run that spans exactly the same columns as one in the row below extends that rectangle;
or "grown", rectangles grown from the cells farthest from the obstacles first (fewer thin strips
across open floor, more small pieces along jagged walls). Each rectangle's boundary is listed
counter-clockwise (x = col, y = row, as in `_kernels`) with a vertex wherever the cell beyond a
side changes hands, so two rectangles that touch along a side share exactly one edge, listed in
both with opposite directions (`twin`). An edge's neighbour is the rectangle beyond it, or -1 for
blocked cells and the grid's outside. Two free cells that touch only at a corner (a diagonal
pinch) share no edge, so nothing passes there; the pinch point itself is outside free space.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _rectangles(blocked, n_runs):
    h, w = blocked.shape
    label = np.full((h, w), -1, np.int32)
    rects = np.empty((n_runs, 4), np.int64)  # x0, y0, x1, y1
    run_row = np.full(w + 1, -2, np.int64)  # the row of the run last started at this column
    run_id = np.full(w + 1, -1, np.int64)
    n = 0
    for r in range(h):
        c = 0
        while c < w:
            if blocked[r, c]:
                c += 1
                continue
            c0 = c
            while c < w and not blocked[r, c]:
                c += 1
            pid = run_id[c0] if run_row[c0] == r - 1 else -1
            if pid >= 0 and rects[pid, 2] == c:
                rects[pid, 3] = r + 1
                rid = pid
            else:
                rid = n
                rects[n, 0] = c0
                rects[n, 1] = r
                rects[n, 2] = c
                rects[n, 3] = r + 1
                n += 1
            run_row[c0] = r
            run_id[c0] = rid
            for x in range(c0, c):
                label[r, x] = rid
    return label, rects[:n].copy()


@njit(cache=True, inline="always")
def _strip_free(label, blocked, x0, y0, x1, y1):
    """Are the cells [x0, x1) x [y0, y1) all inside the grid, free and not yet in a rectangle?"""
    h, w = blocked.shape
    if x0 < 0 or y0 < 0 or x1 > w or y1 > h:
        return False
    for y in range(y0, y1):
        for x in range(x0, x1):
            if blocked[y, x] or label[y, x] >= 0:
                return False
    return True


@njit(cache=True)
def _grown_rectangles(blocked, order):
    """Rectangles grown from seed cells taken in `order` (the most open first): each grows one
    row or column at a time on each side in turn while the new strip is free and unclaimed."""
    h, w = blocked.shape
    label = np.full((h, w), -1, np.int32)
    rects = np.empty((order.shape[0], 4), np.int64)
    n = 0
    for i in range(order.shape[0]):
        r = order[i] // w
        c = order[i] % w
        if blocked[r, c] or label[r, c] >= 0:
            continue
        x0, y0, x1, y1 = c, r, c + 1, r + 1
        grow = True
        while grow:
            grow = False
            if _strip_free(label, blocked, x1, y0, x1 + 1, y1):
                x1 += 1
                grow = True
            if _strip_free(label, blocked, x0, y1, x1, y1 + 1):
                y1 += 1
                grow = True
            if _strip_free(label, blocked, x0 - 1, y0, x0, y1):
                x0 -= 1
                grow = True
            if _strip_free(label, blocked, x0, y0 - 1, x1, y0):
                y0 -= 1
                grow = True
        for y in range(y0, y1):
            for x in range(x0, x1):
                label[y, x] = n
        rects[n, 0], rects[n, 1], rects[n, 2], rects[n, 3] = x0, y0, x1, y1
        n += 1
    return label, rects[:n].copy()


@njit(cache=True, inline="always")
def _beyond(label, side, x0, y0, x1, y1, i):
    """The label of the i-th cell beyond a side (0 bottom, 1 right, 2 top, 3 left) in CCW order."""
    h, w = label.shape
    if side == 0:
        return label[y0 - 1, x0 + i] if y0 > 0 else -1
    if side == 1:
        return label[y0 + i, x1] if x1 < w else -1
    if side == 2:
        return label[y1, x1 - 1 - i] if y1 < h else -1
    return label[y1 - 1 - i, x0 - 1] if x0 > 0 else -1


@njit(cache=True)
def _boundaries(label, rects, fill, ptr, vx, vy, nbr):
    """Count (fill False) or write (fill True) each rectangle's CCW vertices and edge neighbours."""
    m = rects.shape[0]
    count = np.zeros(m, np.int64)
    for p in range(m):
        x0, y0, x1, y1 = rects[p, 0], rects[p, 1], rects[p, 2], rects[p, 3]
        k = ptr[p] if fill else 0
        for side in range(4):
            n = x1 - x0 if side % 2 == 0 else y1 - y0
            prev = -2
            for i in range(n):
                lab = _beyond(label, side, x0, y0, x1, y1, i)
                if lab != prev:
                    if fill:  # a vertex where the cell beyond changes hands
                        if side == 0:
                            vx[k], vy[k] = x0 + i, y0
                        elif side == 1:
                            vx[k], vy[k] = x1, y0 + i
                        elif side == 2:
                            vx[k], vy[k] = x1 - i, y1
                        else:
                            vx[k], vy[k] = x0, y1 - i
                        nbr[k] = lab
                    k += 1
                    prev = lab
        count[p] = k - (ptr[p] if fill else 0)
    return count


@njit(cache=True)
def _twins(ptr, nbr):
    twin = np.full(nbr.shape[0], -1, np.int64)
    for p in range(ptr.shape[0] - 1):
        for e in range(ptr[p], ptr[p + 1]):
            q = nbr[e]
            if q < 0:
                continue
            for f in range(ptr[q], ptr[q + 1]):
                if nbr[f] == p:
                    twin[e] = f
                    break
    return twin


@njit(cache=True)
def _pendant_forest(ptr, nbr):
    """(P, 3): each rectangle's parent, and its first and last number in a depth-first walk.

    Peeling rectangles with one neighbour left, again and again, leaves the parts of the mesh that
    hang by a single edge: a peeled rectangle's parent is its neighbour at the time (-1 for the
    rest, and for the last of a mesh that is all a tree). A rectangle's subtree is everything that
    hangs from it, numbered from its first number to its last."""
    m = ptr.shape[0] - 1
    deg = np.zeros(m, np.int64)
    for p in range(m):
        for e in range(ptr[p], ptr[p + 1]):
            if nbr[e] >= 0:
                deg[p] += 1
    alive = np.ones(m, np.bool_)
    out = np.full((m, 3), -1, np.int64)
    stack = np.empty(m + 1, np.int64)
    top = 0
    for p in range(m):
        if deg[p] <= 1:
            stack[top] = p
            top += 1
    while top > 0:
        top -= 1
        p = stack[top]
        if not alive[p] or deg[p] > 1:
            continue
        alive[p] = False
        for e in range(ptr[p], ptr[p + 1]):
            q = nbr[e]
            if q >= 0 and alive[q]:
                out[p, 0] = q
                deg[q] -= 1
                if deg[q] == 1:
                    stack[top] = q
                    top += 1
                break
    # children lists, then a depth-first numbering from each rectangle without a parent
    count = np.zeros(m + 1, np.int64)
    for p in range(m):
        if out[p, 0] >= 0:
            count[out[p, 0] + 1] += 1
    for p in range(m):
        count[p + 1] += count[p]
    kids = np.empty(max(count[m], 1), np.int64)
    fill = count[:m].copy()
    for p in range(m):
        if out[p, 0] >= 0:
            kids[fill[out[p, 0]]] = p
            fill[out[p, 0]] += 1
    nxt = np.zeros(m, np.int64)  # the next child to visit
    clock = 0
    for r in range(m):
        if out[r, 0] >= 0:
            continue
        top = 0
        stack[0] = r
        top = 1
        out[r, 1] = clock
        clock += 1
        while top > 0:
            p = stack[top - 1]
            if nxt[p] < count[p + 1] - count[p]:
                c = kids[count[p] + nxt[p]]
                nxt[p] += 1
                out[c, 1] = clock
                clock += 1
                stack[top] = c
                top += 1
            else:
                out[p, 2] = clock - 1
                top -= 1
    return out


class RectMesh:
    """label (H, W) int32: each free cell's rectangle (-1 blocked); rects (P, 4) x0, y0, x1, y1;
    ptr (P + 1) into vx, vy (float64 vertices, CCW) and nbr (the rectangle beyond the edge from
    vertex e to the next one, -1 for none); twin: that edge's index in the neighbour's list; vs:
    each vertex's position along its rectangle's boundary (from (x0, y0), counter-clockwise); degree: each rectangle's number of neighbour edges."""

    def __init__(self, blocked: np.ndarray, method: str = "runs"):
        b = np.ascontiguousarray(blocked != 0)
        free = ~b
        if method == "runs":
            n_runs = int((free[:, :1]).sum() + (free[:, 1:] & ~free[:, :-1]).sum()) if b.size else 0
            self.label, self.rects = _rectangles(b, max(n_runs, 1))
        else:  # seeds farthest from the obstacles first, so that open floor becomes few large rectangles
            from scipy import ndimage

            pad = np.zeros((b.shape[0] + 2, b.shape[1] + 2), bool)
            pad[1:-1, 1:-1] = free
            depth = ndimage.distance_transform_cdt(pad, metric="chessboard")[1:-1, 1:-1]
            order = np.argsort(-depth.ravel(), kind="stable").astype(np.int64)
            self.label, self.rects = _grown_rectangles(b, order)
        m = len(self.rects)
        zero = np.zeros(1, np.int64)
        count = _boundaries(self.label, self.rects, False, np.zeros(m + 1, np.int64), zero.astype(float),
                            zero.astype(float), zero.astype(np.int32))
        self.ptr = np.r_[0, np.cumsum(count)].astype(np.int64)
        n = int(self.ptr[-1])
        self.vx, self.vy, self.nbr = np.empty(n), np.empty(n), np.empty(n, np.int32)
        _boundaries(self.label, self.rects, True, self.ptr, self.vx, self.vy, self.nbr)
        self.twin = _twins(self.ptr, self.nbr)
        # each vertex's position along its rectangle's boundary, counter-clockwise from (x0, y0)
        r = np.repeat(self.rects, count, axis=0).astype(float) if m else np.zeros((0, 4))
        w, h = r[:, 2] - r[:, 0], r[:, 3] - r[:, 1]
        side = np.where(self.vy == r[:, 1], 0, np.where(self.vx == r[:, 2], 1, np.where(self.vy == r[:, 3], 2, 3)))
        side[(self.vx == r[:, 0]) & (self.vy == r[:, 1])] = 0
        self.vs = np.select([side == 0, side == 1, side == 2], [self.vx - r[:, 0], w + self.vy - r[:, 1],
                            w + h + r[:, 2] - self.vx], 2 * w + h + r[:, 3] - self.vy)
        self.tree = _pendant_forest(self.ptr, self.nbr) if m else np.zeros((0, 3), np.int64)
        self.degree = np.add.reduceat((self.nbr >= 0).astype(np.int64), self.ptr[:-1]) if m else np.zeros(0, np.int64)

    @property
    def n_polygons(self) -> int:
        return len(self.rects)

    @property
    def n_vertices(self) -> int:
        return len(self.vx)
