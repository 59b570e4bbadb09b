"""`topoeval example`: write a small example world to a folder."""

from __future__ import annotations

from pathlib import Path

import typer

from ._common import help_option, out


def register(app: typer.Typer) -> None:
    @app.command("example", add_help_option=False)
    def example_cmd(
        folder: Path = typer.Argument(Path("example"), help="Folder to write into (created if missing)."),
        seed: int = typer.Option(0, "--seed", min=0, help="Seed of the odometry noise."),
        _help: bool = help_option(),
    ) -> None:
        """Write an example map, ground-truth and odometry trajectories, and a graph to FOLDER."""
        from .._io import check_output_dir
        from ..example import write_example

        check_output_dir(folder, "example folder")
        paths = write_example(folder, seed)
        for name, p in paths.items():
            out.print(f"{name:>6}: {p}")
        out.print(f"next: topoeval eval --map {paths['map']} --graph {paths['graph']} "
                  f"--gt-traj {paths['gt']} --est-traj {paths['est']}")
