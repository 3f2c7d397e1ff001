"""``mrsched lorr run|check``: League of Robot Runners (LoRR 2024) problems, run and validated (docs/lorr.md)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import typer

from mrsched.errors import InputError


def _progress(steps: int):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("[bold]lorr"), BarColumn(), MofNCompleteColumn(), TextColumn("steps"),
                    TextColumn("{task.fields[tasks]} tasks"), TimeElapsedColumn(), transient=False)


def register(app: typer.Typer) -> None:
    lorr = typer.Typer(help="League of Robot Runners (LoRR 2024) problems: run them, check outputs.",
                       no_args_is_help=True)
    app.add_typer(lorr, name="lorr")

    @lorr.command("run")
    def run_cmd(
        problem: Path = typer.Argument(..., help="A LoRR 2024 problem JSON (mapFile, agentFile, taskFile, ...)."),
        out: Path = typer.Option(..., "--out", help="Where to write the output JSON (PlanViz opens it)."),
        steps: int = typer.Option(500, "--steps", min=1, help="Timesteps to simulate."),
        planner: str = typer.Option("pibt", "--planner",
                                    help="Planner: pibt (rotation-aware PIBT; native when built) or pibt-python."),
        assign: str = typer.Option("greedy", "--assign",
                                   help="Scheduler: greedy, hungarian, rematch or auction."),
        seed: int = typer.Option(0, "--seed", help="Seed of the planner's tie-breaking draws."),
        save_every: float = typer.Option(30.0, "--save-every", min=1.0,
                                         help="Write the output so far every this many wall seconds."),
        quiet: bool = typer.Option(False, "--quiet", help="No progress bar."),
    ) -> None:
        """Simulate a LoRR problem under its rules and write the output JSON as it goes."""
        from mrsched.lorr.problem import read_problem
        from mrsched.lorr.run import LorrRun

        if out.suffix.lower() != ".json":
            raise InputError(f"must end in .json, got {out.name!r}", where="--out")
        if not out.parent.is_dir():
            raise InputError(f"no such directory {str(out.parent)!r}", where="--out")
        prob = read_problem(problem)
        t0 = time.perf_counter()
        sim = LorrRun(prob, planner=planner.strip().lower(), assign=assign, seed=seed)
        if quiet:
            result = sim.run(steps, out, save_every_s=save_every)
        else:
            with _progress(steps) as bar:
                job = bar.add_task("run", total=steps, tasks=0)
                result = sim.run(steps, out, save_every_s=save_every,
                                 on_step=lambda s: bar.update(job, completed=s.t, tasks=s.finished))
        wall = time.perf_counter() - t0
        typer.echo(f"{prob.name}: {result['numTaskFinished']} tasks finished in {steps} steps, "
                   f"{wall:.1f} s wall (setup {sim.setup_s:.2f} s, {steps / max(wall, 1e-9):.1f} steps/s), "
                   f"planner errors {result['numPlannerErrors']}; wrote {out}")

    @lorr.command("check")
    def check_cmd(
        output: Path = typer.Argument(..., help="A LoRR output JSON (ours or the start kit's)."),
        problem: Path = typer.Argument(..., help="The problem JSON it answers."),
    ) -> None:
        """Validate an output (moves, conflicts, schedule, events) and recompute the tasks finished."""
        from mrsched.lorr.check import check_output, read_output
        from mrsched.lorr.problem import read_problem

        prob = read_problem(problem)
        report = check_output(read_output(output), prob, where=str(output))
        if not report.ok:
            typer.echo(f"{output}: INVALID: {report.problems[0]}")
            sys.exit(1)  # checked and refused: not bad input (2), a failed check (1)
        typer.echo(f"{output}: valid; {report.steps} steps, {report.finished} tasks finished "
                   f"(file says {report.claimed})")
