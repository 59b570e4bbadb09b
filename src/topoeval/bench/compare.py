"""Merging the results of several benchmark runs into one table and one plot (like evo_res)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .._io import atomic_write_bytes, atomic_write_text, check_output_dir, read_text
from ..errors import TopoevalError
from ..result import METRICS
from .aggregate import TABLE_METRICS, summary, summary_csv, summary_markdown


RECORD_FIELDS = {"case": str, "scene": str, "method": str, "condition": str, "status": str}


def load_records(run: Path) -> list[dict]:
    """The case records of a results folder (each checked: a broken one is an error naming it)."""
    run = Path(run)
    try:
        cases = sorted((run / "cases").glob("*.json")) if (run / "cases").is_dir() else []
    except OSError as err:
        raise TopoevalError(f"{run}: cannot read the results folder: {err.strerror or err}") from None
    if not cases:
        raise TopoevalError(f"{run}: not a benchmark results folder (no cases/*.json)")
    return _current([_record(p) for p in cases], run)


def _current(records: list[dict], run: Path) -> list[dict]:
    """The records of the cases of the folder's last run (spec.json), one per case: a folder
    reused with other settings, or by an older topoeval with other case ids, keeps old records."""
    from .stages import case_id

    try:
        spec = json.loads((run / "spec.json").read_text())["spec"]
        wanted = {(s, m, c, int(seed)) for s in spec["scenes"] for m in spec["methods"] for c in spec["conditions"]
                  for seed in spec["seeds"]}
    except (OSError, ValueError, KeyError, TypeError):
        return records  # no usable spec.json: every record counts
    chosen: dict[tuple, dict] = {}
    for rec in records:
        key = (rec.get("scene_source", rec["scene"]), rec["method"], rec["condition"], rec.get("seed"))
        if key in wanted and (key not in chosen or rec["case"] == case_id(*key)):
            chosen[key] = rec
    return list(chosen.values())


def _record(path: Path) -> dict:
    try:
        rec = json.loads(read_text(path, "case record"))
    except (json.JSONDecodeError, RecursionError):
        raise TopoevalError(f"{path}: malformed case record (not JSON)") from None
    if not isinstance(rec, dict):
        raise TopoevalError(f"{path}: malformed case record (not a mapping)")
    for key, kind in RECORD_FIELDS.items():
        if not isinstance(rec.get(key), kind):
            raise TopoevalError(f"{path}: malformed case record ({key!r} missing or not a {kind.__name__})")
    if rec["status"] == "ok":
        values = rec.get("values")
        if not isinstance(values, dict) or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) or v is None for v in values.values()):
            raise TopoevalError(f"{path}: malformed case record ('values' must map metrics to numbers)")
    return rec


def compare_runs(runs: list[Path], *, labels: list[str] | None = None, out_dir: Path | None = None):
    """Summary rows of every run, each tagged with its run label; written as CSV/Markdown/PNG to out_dir."""
    labels = list(labels or [])
    if labels and len(labels) != len(runs):
        raise TopoevalError(f"--label given {len(labels)} times for {len(runs)} runs")
    names = labels or [Path(r).resolve().name or str(r) for r in runs]
    if out_dir is not None:
        out_dir = check_output_dir(out_dir, "output folder")
    rows = []
    for name, run in zip(names, runs):
        for r in summary(load_records(Path(run))):
            rows.append({"run": name, **r})
    files = []
    if out_dir is not None:
        csv = summary_csv([{**r, "method": f"{r['run']}/{r['method']}"} for r in rows])
        atomic_write_text(out_dir / "compare.csv", csv.replace("method,", "run/method,", 1))
        atomic_write_text(out_dir / "compare.md", summary_markdown([{**r, "method": f"{r['run']}: {r['method']}"} for r in rows]))
        atomic_write_bytes(out_dir / "compare.png", _plot(rows))
        files = [out_dir / "compare.csv", out_dir / "compare.md", out_dir / "compare.png"]
    return rows, files


def _plot(rows) -> bytes:
    import matplotlib

    matplotlib.use("Agg", force=False)
    from .report import no_mathtext

    with no_mathtext():
        return _draw(rows)


def _draw(rows) -> bytes:
    import io

    import matplotlib.pyplot as plt

    groups = [f"{r['method']} ({r['condition']})" for r in rows]
    keys = list(dict.fromkeys(groups))
    runs = list(dict.fromkeys(r["run"] for r in rows))
    fig, axes = plt.subplots(1, len(TABLE_METRICS), figsize=(3.2 * len(TABLE_METRICS), 3.6))
    width = 0.8 / max(len(runs), 1)
    for ax, m in zip(axes, TABLE_METRICS):
        for j, run in enumerate(runs):
            vals = [next((r[m].mean for r, g in zip(rows, groups) if g == k and r["run"] == run), np.nan) for k in keys]
            errs = [next((r[m].std for r, g in zip(rows, groups) if g == k and r["run"] == run), 0) for k in keys]
            ax.bar(np.arange(len(keys)) + j * width, vals, width, yerr=errs, label=run, capsize=2)
        ax.set_xticks(np.arange(len(keys)) + width * (len(runs) - 1) / 2)
        ax.set_xticklabels(keys, rotation=60, ha="right", fontsize=7)
        ax.set_title(METRICS[m].label + (" ↓" if METRICS[m].better == "lower" else " ↑"))
    axes[0].legend(fontsize=7)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()
