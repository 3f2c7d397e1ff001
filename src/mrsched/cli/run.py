"""``mrsched run``: simulate one warehouse run and write tasks.csv and summary.json."""

from __future__ import annotations

import json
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


def register(app: typer.Typer) -> None:
    @app.command("run")
    def run_cmd(
        scenario: str = typer.Option("paper", help="Built-in scenario (paper, paper-shift) or a .toml file."),
        planner: str = typer.Option("astar", help="astar, cbs or ecbs."),
        scheduler: str = typer.Option("fcfs", help="fcfs, rm, mi, darts, darts-full or oracle."),
        tasks: int = typer.Option(200, help="Number of tasks to generate."),
        seed: int = typer.Option(0, help="Seed: fixes the task stream and every random choice."),
        out: Path | None = typer.Option(None, help="Directory for tasks.csv and summary.json."),
        fmt: str = typer.Option("table", "--format", help="table or json (summary on stdout)."),
        w: float = typer.Option(1.5, "--w", help="ECBS suboptimality bound."),
        time_limit: float = typer.Option(
            10.0, "--time-limit", help="Wall-clock safety limit per planner call (s)."),
    ) -> None:
        """Simulate the warehouse: robots, auction, drop-point scheduler, planner; prints the paper's metrics."""
        from mrsched.sim import SimConfig, Simulation, write_run

        if fmt not in ("table", "json"):
            raise InputError(f"must be table or json, got {fmt!r}", where="--format")
        popts: dict = {"time_limit_s": time_limit}
        if planner == "ecbs":
            popts["w"] = w
        cfg = SimConfig(scenario=scenario, planner=planner, scheduler=scheduler, tasks=tasks, seed=seed,
                        planner_options=popts)
        sim = Simulation(cfg)  # validates everything before anything is written
        console = Console(stderr=True)
        with Progress(TextColumn("[bold]simulating"), BarColumn(), MofNCompleteColumn(), TextColumn("tasks"),
                      TimeElapsedColumn(), console=console, transient=fmt == "json",
                      disable=not console.is_terminal and fmt == "json") as bar:
            job = bar.add_task("run", total=cfg.tasks)
            result = sim.run(lambda done, total: bar.update(job, completed=done))
        if out is not None:
            # Write into a fresh temp dir and move it in place, so a failure leaves nothing half-written.
            out.parent.mkdir(parents=True, exist_ok=True)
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
