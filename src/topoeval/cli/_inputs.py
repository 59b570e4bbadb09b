"""Options and loaders shared by the commands that take a map, a graph and trajectories."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

MAP = typer.Option(..., "--map", "-m", help="Ground-truth map: ROS map_server YAML, or a PNG/PGM with --resolution.")
GRAPH = typer.Option(..., "--graph", "-g", help="Graph file (format detected from its content).")
GRAPH_FORMAT = typer.Option(None, "--graph-format", help="Graph format, instead of detecting it (see `topoeval formats`).")
GRAPH_OPTION = typer.Option(None, "--graph-option", help="A reader option key=value for the graph's format, e.g. topic=/graph or with_room_links=true (repeatable; see `topoeval convert --list-formats`).")
GT = typer.Option(None, "--gt-traj", help="Ground-truth trajectory (TUM).")
EST = typer.Option(None, "--est-traj", help="The method's own trajectory (TUM).")
CONFIG = typer.Option(None, "--config", "-c", help="Evaluation config (YAML or TOML); see `topoeval config`.")
SET = typer.Option(None, "--set", "-s", help="Override a config value: key=value (repeatable).")
RESOLUTION = typer.Option(None, "--resolution", help="Map resolution (m/cell) for a plain image map, or to override the YAML.")
ORIGIN = typer.Option(None, "--origin", help="Map origin 'x,y[,yaw]' for a plain image map, or to override the YAML.")
GREY = typer.Option("unknown", "--grey-as", help="How map cells between the free and occupied thresholds count: unknown, occupied or free.")
FREE_T = typer.Option(None, "--free-thresh", help="Override the map's free_thresh (cells with occupancy below it are free).")
OCC_T = typer.Option(None, "--occupied-thresh", help="Override the map's occupied_thresh.")


def load_graph_input(graph_path: Path, graph_format: Optional[str], graph_options: Optional[list[str]] = None):
    """A graph file and the reader options it was read with (from `--graph-option key=value`)."""
    import yaml

    from ..errors import TopoevalError
    from ..graphio import load_graph

    options = {}
    for item in graph_options or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise TopoevalError(f"--graph-option must look like key=value, got {item!r}")
        options[key.strip()] = yaml.safe_load(value)
    return load_graph(graph_path, graph_format, **options), options


def load_inputs(map_path: Path, graph_path: Path, graph_format: Optional[str], gt: Optional[Path], est: Optional[Path],
                config: Optional[Path], overrides: Optional[list[str]], resolution: Optional[float],
                origin: Optional[str], grey_as: str, free_thresh: Optional[float], occupied_thresh: Optional[float],
                graph_options: Optional[list[str]] = None):
    from ..config import load_config
    from ..errors import TopoevalError
    from ..maps import load_map
    from ..trajectory import read_tum

    org = None
    if origin:
        try:
            org = tuple(float(v) for v in origin.split(","))
        except ValueError:
            raise TopoevalError(f"--origin must be 'x,y[,yaw]', got {origin!r}") from None
        if len(org) not in (2, 3):
            raise TopoevalError(f"--origin must be 'x,y[,yaw]', got {origin!r}")
    if grey_as not in ("unknown", "occupied", "free"):
        raise TopoevalError(f"--grey-as must be unknown, occupied or free, got {grey_as!r}")
    cfg = load_config(config, overrides or [])
    occ_map = load_map(map_path, resolution=resolution, origin=org, unknown_as=grey_as,  # type: ignore[arg-type]
                       free_thresh=free_thresh, occupied_thresh=occupied_thresh)
    graph, options = load_graph_input(graph_path, graph_format, graph_options)
    gt_traj = read_tum(gt) if gt else None
    est_traj = read_tum(est) if est else None
    inputs = {"map": str(map_path), "graph": str(graph_path), "graph_format": graph_format or "auto", "graph_options": options,
              "gt_trajectory": str(gt) if gt else None, "est_trajectory": str(est) if est else None,
              "config_file": str(config) if config else None, "map_grey_as": grey_as}
    return occ_map, graph, gt_traj, est_traj, cfg, inputs
