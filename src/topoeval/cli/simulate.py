"""`topoeval simulate`: run a robot through a scene and write the episode."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ..sim.odometry import NOISE
from ..sim.sensors import SENSORS
from ._common import FLAG, help_option, old


def _choices(registry) -> str:
    return ", ".join(f"{n} ({registry.entry(n).help})" for n in registry.names())


def register(app: typer.Typer) -> None:
    @app.command("simulate", add_help_option=False)
    def simulate_cmd(
        scene: str = typer.Option(..., "--scene", help="Scene name from the scene suite."),
        out: Path = typer.Option(..., "--out", "-o", help="Episode file to write (e.g. run.episode)."),
        noise: str = typer.Option("paper", "--noise", help=f"Odometry noise model: {_choices(NOISE)}."),
        seed: int = typer.Option(0, "--seed", min=0, help="Seed of the trajectory, odometry noise and range noise."),
        trajectory: Optional[Path] = typer.Option(None, "--gt-traj", help="Follow this ground-truth trajectory (TUM) instead of the planned one."),
        sensor: str = typer.Option("panoramic", "--sensor", help=f"Sensor: {_choices(SENSORS)}."),
        max_length: Optional[float] = typer.Option(None, "--max-length", help="Stop after this much path (metres)."),
        sensor_option: list[str] = typer.Option([], "--sensor-option", help="Sensor option KEY=VALUE (repeatable), e.g. width=128."),
        noise_option: list[str] = typer.Option([], "--noise-option", help="Noise option KEY=VALUE (repeatable), e.g. sigma_v=0.01."),
        resolution: float = typer.Option(0.05, "--resolution", help="Ground-truth map resolution (metres per cell)."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar.", metavar=FLAG),
        sensor_option_s: list[str] = old("-S", default=[]),
        trajectory_old: Optional[Path] = old("--trajectory"),
        noise_option_n: list[str] = old("-N", default=[]),
        _help: bool = help_option(),
    ) -> None:
        """Simulate an episode: sensor readings and noisy odometry along a trajectory through a scene."""
        from ..sim import open_episode
        from ..sim.simulate import resolve_scene, simulate
        from ..trajectory import read_tum
        from ._common import out as console_out
        from ._common import progress

        from .._io import check_output_file
        from ..errors import TopoevalError

        if max_length is not None and not (max_length > 0 and max_length < 1e6):
            raise TopoevalError(f"--max-length must be a positive length in metres, got {max_length}")
        if not (0.001 <= resolution <= 10):
            raise TopoevalError(f"--resolution must be in 0.001..10 m per cell, got {resolution}")
        check_output_file(out, "episode file")
        sensor_opts = SENSORS.parse_options(sensor, [*sensor_option, *sensor_option_s])
        noise_opts = NOISE.parse_options(noise, [*noise_option, *noise_option_n])
        from ._common import either

        trajectory = either("--gt-traj", trajectory, None, "--trajectory", trajectory_old)
        traj = read_tum(trajectory) if trajectory is not None else None
        scene_obj = resolve_scene(scene)  # an unknown name fails before the progress bar shows
        kw = dict(sensor=sensor, noise=noise, seed=seed, trajectory=traj, max_length_m=max_length,
                  sensor_options=sensor_opts, noise_options=noise_opts, map_resolution=resolution)
        if quiet:
            path = simulate(scene_obj, out=out, **kw)
        else:
            with progress() as bar:
                task = bar.add_task(f"simulate {scene}", total=None)
                path = simulate(scene_obj, out=out, progress=lambda done, total: bar.update(task, completed=done, total=total), **kw)
        ep = open_episode(path)
        console_out.print(f"wrote {path}: {len(ep)} frames, {ep.meta['trajectory']['length_m']:.1f} m, "
                          f"{path.stat().st_size / max(len(ep), 1):.0f} bytes per frame")
