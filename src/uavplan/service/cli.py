"""``uavplan serve``: run the service; ``uavplan serve add-app``: create an application."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from uavplan.errors import OptionError, require

serve_app = typer.Typer(
    help="Run the on-drone planning service (HTTP API, planner loop, MAVLink link).",
    invoke_without_command=True,
    no_args_is_help=False,
)

ConfigOpt = Annotated[
    Path | None, typer.Option("--config", help="service config (TOML); none: the demo")
]


def _fail(msg: str) -> Exception:
    """The command line's one-line error (exit status 2)."""
    return OptionError(msg)


@serve_app.callback()
def serve_cmd(ctx: typer.Context, config: ConfigOpt = None) -> None:
    """Start the service (with no --config: the demo on loopback with the simulated vehicle)."""
    if ctx.invoked_subcommand is not None:
        return
    from uavplan.service.config import load_config

    cfg = load_config(config)
    require("fastapi", "service")
    require("uvicorn", "service")
    from uavplan.service.runner import demo_apps, serve

    demo_token: str | None = None
    if config is None:
        apps, tokens = demo_apps()
        cfg = cfg.with_apps(apps)
        for name, token in tokens.items():
            typer.echo(f"demo token {name}: {token}")
        demo_token = tokens["operator"]
    elif not cfg.apps:
        raise _fail(f"apps: {config} lists no application; add one with 'uavplan serve add-app'")
    serve(cfg, demo_token=demo_token)


@serve_app.command("add-app")
def add_app_cmd(
    name: Annotated[str, typer.Argument(help="application name")],
    config: Annotated[Path, typer.Option("--config", help="service config (TOML) to extend")],
    operator: Annotated[bool, typer.Option("--operator", help="may dispatch and see all")] = False,
) -> None:
    """Create an application: print its token once; only its SHA-256 goes into the config."""
    from uavplan.service.config import ConfigError
    from uavplan.service.runner import add_app

    try:
        token = add_app(config, name, operator)
    except ConfigError as exc:
        raise _fail(str(exc)) from None
    except OSError as exc:
        raise _fail(f"--config: cannot write {config} ({exc.strerror})") from None
    typer.echo(token)
