"""Means over scenes with their spread, and the tables of the paper (summary, per scene)."""

from __future__ import annotations

import csv
import html
import io
import math
from collections import defaultdict
from dataclasses import dataclass

import numpy as np

from ..result import METRICS

TABLE_METRICS = ("components", "coverage", "consistency", "p_obstacle", "success", "spl")


@dataclass(frozen=True)
class Stat:
    mean: float
    std: float
    ci_low: float
    ci_high: float
    n: int


def bootstrap_ci(values: np.ndarray, *, samples: int = 2000, level: float = 0.95, seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap confidence interval of the mean (seeded, so reruns agree)."""
    values = np.asarray(values, float)
    if len(values) == 0:
        return math.nan, math.nan
    if len(values) == 1:
        return float(values[0]), float(values[0])
    rng = np.random.default_rng(seed)
    means = values[rng.integers(0, len(values), (samples, len(values)))].mean(axis=1)
    a = (1 - level) / 2
    return float(np.quantile(means, a)), float(np.quantile(means, 1 - a))


def stat(values) -> Stat:
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], float)
    if len(v) == 0:
        return Stat(math.nan, math.nan, math.nan, math.nan, 0)
    lo, hi = bootstrap_ci(v)
    return Stat(float(v.mean()), float(v.std(ddof=1)) if len(v) > 1 else 0.0, lo, hi, len(v))


def per_scene(records: list[dict]) -> dict[tuple[str, str], dict[str, dict[str, float]]]:
    """{(method, condition): {scene: {metric: value averaged over seeds}}} of the successful cases."""
    acc: dict = defaultdict(lambda: defaultdict(lambda: defaultdict(list)))
    for r in records:
        if r.get("status") != "ok":
            continue
        for m, v in r["values"].items():
            acc[(r["method"], r["condition"])][r["scene"]][m].append(v)
    return {k: {s: {m: float(np.mean(v)) for m, v in ms.items()} for s, ms in scenes.items()} for k, scenes in acc.items()}


def summary(records: list[dict]) -> list[dict]:
    """One row per (method, condition): scenes, failed cases, and a Stat per table metric."""
    scenes = per_scene(records)
    keys = []
    for r in records:
        k = (r["method"], r["condition"])
        if k not in keys:
            keys.append(k)
    rows = []
    for k in keys:
        by_scene = scenes.get(k, {})
        failed = sum(1 for r in records if (r["method"], r["condition"]) == k and r.get("status") != "ok")
        row = {"method": k[0], "condition": k[1], "scenes": len(by_scene), "failed": failed}
        for m in TABLE_METRICS:
            row[m] = stat([v[m] for v in by_scene.values() if m in v])
        rows.append(row)
    return rows


# --- rendering -------------------------------------------------------------------------------
def _fmt(x: float, metric: str) -> str:
    if x is None or not np.isfinite(x):
        return "-"
    return f"{x:.2f}" if metric == "components" else f"{x:.3f}"


def _csv(rows: list[list[str]]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


def summary_csv(rows: list[dict]) -> str:
    head = ["method", "condition", "scenes", "failed"]
    for m in TABLE_METRICS:
        head += [f"{m}_mean", f"{m}_std", f"{m}_ci_low", f"{m}_ci_high"]
    body = [head]
    for r in rows:
        cells = [r["method"], r["condition"], str(r["scenes"]), str(r["failed"])]
        for m in TABLE_METRICS:
            s = r[m]
            cells += [f"{v:.6g}" for v in (s.mean, s.std, s.ci_low, s.ci_high)]
        body.append(cells)
    return _csv(body)


def md(text: str) -> str:
    """Text for a Markdown table cell: no HTML, no table or link syntax, no line breaks."""
    text = " ".join(str(text).split())
    text = "".join("\\" + c if c in MD_SPECIAL else c for c in text)
    return html.escape(text, quote=False)


MD_SPECIAL = set("\\`*[]|")


def summary_markdown(rows: list[dict]) -> str:
    labels = [METRICS[m].label + (" ↓" if METRICS[m].better == "lower" else " ↑") for m in TABLE_METRICS]
    out = ["| Method | Condition | Scenes | " + " | ".join(labels) + " |",
           "|---|---|---:|" + "---:|" * len(TABLE_METRICS)]
    for r in rows:
        cells = [f"{_fmt(r[m].mean, m)} ± {_fmt(r[m].std, m)}" for m in TABLE_METRICS]
        failed = f" ({r['failed']} failed)" if r["failed"] else ""
        out.append(f"| {md(r['method'])} | {md(r['condition'])} | {r['scenes']}{failed} | " + " | ".join(cells) + " |")
    out.append("")
    out.append("Mean ± standard deviation over scenes; 95% bootstrap confidence intervals in summary.csv.")
    return "\n".join(out) + "\n"


TEX_ESCAPES = {"\\": r"\textbackslash{}", "{": r"\{", "}": r"\}", "$": r"\$", "&": r"\&", "#": r"\#",
               "^": r"\^{}", "_": r"\_", "%": r"\%", "~": r"\textasciitilde{}"}


def _tex(s: str) -> str:
    """Text for a LaTeX table: every special character escaped, no line breaks."""
    return "".join(TEX_ESCAPES.get(c, c) for c in " ".join(str(s).split()))


def summary_latex(rows: list[dict]) -> str:
    labels = [_tex(METRICS[m].label) + ("$\\downarrow$" if METRICS[m].better == "lower" else "$\\uparrow$")
              for m in TABLE_METRICS]
    out = ["\\begin{tabular}{ll" + "r" * len(TABLE_METRICS) + "}", "\\toprule",
           "Method & Condition & " + " & ".join(labels) + " \\\\", "\\midrule"]
    for r in rows:
        cells = [f"{_fmt(r[m].mean, m)} $\\pm$ {_fmt(r[m].std, m)}" for m in TABLE_METRICS]
        out.append(f"{_tex(r['method'])} & {_tex(r['condition'])} & " + " & ".join(cells) + " \\\\")
    out += ["\\bottomrule", "\\end{tabular}"]
    return "\n".join(out) + "\n"


def scene_table(records: list[dict], metric: str) -> tuple[list[str], list[str], list[list[float]]]:
    """(columns 'method (condition)', scenes, values[scene][column]) for one metric (the paper's Tables 3-8)."""
    data = per_scene(records)
    cols = list(data)
    scenes: list[str] = []
    for r in records:
        if r["scene"] not in scenes:
            scenes.append(r["scene"])
    values = [[data[c].get(s, {}).get(metric, math.nan) for c in cols] for s in scenes]
    return [f"{m} ({c})" for m, c in cols], scenes, values


def scene_table_text(records: list[dict], metric: str, kind: str) -> str:
    cols, scenes, values = scene_table(records, metric)
    means = [float(np.nanmean(col)) if np.any(np.isfinite(col)) else math.nan for col in zip(*values)] if values else []
    if kind == "csv":
        return _csv([["scene", *cols], *([s] + [f"{v:.6g}" for v in row] for s, row in zip(scenes, values)),
                     ["mean"] + [f"{v:.6g}" for v in means]])
    if kind == "md":
        lines = [f"**{METRICS[metric].label}** ({METRICS[metric].better} is better)", "",
                 "| Scene | " + " | ".join(md(c) for c in cols) + " |", "|---|" + "---:|" * len(cols)]
        lines += [f"| {md(s)} | " + " | ".join(_fmt(v, metric) for v in row) + " |" for s, row in zip(scenes, values)]
        lines.append("| **mean** | " + " | ".join(_fmt(v, metric) for v in means) + " |")
        return "\n".join(lines) + "\n"
    lines = ["\\begin{tabular}{l" + "r" * len(cols) + "}", "\\toprule",
             "Scene & " + " & ".join(_tex(c) for c in cols) + " \\\\", "\\midrule"]
    lines += [f"{_tex(s)} & " + " & ".join(_fmt(v, metric) for v in row) + " \\\\" for s, row in zip(scenes, values)]
    lines += ["\\midrule", "Mean & " + " & ".join(_fmt(v, metric) for v in means) + " \\\\", "\\bottomrule",
              "\\end{tabular}"]
    return "\n".join(lines) + "\n"
