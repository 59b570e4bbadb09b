"""Draw a graph on its map: components coloured, edges crossing obstacles in red, uncovered free
space shaded, failed navigation pairs marked (the paper's Figure 20 style)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ._io import temp_file
from .errors import TopoevalError
from .result import EvalResult


def draw_result(result: EvalResult, occupancy_map, ax=None, *, title: str | None = None, max_failed: int = 200):
    """Draw on a matplotlib axis (a new figure when None); returns the axis."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    if ax is None:
        _, ax = plt.subplots(figsize=(8, 8 * occupancy_map.height / max(occupancy_map.width, 1)))
    d = result.details
    grid = occupancy_map.grid
    rgb = np.ones(grid.shape + (3,))
    rgb[grid == 1] = 0.1
    rgb[grid == 2] = 0.75
    uncovered = d["region_mask"] & ~d["covered"]
    rgb[uncovered] = (1.0, 0.85, 0.6)
    x0, x1, y0, y1 = occupancy_map.extent()
    ax.imshow(rgb, origin="lower", extent=(x0, x1, y0, y1), interpolation="nearest")
    pos = d["positions"]
    g = d["graph"]
    comp = d["component"]
    cmap = plt.get_cmap("tab10")
    colors = np.array([cmap(c % 10) for c in comp]) if len(comp) else np.zeros((0, 4))
    if g.num_edges:
        segs = np.stack([pos[g.edges[:, 0]], pos[g.edges[:, 1]]], axis=1)
        blocked = d["edge_blocked"]
        ok = LineCollection(segs[~blocked], colors=colors[g.edges[~blocked, 0]], linewidths=1.0)
        bad = LineCollection(segs[blocked], colors="red", linewidths=1.8)
        ax.add_collection(ok)
        ax.add_collection(bad)
    if len(pos):
        ax.scatter(pos[:, 0], pos[:, 1], s=8, c=colors, zorder=3)
    nav = d["nav"]
    pairs = d["pairs"]
    failed = np.flatnonzero(~nav.success)[:max_failed]
    if len(failed):
        ax.scatter(pairs.starts[failed, 0], pairs.starts[failed, 1], marker="x", s=14, c="crimson", zorder=4,
                   label=f"failed start ({int((~nav.success).sum())} pairs)")
        ax.scatter(pairs.goals[failed, 0], pairs.goals[failed, 1], marker="+", s=18, c="purple", zorder=4,
                   label="failed goal")
        ax.legend(loc="upper right", fontsize=7)
    v = result.values
    ax.set_title(_plain(title) if title else (f"components {v['components']}  coverage {v['coverage']:.2f}  "
                           f"P_obstacle {v['p_obstacle']:.2f}  success {v['success']:.2f}  SPL {v['spl']:.2f}"),
                 fontsize=9)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    return ax


def save_figure(fig, path: str | os.PathLike, dpi: int = 150) -> Path:
    """Save a figure atomically; the format follows the suffix (png, svg, pdf)."""
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower()
    if fmt not in ("png", "svg", "pdf"):
        raise TopoevalError(f"{path}: figure must end in .png, .svg or .pdf")
    try:
        tmp = temp_file(path, suffix=f".{fmt}")
    except OSError as err:
        raise TopoevalError(f"{path}: cannot write: {err.strerror or err}") from None
    try:
        fig.savefig(tmp, format=fmt, dpi=dpi, bbox_inches="tight")
        os.replace(tmp, path)
    except OSError as err:
        raise TopoevalError(f"{path}: cannot write: {err.strerror or err}") from None
    finally:
        tmp.unlink(missing_ok=True)
    return path


def _plain(text: str) -> str:
    """A label shown as written: '$' would start matplotlib's mathtext (and a bad formula fails the figure)."""
    return text.replace("$", r"\$")


def plot_result(result: EvalResult, occupancy_map, path: str | os.PathLike, *, title: str | None = None) -> Path:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    ax = draw_result(result, occupancy_map, title=title)
    try:
        return save_figure(ax.figure, path)
    finally:
        plt.close(ax.figure)
