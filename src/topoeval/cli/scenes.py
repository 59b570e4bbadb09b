"""`topoeval scenes`: list the bundled suite, show a scene, export its mesh and ground truth."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ._common import FLAG, console, help_option, old, out, progress

scenes_app = typer.Typer(help="Indoor scenes: the bundled suite, procedural seeds, external meshes and maps.",
                         no_args_is_help=True, add_help_option=False)


@scenes_app.callback()
def _group(_help: bool = help_option()) -> None:
    pass

_SCENE_HELP = "A suite name, KIND:SEED (house, apartment, office), a mesh file (.glb/.ply/.obj) or a map YAML."


@scenes_app.command("list", add_help_option=False)
def list_cmd(
    quick: bool = typer.Option(False, "--quick", help="Only the small scenes of a quick benchmark.", metavar=FLAG),
    suite: Optional[str] = typer.Option(None, "--suite", help="Scene suite: suite-v2 or suite-v1; default: the one bench runs, suite-v2 (see docs/scenes.md)."),
    no_trajectory: bool = typer.Option(False, "--no-trajectory", metavar=FLAG,
                                       help="Do not plan the trajectories (faster; no length or pose count)."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar.", metavar=FLAG),
    trajectory_old: bool = old("--trajectory", default=False),
    _help: bool = help_option(),
) -> None:
    """A suite's scenes and their characteristics (area, rooms, loops, trajectory length; for suite-v2
    also revisits and the seconds to build, slice and plan each scene).

    Building and planning every scene takes a few seconds each; a progress bar shows on a terminal.
    """
    import time

    from rich.table import Table

    from ..bench.spec import BenchSpec
    from ..scenes import SUITE_V2_NAME, characteristics, get_scene, list_scenes

    suite = suite or BenchSpec.suite
    trajectory = not no_trajectory
    names = list_scenes("quick" if quick else "full", suite=suite)
    v2 = suite == SUITE_V2_NAME
    table = Table(title=f"{suite}{' (quick)' if quick else ''}")
    cols = ["name", "kind", "area m²", "rooms", "loops", "free m²"] + (["traj. m", "poses"] if trajectory else [])
    if v2:
        cols = cols[:6] + (["route m", "revisits", "poses"] if trajectory else []) + ["build s"]
    for c in cols:
        table.add_column(c, justify="left" if c in ("name", "kind") else "right", no_wrap=True)
    with progress(**({"disable": True} if quiet else {})) as bar:
        task = bar.add_task("building scenes" + (" and planning trajectories" if trajectory else ""), total=len(names))
        for name in names:
            started = time.perf_counter()
            c = characteristics(get_scene(name), trajectory=trajectory)
            row = [c["name"], c["kind"], f"{c['area_m2']:.1f}", str(c["rooms"]), str(c["loops"]), f"{c['free_m2']:.1f}"]
            if trajectory:
                row += [f"{c['trajectory_m']:.1f}"] + ([str(c["revisits"])] if v2 else []) + [str(c["poses"])]
            if v2:
                row.append(f"{time.perf_counter() - started:.1f}")
            table.add_row(*row)
            bar.advance(task)
    out.print(table)


@scenes_app.command("show", add_help_option=False)
def show_cmd(
    scene: str = typer.Argument(..., help=_SCENE_HELP),
    png: Optional[Path] = typer.Option(None, "--png", help="Write a top view of the map and the trajectory."),
    seed: int = typer.Option(0, "--seed", min=0, help="Trajectory seed."),
    _help: bool = help_option(),
) -> None:
    """A scene's characteristics, and optionally a top-view PNG."""
    from ..scenes import characteristics, open_scene, scene_map, scene_trajectory

    s = open_scene(scene)
    c = characteristics(s, seed=seed)
    for key, value in c.items():
        out.print(f"{key:>14}: {value}")
    if s.rooms:
        out.print(f"{'room list':>14}: {', '.join(r.name for r in s.rooms)}")
    if png is not None:
        from ..scenes.render import top_view

        top_view(scene_map(s), scene_trajectory(s, seed=seed), png, title=s.name, rooms=s.rooms)
        console.print(f"wrote {png}")


@scenes_app.command("export", add_help_option=False)
def export_cmd(
    scene: str = typer.Argument(..., help=_SCENE_HELP),
    output: Path = typer.Argument(..., help="Mesh file to write: .glb (y-up, as glTF requires), .ply or .obj."),
    map_yaml: Optional[Path] = typer.Option(None, "--map", help="Also write the ground-truth map (map_server YAML + PGM)."),
    trajectory: Optional[Path] = typer.Option(None, "--gt-traj", help="Also write the ground-truth trajectory (TUM)."),
    trajectory_old: Optional[Path] = old("--trajectory"),
    _help: bool = help_option(),
    resolution: float = typer.Option(0.05, "--resolution", help="Map resolution, m per cell."),
    robot_height: float = typer.Option(0.88, "--robot-height", help="Top of the obstacle band above the floor, m."),
    seed: int = typer.Option(0, "--seed", min=0, help="Trajectory seed."),
) -> None:
    """Write a scene's mesh, and optionally its ground-truth map and trajectory."""
    from .._io import check_output_file
    from ..maps import save_map
    from ..scenes import export_scene, open_scene, scene_map, scene_trajectory
    from ..trajectory import write_tum
    from ._common import either

    trajectory = either("--gt-traj", trajectory, None, "--trajectory", trajectory_old)
    for path, what in ((output, "mesh file"), (map_yaml, "map file"), (trajectory, "trajectory file")):
        if path is not None:
            check_output_file(path, what)
    s = open_scene(scene)
    export_scene(s, output)
    console.print(f"wrote {output}")
    if map_yaml is not None:
        written = save_map(scene_map(s, resolution=resolution, robot_height=robot_height), map_yaml)
        console.print(f"wrote {written}")
    if trajectory is not None:
        write_tum(scene_trajectory(s, seed=seed), trajectory)
        console.print(f"wrote {trajectory}")


def register(app: typer.Typer) -> None:
    app.add_typer(scenes_app, name="scenes")
