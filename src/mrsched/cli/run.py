"""``mrsched run``: simulate one warehouse run and write tasks.csv and summary.json."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from mrsched.errors import InputError

SUMMARY_ROWS = (
    ("tasks", "tasks"), ("completion_s", "Σ completion (s)"), ("waiting_s", "Σ waiting (s)"),
    ("dapi", "Σ DAPI (s)"), ("mean_completion_s", "mean completion (s)"), ("mean_waiting_s", "mean waiting (s)"),
    ("makespan_s", "makespan (s)"), ("throughput_per_h", "throughput (tasks/h)"), ("collisions", "collisions"),
    ("blocked_moves", "blocked moves"), ("fallbacks", "planner fallbacks"), ("wall_s", "wall time (s)"),
)


def _check_out_dir(out: Path) -> None:
    """Fail before the run if ``--out`` cannot become a directory we can write into."""
    if out.exists() and not out.is_dir():
        raise InputError("exists and is not a directory", where=f"--out {out}")
    parent = out if out.exists() else out.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        raise InputError(f"cannot write under {parent}", where=f"--out {out}")


def register(app: typer.Typer) -> None:
    @app.command("run")
    def run_cmd(
        scenario: str = typer.Option("paper", help="Built-in scenario (paper, paper-shift) or a .toml file."),
        planner: str = typer.Option("astar", help="astar, cbs or ecbs."),
        scheduler: str = typer.Option(
            "fcfs", help="fcfs, rm, mi, darts, darts-full or oracle; options as darts:discount=0.95."),
        tasks: int = typer.Option(200, help="Number of tasks to generate."),
        seed: int = typer.Option(0, help="Seed: fixes the task stream and every random choice."),
        out: Path | None = typer.Option(None, help="Directory for tasks.csv and summary.json."),
        fmt: str = typer.Option("table", "--format", help="table or json (summary on stdout)."),
        w: float = typer.Option(1.5, "--w", help="ECBS suboptimality bound."),
        time_limit: float = typer.Option(
            10.0, "--time-limit", help="Wall-clock safety limit per planner call (s)."),
    ) -> None:
        """Simulate the warehouse: robots, auction, drop-point scheduler, planner; prints the paper's metrics."""
        import math

        from mrsched.scheduling import parse_scheduler_spec
        from mrsched.sim import SimConfig, Simulation, write_run

        if fmt not in ("table", "json"):
            raise InputError(f"must be table or json, got {fmt!r}", where="--format")
        if not (math.isfinite(time_limit) and time_limit > 0):
            raise InputError(f"must be a positive number of seconds, got {time_limit}", where="--time-limit")
        if not (math.isfinite(w) and w >= 1.0):
            raise InputError(f"must be a number >= 1, got {w}", where="--w")
        if out is not None:
            _check_out_dir(out)
        popts: dict = {"time_limit_s": time_limit}
        if planner == "ecbs":
            popts["w"] = w
        sched_name, sched_opts = parse_scheduler_spec(scheduler)  # "darts" or "darts:discount=0.95"
        cfg = SimConfig(scenario=scenario, planner=planner, scheduler=sched_name, tasks=tasks, seed=seed,
                        planner_options=popts, scheduler_options=dict(sched_opts))
        sim = Simulation(cfg)  # validates everything before anything is written
        console = Console(stderr=True)
        with Progress(TextColumn("[bold]simulating"), BarColumn(), MofNCompleteColumn(), TextColumn("tasks"),
                      TimeElapsedColumn(), console=console, transient=fmt == "json",
                      disable=not console.is_terminal and fmt == "json") as bar:
            job = bar.add_task("run", total=cfg.tasks)
            result = sim.run(lambda done, total: bar.update(job, completed=done))
        if out is not None:
            # Write into a fresh temp dir and move it in place, so a failure leaves nothing half-written.
            try:
                out.parent.mkdir(parents=True, exist_ok=True)
            except OSError as e:
                raise InputError(f"cannot create: {e.strerror}", where=f"--out {out}") from None
            tmp = Path(tempfile.mkdtemp(prefix=".mrsched-", dir=out.parent))
            write_run(tmp, result)
            out.mkdir(exist_ok=True)
            for f in tmp.iterdir():
                shutil.move(str(f), out / f.name)
            tmp.rmdir()
        s = result.summary
        if fmt == "json":
            typer.echo(json.dumps(s, ensure_ascii=False))
            return
        table = Table(title=f"{s['scenario']} · {s['planner']} · {s['scheduler']} · seed {s['seed']}")
        table.add_column("metric")
        table.add_column("value", justify="right")
        for key, label in SUMMARY_ROWS:
            if key in s:
                table.add_row(label, f"{s[key]:,.2f}" if isinstance(s[key], float) else str(s[key]))
        Console().print(table)
        if out is not None:
            Console().print(f"wrote {out / 'tasks.csv'} and {out / 'summary.json'}")
