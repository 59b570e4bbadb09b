"""`topoeval plot`: draw a graph on its map with what the metrics found."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from . import _inputs as opt
from ._common import console, help_option, out


def register(app: typer.Typer) -> None:
    @app.command("plot", add_help_option=False)
    def plot_cmd(
        map: Path = opt.MAP,
        graph: Path = opt.GRAPH,
        out_path: Path = typer.Option(..., "--out", "-o", help="Figure file: .png, .svg or .pdf."),
        graph_format: Optional[str] = opt.GRAPH_FORMAT,
        graph_option: Optional[list[str]] = opt.GRAPH_OPTION,
        gt_traj: Optional[Path] = opt.GT,
        est_traj: Optional[Path] = opt.EST,
        config: Optional[Path] = opt.CONFIG,
        set_: Optional[list[str]] = opt.SET,
        resolution: Optional[float] = opt.RESOLUTION,
        origin: Optional[str] = opt.ORIGIN,
        grey_as: str = opt.GREY,
        free_thresh: Optional[float] = opt.FREE_T,
        occupied_thresh: Optional[float] = opt.OCC_T,
        _help: bool = help_option(),
    ) -> None:
        """Draw the graph on its map, with what the metrics found.

        The main component blue, other components in other colours, outlier fragments grey; edges
        crossing obstacles red; uncovered free space orange; the ground-truth trajectory (--gt-traj)
        dashed; up to 30 failed navigation pairs marked, start x and goal +. A legend names each.
        """
        from .._io import check_output_file
        from ..errors import TopoevalError
        from ..metrics import evaluate
        from ..plot import plot_result

        if out_path.suffix.lower() not in (".png", ".svg", ".pdf"):
            raise TopoevalError(f"{out_path}: figure must end in .png, .svg or .pdf")
        check_output_file(out_path, "figure")
        occ_map, g, gt, est, cfg, inputs = opt.load_inputs(map, graph, graph_format, gt_traj, est_traj, config, set_,
                                                           resolution, origin, grey_as, free_thresh, occupied_thresh,
                                                           graph_option)
        with console.status("evaluating"):
            result = evaluate(g, occ_map, gt, est, cfg, inputs=inputs)
        plot_result(result, occ_map, out_path, trajectory=gt)
        out.print(f"figure written to {out_path}")
