"""`topoeval config`: print the evaluation configuration (defaults, or resolved from a file)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ._common import help_option


def register(app: typer.Typer) -> None:
    @app.command("config", add_help_option=False)
    def config_cmd(
        config: Optional[Path] = typer.Option(None, "--config", "-c", help="A config file to resolve."),
        set_: Optional[list[str]] = typer.Option(None, "--set", "-s", help="Evaluation setting KEY=VALUE (repeatable)."),
        _help: bool = help_option(),
    ) -> None:
        """Print every evaluation setting as YAML with its meaning (a valid --config file)."""
        import json

        from ..config import config_help, load_config

        cfg = load_config(config, set_ or []).to_dict()
        for name, _default, doc in config_help():
            if doc:
                typer.echo(f"# {doc}")
            typer.echo(f"{name}: {json.dumps(cfg[name])}")  # JSON scalars and lists are valid YAML
