"""``mrsched serve``: the web pages over HTTP and the rosbridge v2 protocol over WebSocket, one process."""

from __future__ import annotations

import errno
import logging
import os
import sys
from pathlib import Path

import typer

from mrsched.errors import InputError


def _check_host(host: str) -> None:
    """``--host`` must be an IP address or a name that resolves: say so before trying to bind."""
    import socket

    try:
        socket.getaddrinfo(host, None, type=socket.SOCK_STREAM)
    except (socket.gaierror, UnicodeError) as e:
        reason = e.strerror if isinstance(e, socket.gaierror) else "not a valid host name"
        raise InputError(f"not an address of this machine or a name that resolves: {reason}",
                         where=f"--host {host}") from None


def _check_origins(origins: list[str]) -> list[str]:
    """Each ``--allow-origin`` must be ``scheme://host[:port]`` (http or https)."""
    from mrsched.rosbridge.limits import OriginPolicy

    out = []
    for origin in origins:
        try:
            out.append(OriginPolicy.canonical(origin))
        except ValueError:
            raise InputError("not an origin: give scheme://host[:port], e.g. https://studio.foxglove.dev",
                             where=f"--allow-origin {origin}") from None
    return out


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
        allow_origin: list[str] = typer.Option(
            [], "--allow-origin", help="Also accept WebSockets from browser pages of this origin "
            "(scheme://host[:port]; repeatable). Always accepted: no Origin, this server's own, loopback."),
        # A live warehouse run for the supervisor console (issue #6); hosted only when --scenario is given.
        scenario: str | None = typer.Option(
            None, help="Host a live warehouse run of this scenario (paper, paper-shift or a .toml file)."),
        planner: str = typer.Option("astar", help="Live run: astar, cbs, ecbs, pibt or wecbs."),
        scheduler: str = typer.Option("darts", help="Live run: fcfs, rm, mi, darts, darts-full or oracle."),
        tasks: int = typer.Option(200, help="Live run: number of tasks."),
        seed: int = typer.Option(0, help="Live run: seed."),
        speed: float = typer.Option(
            1.0, help="Live run: simulated seconds per wall second (0.1–1000; the console offers 1–100)."),
        paused: bool = typer.Option(False, "--paused", help="Live run: start paused."),
        run_out: Path | None = typer.Option(None, "--run-out", help="Live run: directory the run is saved to."),
        hide_truth: bool = typer.Option(False, "--hide-truth", help="Live run: study mode, true demand hidden."),
        bag: Path | None = typer.Option(
            None, "--bag", help="Live run: record it as an MCAP bag (ROS 2 messages, one per topic per second)."),
    ) -> None:
        """Serve the user study (participant and admin pages) and the rosbridge protocol."""
        from mrsched.live.topics import check_speed
        from mrsched.rosbridge.server import bind_socket, uvicorn_config
        from mrsched.study.config import StudyConfig, load_config
        from mrsched.study.server import build_study_server

        level = getattr(logging, log_level.upper(), None)
        if not isinstance(level, int):
            raise InputError(f"unknown log level {log_level!r}", where="--log-level")
        if not 0 <= port <= 65535:
            raise InputError(f"must be in 0..65535, got {port}", where="--port")
        check_speed(speed)  # checked even without --scenario: help and check agree, before any work
        if tasks < 1:
            raise InputError(f"must be a positive integer, got {tasks}", where="--tasks")
        if seed < 0:
            raise InputError(f"must be a non-negative integer, got {seed}", where="--seed")
        _check_host(host)
        origins = _check_origins(allow_origin)
        if bag is not None:
            from mrsched.live.rosview.bag import check_bag_path

            if scenario is None:
                raise InputError("records a live run: give --scenario too", where="--bag")
            check_bag_path(bag, field="--bag")
        cfg = load_config(study_config) if study_config else StudyConfig()
        if pace is not None:
            cfg = cfg.replace(pace=pace)
        try:
            sock = bind_socket(host, port)
        except OSError as e:
            # An address this machine does not have is the host's fault; a taken or privileged port the port's.
            flag = "--host" if e.errno == errno.EADDRNOTAVAIL else "--port"
            raise InputError(f"cannot bind {host}:{port}: {e.strerror}", where=flag) from None
        try:
            built = build_study_server(db, cfg, token or os.environ.get("MRSCHED_TOKEN") or None)
        except BaseException:
            sock.close()
            raise
        for origin in origins:
            built.hub.allow_origin(origin)
        logging.basicConfig(level=level, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
        from mrsched.rosbridge.auth import redact_tokens_in_logs

        redact_tokens_in_logs()  # a ?token= in a page URL never reaches the access log
        from mrsched.live.run_action import install_run_action

        install_run_action(built.hub, built.guard)  # the ROS 2 action /mrsched/run, token required (docs/rosbridge.md)
        live = recorder = console_bag = None
        if scenario is not None:
            from mrsched.live.app import host_live_run

            try:
                live = host_live_run(built.hub, built.guard, scenario=scenario, planner=planner,
                                     scheduler=scheduler, tasks=tasks, seed=seed, speed=speed, paused=paused,
                                     run_out=run_out, hide_truth=hide_truth)
                from mrsched.live.rosview import attach_ros_view

                attach_ros_view(live)  # typed ROS 2 topics under /mrsched/ros for Foxglove (docs/rosbridge.md)
                from mrsched.live.bag_control import install_bag_control

                console_bag = install_bag_control(live, built.guard, run_out)  # /mrsched/bag/start, /stop
                if bag is not None:
                    from mrsched.live.rosview.bag import attach_bag

                    recorder = attach_bag(live, bag)
            except BaseException:
                sock.close()
                built.store.close()
                raise
        import uvicorn

        real_port = sock.getsockname()[1]
        shown = f"[{host}]" if ":" in host else host
        typer.echo(f"mrsched serve: participant and admin pages at http://{shown}:{real_port}/", err=False)
        typer.echo(f"mrsched serve: rosbridge v2 at ws://{shown}:{real_port}/")
        typer.echo(f"mrsched serve: study database {db}")
        if live is not None:
            typer.echo(f"mrsched serve: live {scenario} run (supervisor console) at "
                       f"http://{shown}:{real_port}/supervisor.html")
        typer.echo(f"mrsched serve: operator token {built.token}", err=False)
        server = uvicorn.Server(uvicorn_config(built.app, built.hub, log_level=log_level))
        stopped_by: list[int] = []

        def handle_exit(sig: int, frame: object) -> None:
            # uvicorn's own handler re-raises the signal once the server is down, which for SIGTERM ends the
            # process before the bag and the database are closed: stop the server, and exit below instead
            if stopped_by:
                server.force_exit = True
            stopped_by.append(sig)
            server.should_exit = True

        server.handle_exit = handle_exit  # type: ignore[method-assign]
        try:
            server.run(sockets=[sock])
        finally:
            if live is not None:
                live.stop()
            if recorder is not None:
                typer.echo(f"mrsched serve: recorded {recorder.close()}")
            if console_bag is not None and (done := console_bag.close()) is not None:
                typer.echo(f"mrsched serve: recorded {done['path']}")
            built.store.close()
        if stopped_by:
            import signal

            sig = stopped_by[0]
            kept = f"the study database {db}" + (f" and the live run in {run_out}" if live and run_out else "")
            typer.echo(f"mrsched serve: stopped by {signal.Signals(sig).name}; kept {kept}", err=True)
            sys.exit(128 + sig)  # 130, 143 (SystemExit: cli.main passes it on, unlike a typer.Exit's code)
