"""`topoeval eval`: score one graph on one map and print the metric table."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from . import _inputs as opt
from ._common import console, out


def print_result(result) -> None:
    from rich.table import Table

    table = Table(title="topoeval: " + Path(result.inputs.get("graph", "graph")).name)
    table.add_column("metric")
    table.add_column("value", justify="right")
    table.add_column("unit")
    table.add_column("better is")
    for label, value, unit, better in result.table():
        text = f"{value:d}" if isinstance(value, int) else f"{value:.4f}"
        table.add_row(label, text, unit, better or "-")
    out.print(table)
    d = result.diagnostics
    notes = [
        f"reconstruction: {d['reconstruction']['mode']}",
        f"component sizes: {d['components']['sizes'][:10]}{' ...' if len(d['components']['sizes']) > 10 else ''}",
        f"edges crossing obstacles: {d['p_obstacle']['blocked_count']}",
        f"failed pairs by reason: {d['navigation']['failure_reasons'] or 'none'}",
    ]
    if d["height"]["threshold"] is not None:
        notes.append(f"height threshold {d['height']['threshold']} m kept {d['height']['kept_vertices']} vertices")
    for n in notes:
        out.print(f"  {n}")


def register(app: typer.Typer) -> None:
    @app.command("eval")
    def eval_cmd(
        map: Path = opt.MAP,
        graph: Path = opt.GRAPH,
        graph_format: Optional[str] = opt.GRAPH_FORMAT,
        graph_option: Optional[list[str]] = opt.GRAPH_OPTION,
        gt_traj: Optional[Path] = opt.GT,
        est_traj: Optional[Path] = opt.EST,
        config: Optional[Path] = opt.CONFIG,
        set_: Optional[list[str]] = opt.SET,
        out_path: Optional[Path] = typer.Option(None, "--out", "-o", help="Write the result JSON here."),
        resolution: Optional[float] = opt.RESOLUTION,
        origin: Optional[str] = opt.ORIGIN,
        grey_as: str = opt.GREY,
        free_thresh: Optional[float] = opt.FREE_T,
        occupied_thresh: Optional[float] = opt.OCC_T,
    ) -> None:
        """Evaluate a graph on a ground-truth map: every metric of the paper, with diagnostics.

        Example: topoeval eval --map ex/map.yaml --graph ex/graph.json --gt-traj ex/gt.tum --est-traj ex/est.tum
        """
        from .._io import check_output_file
        from ..metrics import evaluate

        if out_path:  # before any work: a result that cannot be written is found out now
            check_output_file(out_path, "result file")
        occ_map, g, gt, est, cfg, inputs = opt.load_inputs(map, graph, graph_format, gt_traj, est_traj, config, set_,
                                                           resolution, origin, grey_as, free_thresh, occupied_thresh,
                                                           graph_option)
        with console.status("evaluating"):
            result = evaluate(g, occ_map, gt, est, cfg, inputs=inputs)
        print_result(result)
        if out_path:
            result.save(out_path)
            out.print(f"result written to {out_path}")
