"""Everything a benchmark run hands back: tables (CSV, Markdown, LaTeX), figures, an HTML report."""

from __future__ import annotations

import contextlib
import io
import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from .._io import atomic_write_bytes, atomic_write_text
from ..result import METRICS
from .aggregate import TABLE_METRICS, md, scene_table_text, summary, summary_csv, summary_latex, summary_markdown
from .report_html import report_html

HEIGHT_METRICS = ("components", "coverage", "p_obstacle", "success")


def height_curves(records: list[dict]) -> dict[tuple[str, str], dict[str, list[tuple[float, float]]]]:
    """Mean over scenes of each metric against the height threshold, per (method, condition)."""
    acc: dict = defaultdict(lambda: defaultdict(lambda: defaultdict(list)))
    for r in records:
        if r.get("status") != "ok" or not r.get("height_sweep"):
            continue
        for row in r["height_sweep"]:
            h = math.inf if row["threshold"] is None else float(row["threshold"])
            for m in HEIGHT_METRICS:
                acc[(r["method"], r["condition"])][m][h].append(row[m])
    return {k: {m: sorted((h, float(np.mean(v))) for h, v in hs.items()) for m, hs in ms.items()} for k, ms in acc.items()}


@contextlib.contextmanager
def no_mathtext():
    """Matplotlib with mathtext off: names with '$' in them are drawn as they are (a
    `$\\sqrt$` in a method name is not a formula, and an unbalanced '$' is no error)."""
    import matplotlib

    with matplotlib.rc_context({"text.parse_math": False}):
        yield


def _figure_bytes(fig, fmt: str = "png", dpi: int = 110) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi, bbox_inches="tight")
    return buf.getvalue()


def zero_component_points(records: list[dict]) -> set[tuple[str, str, float]]:
    """(method, condition, threshold) where some scene kept no component of the counted size: a
    components value of 0 there means only outlier fragments are left, the worst case."""
    out = set()
    for r in records:
        if r.get("status") != "ok" or not r.get("height_sweep"):
            continue
        for row in r["height_sweep"]:
            if row["components"] == 0:
                out.add((r["method"], r["condition"], math.inf if row["threshold"] is None else float(row["threshold"])))
    return out


def height_figure(curves, zeros: set | None = None) -> bytes | None:
    """The paper's Figure 19: metrics of the 3D graphs against the height threshold."""
    if not curves:
        return None
    import matplotlib

    matplotlib.use("Agg", force=False)
    with no_mathtext():
        return _height_figure(curves, zeros or set())


def _height_figure(curves, zeros) -> bytes:
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    fig, grid = plt.subplots(2, 2, figsize=(10, 7.4))
    axes = grid.ravel()
    for ax, m in zip(axes, HEIGHT_METRICS):
        for i, ((method, cond), ms) in enumerate(curves.items()):  # one colour per curve in every panel
            pts = ms.get(m, [])
            finite = [(h, v) for h, v in pts if np.isfinite(h)]
            line = ax.plot([h for h, _ in finite], [v for _, v in finite], marker="o", ms=3, color=f"C{i % 10}",
                           label=f"{method} ({cond})")[0]
            none = [v for h, v in pts if not np.isfinite(h)]
            if none:
                ax.axhline(none[0], color=line.get_color(), ls=":", lw=1)
            if m == "components":
                bad = [(h, v) for h, v in finite if (method, cond, h) in zeros]
                if bad:
                    ax.plot([h for h, _ in bad], [v for _, v in bad], ls="", marker="o", ms=9, mfc="none",
                            mec="red", mew=1.2)
        ax.set_xlabel("height threshold h [m]")
        unit = METRICS[m].unit
        better = METRICS[m].better
        ax.set_ylabel(f"{METRICS[m].label} [{unit}]" if unit != "count" else f"{METRICS[m].label} (count)")
        ax.set_title(f"{METRICS[m].label} ({better} is better)", fontsize=10)
        ax.grid(alpha=0.3)
    extra = [Line2D([], [], color="0.3", ls=":", label="dotted: no threshold (all vertices)")]
    if zeros:
        extra.append(Line2D([], [], ls="", marker="o", ms=9, mfc="none", mec="red",
                            label="red ring: some scene has only outlier fragments (0 is the worst value)"))
    handles, _ = axes[0].get_legend_handles_labels()
    fig.tight_layout()
    fig.legend(handles=handles + extra, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=2, fontsize=9,
               frameon=False)
    data = _figure_bytes(fig)
    plt.close(fig)
    return data


def write_outputs(records: list[dict], root: str | Path, spec_dict: dict | None = None) -> list[dict]:
    """Write summary.*, tables/, figures/, failures and report.html into the results folder.

    A file that cannot be written (a full disk, a read-only folder) is a TopoevalError naming it.
    """
    root = Path(root)
    rows = summary(records)
    atomic_write_text(root / "summary.csv", summary_csv(rows))
    atomic_write_text(root / "summary.md", summary_markdown(rows))
    atomic_write_text(root / "summary.tex", summary_latex(rows))
    for m in TABLE_METRICS:
        for kind in ("csv", "md", "tex"):
            atomic_write_text(root / "tables" / f"{m}.{kind}", scene_table_text(records, m, kind))
    fig = height_figure(height_curves(records), zero_component_points(records))
    if fig:
        atomic_write_bytes(root / "figures" / "height_thresholds.png", fig)
    overlays = []
    for r in records:
        src = r.get("overlay")
        if r.get("status") != "ok" or not src:
            continue
        try:
            data = Path(src).read_bytes()
        except OSError:  # not drawn (or removed since): the report goes without it
            continue
        atomic_write_bytes(root / "figures" / "overlays" / f"{r['case']}.png", data)
        overlays.append((r, data))
    failed = [r for r in records if r.get("status") != "ok"]
    lines = ["# Failed cases", ""] + [f"- {md(r['case'])}: {md(r.get('stage', '?'))}: {md(r.get('error', ''))}"
                                      for r in failed]
    atomic_write_text(root / "failures.md", "\n".join(lines if failed else ["# Failed cases", "", "none"]) + "\n")
    atomic_write_text(root / "report.html", report_html(rows, records, fig, overlays, failed, spec_dict or {}))
    return rows
