"""Draw a graph on its map: components coloured, edges crossing obstacles in red, uncovered free
space shaded, the ground-truth trajectory, a sample of the failed navigation pairs (the paper's
Figure 20 style), and a legend entry for every colour."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ._io import temp_file
from .errors import TopoevalError
from .result import EvalResult

#: map cell colours: free, obstacle, unknown, free but not covered by the main component
FREE, OBSTACLE, UNKNOWN, UNCOVERED = (1.0, 1.0, 1.0), (0.1, 0.1, 0.1), (0.75, 0.75, 0.75), (1.0, 0.8, 0.5)
MAIN = "#1f77b4"
#: other counted components cycle through these; outlier fragments are grey
OTHERS = ("#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#bcbd22", "#17becf")
OUTLIER = "#7f7f7f"
CROSSING = "red"
TRAJECTORY = "black"
#: at most this many failed pairs are marked; the legend gives the total
MAX_FAILED = 30


def component_colours(labels: np.ndarray, counted: int) -> np.ndarray:
    """(N,) colour strings: the main component (label 0), the other counted ones (labels below
    `counted`, ranked by size), and the outlier fragments."""
    out = np.empty(len(labels), dtype=object)
    for i, c in enumerate(labels):
        out[i] = MAIN if c == 0 and counted > 0 else (OTHERS[(c - 1) % len(OTHERS)] if c < counted else OUTLIER)
    return out


def failed_sample(success: np.ndarray, limit: int) -> np.ndarray:
    """Indices of at most `limit` failed pairs, evenly spread over them (deterministic)."""
    failed = np.flatnonzero(~np.asarray(success, bool))
    if len(failed) <= limit:
        return failed
    return failed[np.linspace(0, len(failed) - 1, limit).round().astype(int)]


def draw_result(result: EvalResult, occupancy_map, ax=None, *, title: str | None = None, trajectory=None,
                max_failed: int = MAX_FAILED):
    """Draw on a matplotlib axis (a new figure when None); returns the axis.

    trajectory: the ground-truth trajectory (a `Trajectory` or an (N, 2+) array), drawn dashed.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    if ax is None:
        _, ax = plt.subplots(figsize=(8, 8 * occupancy_map.height / max(occupancy_map.width, 1) + 1.2))
    d = result.details
    grid = occupancy_map.grid
    rgb = np.empty(grid.shape + (3,))
    rgb[:] = FREE
    rgb[grid == 1] = OBSTACLE
    rgb[grid == 2] = UNKNOWN
    uncovered = d["region_mask"] & ~d["covered"]
    rgb[uncovered] = UNCOVERED
    x0, x1, y0, y1 = occupancy_map.extent()
    ax.imshow(rgb, origin="lower", extent=(x0, x1, y0, y1), interpolation="nearest")
    handles = [Patch(fc=FREE, ec="0.5", label="free"), Patch(fc=OBSTACLE, label="obstacle"),
               Patch(fc=UNKNOWN, label="unknown"), Patch(fc=UNCOVERED, label="free, not covered")]

    pos = d["positions"]
    g = d["graph"]
    counted = int(result.values.get("components", 0))
    colours = component_colours(np.asarray(d["component"]), counted)
    dense = len(pos) > 300
    lw, vs = (0.5, 3) if dense else (1.0, 8)
    if trajectory is not None:
        xy = np.asarray(getattr(trajectory, "positions", trajectory), float)[:, :2]
        ax.plot(xy[:, 0], xy[:, 1], ls="--", lw=1.1, color=TRAJECTORY, alpha=0.75, zorder=2)
        handles.append(Line2D([], [], ls="--", color=TRAJECTORY, label="ground-truth trajectory"))
    blocked = np.asarray(d["edge_blocked"], bool)
    if g.num_edges:
        segs = np.stack([pos[g.edges[:, 0]], pos[g.edges[:, 1]]], axis=1)
        ax.add_collection(LineCollection(segs[~blocked], colors=list(colours[g.edges[~blocked, 0]]), linewidths=lw,
                                         zorder=3))
        ax.add_collection(LineCollection(segs[blocked], colors=CROSSING, linewidths=lw + 0.8, zorder=4))
    if len(pos):
        ax.scatter(pos[:, 0], pos[:, 1], s=vs, c=list(colours), zorder=5, linewidths=0)
    others = len(set(int(c) for c in np.asarray(d["component"]) if 0 < c < counted))
    outliers = int(np.sum(np.asarray(d["component"]) >= counted)) if counted or len(pos) else 0
    if counted:
        handles.append(Line2D([], [], color=MAIN, marker="o", ms=4, label="main component"))
    if others:
        handles.append(Line2D([], [], color=OTHERS[0], marker="o", ms=4,
                              label=f"other components ({others}, one colour each)"))
    if outliers:
        handles.append(Line2D([], [], color=OUTLIER, marker="o", ms=4, label=f"outlier fragments ({outliers} {'vertex' if outliers == 1 else 'vertices'})"))
    if blocked.any():
        handles.append(Line2D([], [], color=CROSSING, lw=2, label=f"edge crossing an obstacle ({int(blocked.sum())})"))

    nav = d["nav"]
    pairs = d["pairs"]
    n_failed = int((~np.asarray(nav.success, bool)).sum())
    shown = failed_sample(nav.success, max_failed)
    if len(shown):
        ax.scatter(pairs.starts[shown, 0], pairs.starts[shown, 1], marker="x", s=22, c="crimson", zorder=6, linewidths=1.2)
        ax.scatter(pairs.goals[shown, 0], pairs.goals[shown, 1], marker="+", s=30, c="purple", zorder=6, linewidths=1.2)
        of = f"{len(shown)} of {n_failed} shown" if len(shown) < n_failed else f"all {n_failed}"
        handles.append(Line2D([], [], ls="", marker="x", color="crimson", label=f"failed pair: start ({of})"))
        handles.append(Line2D([], [], ls="", marker="+", color="purple", label="failed pair: goal"))
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=3, fontsize=8, frameon=False)
    v = result.values
    heading = _plain(title) + "\n" if title else ""
    ax.set_title(heading + f"components {v['components']}   coverage {v['coverage']:.2f}   P_obstacle "
                 f"{v['p_obstacle']:.2f}   success {v['success']:.2f}   SPL {v['spl']:.2f}", fontsize=10)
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


def plot_result(result: EvalResult, occupancy_map, path: str | os.PathLike, *, title: str | None = None,
                trajectory=None) -> Path:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    ax = draw_result(result, occupancy_map, title=title, trajectory=trajectory)
    try:
        return save_figure(ax.figure, path)
    finally:
        plt.close(ax.figure)
