"""``mrsched serve``: the web pages over HTTP and the rosbridge v2 protocol over WebSocket, one process."""

from __future__ import annotations

import logging
import os
from pathlib import Path

import typer

from mrsched.errors import InputError


def register(app: typer.Typer) -> None:
    @app.command("serve")
    def serve_cmd(
        host: str = typer.Option("127.0.0.1", help="Address to bind (default: this machine only)."),
        port: int = typer.Option(9090, help="TCP port (rosbridge's usual 9090)."),
        db: Path = typer.Option(Path("study.sqlite"), help="SQLite file of the user study."),
        study_config: Path | None = typer.Option(
            None, "--study-config", help="JSON or TOML file overriding the study defaults."),
        pace: float | None = typer.Option(None, help="Robot pace in cells/s (default from the config: 2)."),
        token: str | None = typer.Option(
            None, help="Operator token (default: $MRSCHED_TOKEN or a fresh random one)."),
        log_level: str = typer.Option("info", help="debug, info, warning or error."),
    ) -> None:
        """Serve the user study (participant and admin pages) and the rosbridge protocol."""
        from mrsched.hol.assemble import build_study_server
        from mrsched.hol.server import bind_socket, uvicorn_config
        from mrsched.hol.study_config import StudyConfig, load_config

        level = getattr(logging, log_level.upper(), None)
        if not isinstance(level, int):
            raise InputError(f"unknown log level {log_level!r}", where="--log-level")
        if not 0 <= port <= 65535:
            raise InputError(f"must be in 0..65535, got {port}", where="--port")
        cfg = load_config(study_config) if study_config else StudyConfig()
        if pace is not None:
            cfg = cfg.replace(pace=pace)
        logging.basicConfig(level=level, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
        built = build_study_server(db, cfg, token or os.environ.get("MRSCHED_TOKEN") or None)
        try:
            sock = bind_socket(host, port)
        except OSError as e:
            raise InputError(f"cannot bind {host}:{port}: {e.strerror}", where="--port") from None
        import uvicorn

        real_port = sock.getsockname()[1]
        shown = f"[{host}]" if ":" in host else host
        typer.echo(f"mrsched serve: participant and admin pages at http://{shown}:{real_port}/", err=False)
        typer.echo(f"mrsched serve: rosbridge v2 at ws://{shown}:{real_port}/")
        typer.echo(f"mrsched serve: study database {db}")
        typer.echo(f"mrsched serve: operator token {built.token}", err=False)
        server = uvicorn.Server(uvicorn_config(built.app, built.hub, log_level=log_level))
        try:
            server.run(sockets=[sock])
        finally:
            built.store.close()
