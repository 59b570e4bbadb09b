"""Everything a benchmark run hands back: tables (CSV, Markdown, LaTeX), figures, an HTML report."""

from __future__ import annotations

import base64
import contextlib
import html
import io
import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from .._io import atomic_write_bytes, atomic_write_text
from ..result import METRICS
from .aggregate import TABLE_METRICS, md, scene_table_text, summary, summary_csv, summary_latex, summary_markdown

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


def _figure_bytes(fig, fmt: str = "png", dpi: int = 120) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi, bbox_inches="tight")
    return buf.getvalue()


def height_figure(curves) -> bytes | None:
    """The paper's Figure 19: metrics of the 3D graphs against the height threshold."""
    if not curves:
        return None
    import matplotlib

    matplotlib.use("Agg", force=False)
    with no_mathtext():
        return _height_figure(curves)


def _height_figure(curves) -> bytes:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(HEIGHT_METRICS), figsize=(4 * len(HEIGHT_METRICS), 3.4))
    for ax, m in zip(axes, HEIGHT_METRICS):
        for (method, cond), ms in curves.items():
            pts = ms.get(m, [])
            finite = [(h, v) for h, v in pts if np.isfinite(h)]
            line = ax.plot([h for h, _ in finite], [v for _, v in finite], marker="o", ms=3,
                           label=f"{method} ({cond})")[0]
            none = [v for h, v in pts if not np.isfinite(h)]
            if none:
                ax.axhline(none[0], color=line.get_color(), ls=":", lw=1)
        ax.set_xlabel("height threshold [m] (dotted: none)")
        ax.set_title(METRICS[m].label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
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
    fig = height_figure(height_curves(records))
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
    atomic_write_text(root / "report.html", _html(rows, records, fig, overlays, failed, spec_dict or {}))
    return rows


def _b64(data: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(data).decode()


def _html(rows, records, height_png, overlays, failed, spec) -> str:
    from .aggregate import scene_table

    def table(head, body):
        h = "".join(f"<th>{html.escape(str(c))}</th>" for c in head)
        b = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in body)
        return f"<table><thead><tr>{h}</tr></thead><tbody>{b}</tbody></table>"

    def fmt(x, m):
        return "-" if x is None or not np.isfinite(x) else (f"{x:.2f}" if m == "components" else f"{x:.3f}")

    parts = ["<!doctype html><html><head><meta charset='utf-8'><title>topoeval benchmark</title><style>",
             "body{font-family:sans-serif;margin:2em;max-width:1400px}table{border-collapse:collapse;margin:1em 0}"
             "td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}th{background:#f3f3f3}"
             "td:first-child,th:first-child{text-align:left}.fail{color:#b00}"
             ".grid{display:flex;flex-wrap:wrap;gap:8px}.grid figure{margin:0;width:320px}"
             ".grid img{width:100%}figcaption{font-size:11px}</style></head><body>",
             "<h1>topoeval benchmark</h1>"]
    s = spec.get("spec", {})
    parts.append(f"<p>topoeval {html.escape(str(spec.get('topoeval_version', '')))}; profile "
                 f"{html.escape(str(s.get('profile', '')))}; {len(s.get('scenes', []))} scenes, methods "
                 f"{html.escape(', '.join(s.get('methods', [])))}, conditions {html.escape(', '.join(s.get('conditions', [])))}, "
                 f"seeds {s.get('seeds', [])}.</p>")
    parts.append("<h2>Summary (mean ± std over scenes, [95% bootstrap CI])</h2>")
    head = ["method", "condition", "scenes", "failed"] + [
        METRICS[m].label + (" ↓" if METRICS[m].better == "lower" else " ↑") for m in TABLE_METRICS]
    body = [[r["method"], r["condition"], r["scenes"], r["failed"]] +
            [f"{fmt(r[m].mean, m)} ± {fmt(r[m].std, m)} [{fmt(r[m].ci_low, m)}, {fmt(r[m].ci_high, m)}]"
             for m in TABLE_METRICS] for r in rows]
    parts.append(table(head, body))
    for m in TABLE_METRICS:
        cols, scenes, values = scene_table(records, m)
        parts.append(f"<h3>{html.escape(METRICS[m].label)} per scene</h3>")
        parts.append(table(["scene"] + cols, [[sc] + [fmt(v, m) for v in row] for sc, row in zip(scenes, values)]))
    if height_png:
        parts.append("<h2>Height thresholding of 3D graphs</h2>")
        parts.append(f"<img src='{_b64(height_png)}' style='max-width:100%'>")
    parts.append(f"<h2>Failed cases ({len(failed)})</h2>")
    if failed:
        parts.append("<ul>" + "".join(f"<li class='fail'>{html.escape(r['case'])}: {html.escape(str(r.get('stage')))}: "
                                      f"{html.escape(str(r.get('error')))}</li>" for r in failed) + "</ul>")
    else:
        parts.append("<p>none</p>")
    if overlays:
        parts.append("<h2>Graph overlays</h2><div class='grid'>")
        for r, png in overlays:
            v = r["values"]
            cap = (f"{r['scene']} · {r['method']} · {r['condition']}: comp {v['components']}, cov {v['coverage']:.2f}, "
                   f"P_obs {v['p_obstacle']:.2f}, succ {v['success']:.2f}")
            parts.append(f"<figure><img src='{_b64(png)}'><figcaption>{html.escape(cap)}</figcaption></figure>")
        parts.append("</div>")
    parts.append("</body></html>")
    return "\n".join(parts)
