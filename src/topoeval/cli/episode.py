"""`topoeval episode ...`: inspect and export episodes, and make them from recorded data."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ..config import EvalConfig
from ..sim.odometry import NOISE
from ._common import FLAG, help_option, old

FREE_RADIUS_HELP = ("Map cells count as free only where a disk of this radius (m) of free cells covers them: "
                    "the robot's radius; 0 keeps every cell a ray passed through (docs/episodes.md).")


def _run_with_progress(what: str, quiet: bool, fn, **kw):
    from ._common import progress

    if quiet:
        return fn(**kw)
    with progress() as bar:
        task = bar.add_task(what, total=None)
        return fn(progress=lambda done, total: bar.update(task, completed=done, total=total), **kw)


def _summary(path: Path) -> str:
    from ..sim import open_episode

    ep = open_episode(path)
    m = ep.gt_map
    return (f"wrote {path}: {len(ep)} frames, {ep.gt_trajectory().path_length():.1f} m of path, "
            f"map {m.width}x{m.height} cells at {m.resolution:g} m")


def register(app: typer.Typer) -> None:
    group = typer.Typer(help="Inspect, export and import episodes (sensor frames, poses, ground-truth map).",
                        no_args_is_help=True, add_help_option=False)
    app.add_typer(group, name="episode")

    @group.callback()
    def _group(_help: bool = help_option()) -> None:
        pass

    @group.command("info", add_help_option=False)
    def info_cmd(path: Path = typer.Argument(..., help="Episode file."), _help: bool = help_option()) -> None:
        """Print an episode's metadata and statistics."""
        import json

        import numpy as np

        from ..sim import open_episode
        from ._common import out

        ep = open_episode(path)
        n = len(ep)
        t = ep.timestamps
        gt, od = ep.gt_trajectory(), ep.odom_trajectory()
        meta = ep.meta
        drift = float(np.linalg.norm(gt.positions[-1, :2] - od.positions[-1, :2])) if n else 0.0
        rows = [
            ("file", f"{path} ({path.stat().st_size} bytes, {path.stat().st_size / max(n, 1):.0f} per frame)"),
            ("source", str(meta.get("source", "?"))),
            ("scene", str((meta.get("scene") or {}).get("name") or (meta.get("log") or meta.get("bag") or {}).get("name", "-"))),
            ("frames", f"{n} over {t[-1] - t[0]:.1f} s" if n else "0"),
            ("points", f"{ep.header.get('points', 0)} ({ep.header.get('points', 0) / max(n, 1):.0f} per frame)"),
            ("path length", f"{gt.path_length():.2f} m (odometry {od.path_length():.2f} m, final drift {drift:.2f} m)"),
            ("sensor", json.dumps(meta.get("sensor", {}).get("name"))),
            ("noise", f"{meta.get('noise', {}).get('name')} {json.dumps(meta.get('noise', {}).get('options', {}))}"),
            ("seed", str(meta.get("seed"))),
        ]
        if isinstance(meta.get("clock"), dict):
            from ..recorded.carmen_clock import describe_clock

            rows.insert(4, ("clock", describe_clock(meta["clock"])))
        if ep.header.get("map"):
            mp = ep.header["map"]
            rows.append(("map", f"{mp['shape'][1]}x{mp['shape'][0]} cells at {mp['resolution']:g} m, origin {mp['origin']}"))
        width = max(len(k) for k, _ in rows)
        for k, v in rows:
            out.print(f"{k:<{width}}  {v}", highlight=False, markup=False)

    @group.command("export", add_help_option=False)
    def export_cmd(
        path: Path = typer.Argument(..., help="Episode file."),
        gt: Optional[Path] = typer.Option(None, "--gt-traj", help="Write the ground-truth trajectory (TUM)."),
        odom: Optional[Path] = typer.Option(None, "--odom-traj", help="Write the odometry trajectory (TUM)."),
        map_path: Optional[Path] = typer.Option(None, "--map", help="Write the ground-truth map (map_server YAML + PGM)."),
        gt_old: Optional[Path] = old("--gt"),
        odom_old: Optional[Path] = old("--odom"),
        _help: bool = help_option(),
    ) -> None:
        """Export an episode's trajectories and map to standard files."""
        from ..errors import TopoevalError
        from ..maps import save_map
        from ..sim import open_episode
        from ..trajectory import write_tum
        from ._common import out

        from ._common import either

        gt = either("--gt-traj", gt, None, "--gt", gt_old)
        odom = either("--odom-traj", odom, None, "--odom", odom_old)
        if gt is None and odom is None and map_path is None:
            raise TopoevalError("nothing to export: give --gt-traj, --odom-traj and/or --map")
        ep = open_episode(path)
        if gt is not None:
            write_tum(ep.gt_trajectory(), gt)
            out.print(f"wrote {gt}")
        if odom is not None:
            write_tum(ep.odom_trajectory(), odom)
            out.print(f"wrote {odom}")
        if map_path is not None:
            out.print(f"wrote {save_map(ep.gt_map, map_path)}")

    @group.command("from-carmen", add_help_option=False)
    def carmen_cmd(
        log: Path = typer.Argument(..., help="CARMEN log (plain or gzip text) with FLASER lines."),
        out_path: Path = typer.Option(..., "--out", "-o", help="Episode file to write."),
        noise: str = typer.Option("paper", "--noise", help=f"Odometry noise added on top: {', '.join(NOISE.names())}."),
        noise_option: list[str] = typer.Option([], "--noise-option", help="Noise option KEY=VALUE (repeatable)."),
        seed: int = typer.Option(0, "--seed", help="Seed of the odometry noise."),
        odometry: str = typer.Option("log", "--odometry", help="Odometry source: log (FLASER fields), odom (ODOM lines) or gt."),
        resolution: float = typer.Option(0.05, "--resolution", help="Ground-truth map resolution (metres per cell)."),
        max_range: Optional[float] = typer.Option(None, "--max-range", help="Readings at or above this are no return (default: from the log)."),
        fov: Optional[float] = typer.Option(None, "--fov", help="Scan field of view in degrees (default: from the log, else 180)."),
        laser_height: float = typer.Option(0.3, "--laser-height", help="Height of the scan plane above the floor (m)."),
        min_free_radius: float = typer.Option(EvalConfig.robot_radius, "--min-free-radius", help=FREE_RADIUS_HELP),
        clock: str = typer.Option("auto", "--clock", help="Scan times: auto (the log's clock if it orders the scans, else message order), log, messages or scan-rate."),
        message_period: float = typer.Option(0.15, "--message-period", help="Re-timing from message order: seconds per FLASER or ODOM line."),
        scan_rate: Optional[float] = typer.Option(None, "--scan-rate", help="Re-time the scans evenly at this rate (Hz) when the log's clock cannot order them."),
        allow_drop: bool = typer.Option(False, "--allow-drop", help="With --clock log: keep going when more than 1%% of the scans have a time that does not increase.", metavar=FLAG),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar.", metavar=FLAG),
        noise_option_n: list[str] = old("-N", default=[]),
        _help: bool = help_option(),
    ) -> None:
        """Make an episode from a CARMEN log: laser poses as ground truth, simulated odometry noise."""
        import warnings

        from ..recorded.carmen import carmen_episode
        from ._common import out

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                path = _run_with_progress(f"read {log.name}", quiet, carmen_episode, path=log, out=out_path, noise=noise,
                                          noise_options=NOISE.parse_options(noise, [*noise_option, *noise_option_n]), seed=seed,
                                          odometry=odometry, map_resolution=resolution, max_range=max_range, fov_deg=fov,
                                          laser_height=laser_height, min_free_radius=min_free_radius,
                                          clock=clock, message_period=message_period,
                                          scan_rate=scan_rate, allow_drop=allow_drop)
            finally:
                for w in caught:
                    typer.echo(f"warning: {w.message}", err=True)
        out.print(_summary(path))

    @group.command("from-bag", add_help_option=False)
    def bag_cmd(
        bag: Path = typer.Argument(..., help="ROS 1 .bag file or ROS 2 bag directory."),
        out_path: Path = typer.Option(..., "--out", "-o", help="Episode file to write."),
        odom_topic: Optional[str] = typer.Option(None, "--odom-topic", help="nav_msgs/Odometry topic of the odometry."),
        gt_topic: Optional[str] = typer.Option(None, "--gt-topic", help="nav_msgs/Odometry topic of the ground truth."),
        gt_tum: Optional[Path] = typer.Option(None, "--gt-traj", help="Ground-truth trajectory file (TUM) instead of a topic."),
        scan_topic: Optional[str] = typer.Option(None, "--scan-topic", help="sensor_msgs/LaserScan topic."),
        cloud_topic: Optional[str] = typer.Option(None, "--cloud-topic", help="sensor_msgs/PointCloud2 topic."),
        gt_map: Optional[Path] = typer.Option(None, "--map", help="Ground-truth map (map_server YAML); default: built from the range data."),
        noise: str = typer.Option("none", "--noise", help=f"Odometry noise added on top: {', '.join(NOISE.names())}."),
        noise_option: list[str] = typer.Option([], "--noise-option", help="Noise option KEY=VALUE (repeatable)."),
        seed: int = typer.Option(0, "--seed", help="Seed of the odometry noise."),
        resolution: float = typer.Option(0.05, "--resolution", help="Ground-truth map resolution (metres per cell)."),
        min_free_radius: float = typer.Option(EvalConfig.robot_radius, "--min-free-radius", help=FREE_RADIUS_HELP),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar.", metavar=FLAG),
        noise_option_n: list[str] = old("-N", default=[]),
        gt_tum_old: Optional[Path] = old("--gt-tum"),
        _help: bool = help_option(),
    ) -> None:
        """Make an episode from a ROS bag: range messages as frames, poses from odometry topics."""
        from ..recorded.rosbag import bag_episode
        from ._common import out

        from ._common import either

        gt_tum = either("--gt-traj", gt_tum, None, "--gt-tum", gt_tum_old)
        path = _run_with_progress(f"read {bag.name}", quiet, bag_episode, path=bag, out=out_path, odom_topic=odom_topic,
                                  gt_topic=gt_topic, gt_tum=gt_tum, scan_topic=scan_topic, cloud_topic=cloud_topic,
                                  gt_map=gt_map, noise=noise, noise_options=NOISE.parse_options(noise, [*noise_option, *noise_option_n]),
                                  seed=seed, map_resolution=resolution, min_free_radius=min_free_radius)
        out.print(_summary(path))
