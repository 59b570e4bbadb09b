"""A small results folder made by hand: records of two methods x two conditions on two scenes,
with overlays and a height sweep, written by the real report code (no benchmark run)."""

from __future__ import annotations

import io
import json
from pathlib import Path

SCENES = ("apartment-1", "house-2")
METHODS = ("skeleton", "appearance")
CONDITIONS = ("gt", "paper")
SPEC = {"format": "topoeval-bench", "topoeval_version": "test", "started": "2030-01-01T00:00:00",
        "spec": {"scenes": list(SCENES), "methods": list(METHODS), "conditions": list(CONDITIONS), "seeds": [0],
                 "sensor": "lidar", "noise": "paper", "max_length_m": 6.0, "map_resolution": 0.05,
                 "method_params": {}, "profile": "test",
                 "eval": {"coverage_radius": 5.0, "min_component_size": 4, "consistency_delta": 1.0, "nav_pairs": 60,
                          "seed": 0, "inflate": False, "robot_radius": 0.18, "unknown_as": "occupied",
                          "height_sweep": [0.5, 1.0, None], "outside_vertices": "allow"}}}


def _png(colour: str) -> bytes:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 6))
    ax.plot([0, 1, 2], [0, 1, 0], color=colour)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=80)
    plt.close(fig)
    return buf.getvalue()


def make_results(root: Path, failed: bool = True) -> Path:
    """Write the records' report into `root`; returns report.html."""
    from topoeval.bench import write_outputs

    root.mkdir(parents=True, exist_ok=True)
    overlay = root / "overlay-src.png"
    overlay.write_bytes(_png("tab:blue"))
    records = []
    for i, scene in enumerate(SCENES):
        for method in METHODS:
            for cond in CONDITIONS:
                drift = 0.1 if cond == "paper" and method == "skeleton" else 0.0
                values = {"vertices": 40, "edges": 50, "components": 1 + i, "coverage": 0.9 - drift,
                          "consistency": 1.0 - drift, "consistency_pairs": 12, "p_obstacle": 0.05 + drift,
                          "success": 0.5 - drift, "spl": 0.4 - drift, "success_strict": 0.4, "spl_strict": 0.3}
                sweep = [{"threshold": h, "components": c, "coverage": 0.5, "p_obstacle": 0.1, "success": 0.2}
                         for h, c in ((0.5, 0), (1.0, 1), (None, 1))] if method == "skeleton" else None
                records.append({"case": f"{scene}__{method}__{cond}__s0", "scene": scene, "method": method,
                                "condition": cond, "seed": 0, "status": "ok", "values": values,
                                "height_sweep": sweep, "overlay": str(overlay)})
    if failed:
        records.append({"case": "house-2__skeleton__gt__s1", "scene": "house-2", "method": "skeleton",
                        "condition": "gt", "seed": 1, "status": "failed", "stage": "map",
                        "error": "MapperError: <b>no frames</b> & nothing"})
    write_outputs(records, root, json.loads(json.dumps(SPEC)))
    return root / "report.html"
