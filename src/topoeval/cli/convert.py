"""`topoeval convert`: a system's graph (and its trajectory) to another format, or a scene asset to a map."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ._common import FLAG, help_option


def _list_formats() -> None:
    from ..assets import KINDS
    from ..graphio import formats
    from ..graphio.readers import reader_info

    typer.echo("graph formats (--from / --to; 'read-only' ones only --from):")
    for name, fmt in formats().items():
        info = reader_info(name)
        extra = [] if fmt.save else ["read-only"]
        if info.options:
            extra.append("options: " + ", ".join(info.options))
        if info.read_trajectory:
            extra.append("trajectory: " + info.trajectory_description)
        typer.echo(f"  {name:10s} {fmt.description}" + (f" [{'; '.join(extra)}]" if extra else ""))
    typer.echo(f"scene assets (--from {' / '.join(KINDS)}, written as a map_server YAML + PGM):")
    typer.echo("  mesh       .glb (y-up) / .ply / .obj / .stl (z-up unless --up) mesh, sliced at robot height per level")
    typer.echo("  house      Matterport3D .house file, region floor polygons per level")


_ASSET_SUFFIXES = {".glb": "mesh file", ".gltf": "mesh file", ".ply": "mesh file", ".obj": "mesh file",
                   ".stl": "mesh file", ".house": "house file"}


def _convert_scene(source: Path, output: Path, kind: Optional[str], level: Optional[int], resolution: float,
                   options: dict) -> None:
    from ..assets import load_house_map, load_mesh_map, load_scene_map, scene_kind
    from ..errors import TopoevalError
    from ..maps import save_map

    kind = kind or scene_kind(source)
    if options.get("up") is not None and kind != "mesh":
        raise TopoevalError("--up is for meshes (.ply / .obj / .stl; glTF is y-up by its specification)")
    if options.get("join_width") is not None and kind != "house":
        raise TopoevalError("--join-width is for Matterport3D .house files")
    load = {"mesh": load_mesh_map, "house": load_house_map}.get(kind or "", load_scene_map)
    occ = load(source, level=level, resolution=resolution, **{k: v for k, v in options.items() if v is not None})
    written = save_map(occ, output)
    typer.echo(f"wrote {written} (+ {written.with_suffix('.pgm').name}): {occ.width}x{occ.height} cells "
               f"at {occ.resolution} m" + (f", level {level}" if level is not None else ""))


def register(app: typer.Typer) -> None:
    @app.command("convert", add_help_option=False)
    def convert_cmd(
        source: Optional[Path] = typer.Argument(None, metavar="INPUT", help="Graph file (a ROS 2 bag or PRISM-TopoMap folder too), or a scene asset."),
        output: Optional[Path] = typer.Argument(None, metavar="OUTPUT", help="Graph file to write (a map YAML for a scene asset). Optional with --trajectory-out."),
        from_: Optional[str] = typer.Option(None, "--from", "-f", help="Input format, instead of detecting it from the content (see --list-formats)."),
        to: str = typer.Option("topoeval", "--to", "-t", help="Output graph format."),
        trajectory_out: Optional[Path] = typer.Option(None, "--trajectory-out", help="Also write the input's trajectory here (TUM): Hydra's agent layer, a bag's odometry."),
        topic: Optional[str] = typer.Option(None, "--topic", help="ros-bag: the MarkerArray topic holding the graph."),
        time: Optional[float] = typer.Option(None, "--time", help="ros-bag: take the last graph message recorded at or before this time (s)."),
        namespace: Optional[list[str]] = typer.Option(None, "--namespace", help="ros-bag: keep only markers of this namespace (repeatable)."),
        match_tolerance: Optional[float] = typer.Option(None, "--match-tolerance", help="ros-bag: how far (m) an edge end may lie from its vertex."),
        trajectory_topic: Optional[str] = typer.Option(None, "--trajectory-topic", help="ros-bag: the Odometry / PoseStamped topic for --trajectory-out."),
        with_room_links: bool = typer.Option(False, "--with-room-links", help="hydra: add an edge between the nearest places of adjacent rooms.", metavar=FLAG),
        agent: Optional[str] = typer.Option(None, "--agent", help="hydra: the agent (prefix letter) whose poses --trajectory-out writes."),
        position: Optional[str] = typer.Option(None, "--position", help="mp3d: vertices on the 'floor' below the camera (default) or at the 'camera'."),
        edges: Optional[Path] = typer.Option(None, "--edges", help="csv: the edges table, when not next to the nodes table."),
        frame: Optional[str] = typer.Option(None, "--frame", help="Mark the graph's positions as 'estimate' or 'ground_truth'."),
        level: Optional[int] = typer.Option(None, "--level", help="Scene asset: the level to map (required when it has several)."),
        resolution: float = typer.Option(0.05, "--resolution", help="Scene asset: map resolution (m/cell)."),
        join_width: Optional[float] = typer.Option(None, "--join-width", help="House: close gaps between rooms up to this wide (m, default 0.25)."),
        up: Optional[str] = typer.Option(None, "--up", help="Mesh: the file's up axis, x, y or z (default: y for glTF, z for .ply / .obj / .stl)."),
        list_formats: bool = typer.Option(False, "--list-formats", help="List the formats and exit.", metavar=FLAG),
        _help: bool = help_option(),
    ) -> None:
        """Convert a system's graph to another format (and its trajectory to TUM), or a scene asset to a map."""
        import warnings

        from ..errors import TopoevalError

        if list_formats:
            _list_formats()
            return
        if source is None:
            raise TopoevalError("convert needs an INPUT (see topoeval convert --help)")
        from ..assets import KINDS, scene_kind

        if not source.exists() and (from_ in KINDS or source.suffix.lower() in _ASSET_SUFFIXES):
            what = {"mesh": "mesh file", "house": "house file"}.get(from_ or "") or _ASSET_SUFFIXES[source.suffix.lower()]
            raise TopoevalError(f"{source}: {what} not found")
        if up is not None and up not in ("x", "y", "z"):
            raise TopoevalError(f"--up must be x, y or z, got {up!r}")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                if up is not None and not (from_ in KINDS or (source.is_file() and scene_kind(source) is not None)):
                    raise TopoevalError("--up is for scene meshes, not graphs")
                is_scene = from_ in KINDS or (from_ is None and source.is_file() and scene_kind(source) is not None)
                if is_scene:
                    if output is None:
                        raise TopoevalError("convert needs an OUTPUT map file for a scene asset")
                    _convert_scene(source, output, from_, level, resolution, {"up": up, "join_width": join_width})
                    return
                _convert(source, output, from_, to, trajectory_out, frame,
                         {"topic": topic, "time": time, "namespaces": namespace or None,
                          "match_tolerance": match_tolerance, "with_room_links": with_room_links or None,
                          "position": position, "edges": edges},
                         {"topic": trajectory_topic, "agent": agent})
            finally:
                for w in caught:
                    typer.echo(f"warning: {w.message}", err=True)


def _convert(source: Path, output: Optional[Path], from_: Optional[str], to: str, trajectory_out: Optional[Path],
             frame: Optional[str], options: dict, trajectory_options: dict) -> None:
    from ..errors import TopoevalError
    from ..graphio.convert import convert_graph

    if frame is not None and frame not in ("estimate", "ground_truth"):
        raise TopoevalError(f"--frame must be 'estimate' or 'ground_truth', got {frame!r}")
    result = convert_graph(
        source, output, from_format=from_, to_format=to, trajectory_out=trajectory_out, frame=frame,  # type: ignore[arg-type]
        options={k: v for k, v in options.items() if v is not None},
        trajectory_options={k: v for k, v in trajectory_options.items() if v is not None},
    )
    if result.output is not None:
        also = ""
        if result.to_format == "csv":
            from ..graphio.csvgraph import edges_path

            also = f" and {edges_path(result.output, writing=True)}"
        typer.echo(f"wrote {result.output}{also} ({result.to_format}): {result.vertices} vertices, {result.edges} edges "
                   f"from {source} ({result.from_format})")
    if result.trajectory_out is not None:
        typer.echo(f"wrote {result.trajectory_out} (TUM): {result.poses} poses")
