"""`topoeval map` and `topoeval methods`: run a topological mapper over an episode; list the mappers."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ._common import FLAG, POSES, either, help_option, old


def register(app: typer.Typer) -> None:
    @app.command("map", add_help_option=False)
    def map_cmd(
        episode: Path = typer.Option(..., "--episode", "-e", help="Episode file (from `topoeval simulate` or `topoeval episode from-*`)."),
        method: Optional[str] = typer.Option(None, "--method", help="Mapper name (see `topoeval methods`) or package.module:ClassName (required)."),
        out: Path = typer.Option(..., "--out", "-o", help="Graph file to write (topoeval JSON)."),
        poses: str = typer.Option("odom", "--poses", help="Poses the mapper is given: odom (odometry, what a robot has) or gt (ground truth)."),
        param: list[str] = typer.Option([], "--param", help="Mapper parameter KEY=VALUE (repeatable), e.g. --param resolution=0.1."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar.", metavar=FLAG),
        method_m: Optional[str] = old("-m"),
        param_p: list[str] = old("-P", default=[]),
        _help: bool = help_option(),
    ) -> None:
        """Build a topological graph from an episode with one of the mappers."""
        from ..errors import TopoevalError
        from ..graphio import save_graph
        from ..mappers import get_mapper, run_mapper
        from ..sim import open_episode
        from ._common import out as console_out
        from ._common import progress

        method = either("--method", method, None, "-m", method_m)
        if not method:  # a usage error (exit 2), as when a required option is missing
            raise typer.BadParameter("a mapper name is required (see topoeval methods)", param_hint="'--method'")
        params = {}
        for item in [*param, *param_p]:
            key, sep, value = item.partition("=")
            if not sep or not key.strip():
                raise TopoevalError(f"mapper parameter {item!r}: expected KEY=VALUE")
            params[key.strip().replace("-", "_")] = value.strip()
        if poses not in POSES:
            raise TopoevalError(f"--poses must be odom or gt, got {poses!r}")
        from .._io import check_output_file

        check_output_file(out, "graph file")
        ep = open_episode(episode)
        mapper = get_mapper(method, **params)  # a bad name or parameter fails before the progress bar
        if quiet:
            graph = run_mapper(ep, mapper, poses=poses)
        else:
            with progress() as bar:
                task = bar.add_task(f"{method} on {episode.name}", total=len(ep))
                graph = run_mapper(ep, mapper, poses=poses,
                                   progress=lambda done, total: bar.update(task, completed=done, total=total))
        save_graph(graph, out)
        console_out.print(f"wrote {out}: {graph.num_vertices} vertices, {graph.num_edges} edges "
                          f"({graph.frame} frame, {poses} poses)")

    @app.command("methods", add_help_option=False)
    def methods_cmd(
        params: bool = typer.Option(False, "--params", help="Also list each mapper's parameters and defaults.", metavar=FLAG),
        params_p: bool = old("-p", default=False),
        _help: bool = help_option(),
    ) -> None:
        """List the topological mappers, one line each."""
        from ..mappers import describe_params, list_mappers, mapper_class
        from ._common import out as console_out

        for name, description in list_mappers():
            console_out.print(f"[bold]{name}[/bold]  {description}", highlight=False)
            if params or params_p:
                for pname, default, doc in describe_params(mapper_class(name).Params):
                    console_out.print(f"    {pname} = {default!r}  {doc}", highlight=False, markup=False)
