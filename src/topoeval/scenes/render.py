"""Top-view pictures of a scene's ground truth (matplotlib, imported late)."""

from __future__ import annotations

import io
import os

import numpy as np

from .._io import atomic_write_bytes
from ..maps import FREE, OCCUPIED, OccupancyMap
from ..trajectory import Trajectory


def top_view(m: OccupancyMap, trajectory: Trajectory | None, path: str | os.PathLike, *, title: str = "",
             rooms=(), dpi: int = 120) -> None:
    """Write a PNG of the map (free white, occupied dark, unknown grey) with the trajectory and room names."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    rgb = np.full(m.grid.shape + (3,), 0.75)
    rgb[m.grid == FREE] = 1.0
    rgb[m.grid == OCCUPIED] = 0.15
    x0, x1, y0, y1 = m.extent()
    fig, ax = plt.subplots(figsize=(max(4.0, (x1 - x0) / 2.5), max(3.0, (y1 - y0) / 2.5)))
    ax.imshow(rgb, origin="lower", extent=(x0, x1, y0, y1), interpolation="nearest")
    if trajectory is not None and len(trajectory):
        p = trajectory.positions
        ax.plot(p[:, 0], p[:, 1], "-", color="tab:red", lw=0.8)
        ax.plot(p[0, 0], p[0, 1], "o", color="tab:green", ms=5)
    for r in rooms:
        cx, cy = r.centroid
        ax.text(cx, cy, r.name, fontsize=6, ha="center", va="center", color="tab:blue")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)
    ax.set_aspect("equal")
    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
