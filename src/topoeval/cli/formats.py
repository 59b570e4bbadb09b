"""`topoeval formats`: every file format topoeval reads or writes, and what it takes from each."""

from __future__ import annotations

import typer

from ._common import help_option

_MAPS = (
    ("map_server", "ROS map_server YAML + PGM/PNG image: resolution, origin, negate, thresholds, mode "
                   "(trinary / scale / raw); 8- or 16-bit grey levels, greys decided by --grey-as"),
    ("image", "a plain PGM / PNG / JPEG with --resolution and --origin x,y[,yaw] (map_server's pixel rule)"),
    ("mesh", ".glb / .ply / .obj scene mesh, sliced at robot height per level "
             "(`topoeval convert scene.glb map.yaml`)"),
    ("house", "Matterport3D .house file: the floor polygons of its regions, per level"),
)
_TRAJECTORIES = (
    ("tum", "TUM text: 'timestamp tx ty tz qx qy qz qw' per line, '#' comments; seconds, metres"),
)
_EPISODES = (
    ("episode", "topoeval's episode file (zip of .npy members + JSON header): frames, poses, map"),
    ("carmen", "CARMEN text logs (FLASER / ROBOTLASER1 + ODOM), gzip or plain: `topoeval episode from-carmen`"),
    ("ros-bag", "ROS 1 / ROS 2 bags (LaserScan or PointCloud2 + Odometry / TF): `topoeval episode from-bag`"),
)


def print_formats() -> None:
    from ..graphio import formats
    from ..graphio.readers import reader_info

    typer.echo("graphs (--graph, convert --from/--to; detected from the content):")
    for name, fmt in formats().items():
        info = reader_info(name)
        extra = ["read and write" if fmt.save else "read only"]
        if info.options:
            extra.append("options: " + ", ".join(info.options))
        if info.read_trajectory:
            extra.append("trajectory: " + info.trajectory_description)
        typer.echo(f"  {name:11s} {fmt.description} [{'; '.join(extra)}]")
    for title, rows in (("maps (--map, convert):", _MAPS), ("trajectories (--gt-traj, --est-traj):", _TRAJECTORIES),
                        ("episodes (--episode, simulate, episode):", _EPISODES)):
        typer.echo(title)
        for name, text in rows:
            typer.echo(f"  {name:11s} {text}")
    typer.echo("More: docs/formats.md")


def register(app: typer.Typer) -> None:
    @app.command("formats", add_help_option=False)
    def formats_cmd(_help: bool = help_option()) -> None:
        """List the graph, map, trajectory and episode formats, with what topoeval reads from each."""
        print_formats()
