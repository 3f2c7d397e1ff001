"""``mrsched run``: simulate one warehouse run, print the paper's metrics with a legend, save the run.

Results go to ``--out`` or to a fresh directory under ``runs/``: tasks.csv, summary.json and run.json (what
ran, ``--set`` overrides included, so that the run can be repeated).
"""

from __future__ import annotations

import json
import shlex
import shutil
import sys
import tempfile
import time
from pathlib import Path

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from mrsched.cli import voice
from mrsched.errors import InputError

#: The planner options ``mrsched run`` (and ``bench``) set through flags of their own.
PLANNER_FLAGS = {"planner.w": "--w", "planner.time_limit_s": "--time-limit"}
#: A planner that hits its budget in more than this share of its calls is called starved in the summary.
STARVED_SHARE = 0.03

SUMMARY_ROWS = (
    ("tasks", "tasks"), ("completion_s", "Σ completion (s)"), ("waiting_s", "Σ waiting (s)"),
    ("dapi", "Σ DAPI (s)"), ("mean_completion_s", "mean completion (s)"), ("mean_waiting_s", "mean waiting (s)"),
    ("makespan_s", "makespan (s)"), ("throughput_per_h", "throughput (tasks/h)"), ("collisions", "collisions"),
    ("blocked_moves", "blocked moves"), ("fallbacks", "planner fallbacks"),
    ("planner_budget_hits", "planner budget hits"), ("wall_s", "wall time (s)"),
)

#: One line per metric under the table (docs/design.md §2; README "What the numbers mean").
LEGEND = {
    "completion_s": "creation → end of transfer, summed over the tasks (paper's Table II)",
    "waiting_s": "time in a bay until the fixed-base robot starts the transfer, summed (Table III)",
    "dapi": "demand-aware performance index: Σ waiting × p of the pickup point (Table IV)",
    "mean_completion_s": "Σ completion / tasks",
    "mean_waiting_s": "Σ waiting / tasks",
    "makespan_s": "first task created → last transfer done",
    "throughput_per_h": "tasks per hour of makespan (higher is better)",
    "collisions": "robots in one cell or swapping cells; always 0",
    "blocked_moves": "moves refused because the next cell was taken (robots in each other's way)",
    "fallbacks": "planner calls that ran out of budget and fell back to prioritized planning",
    "planner_budget_hits": "planner calls in which a search ran out of its budget or deadline (of all calls)",
    "wall_s": "real time the run took on this machine (everything else is simulated time)",
    # Shown only when the scenario's [execution] or [faults] make something go wrong (docs/faults.md):
    "delayed_moves": "moves that failed by chance ([execution] delay_prob): the robot stayed",
    "robot_faults": "mobile-robot breakdowns",
    "drop_faults": "fixed-base robot breakdowns",
    "reallocations": "tasks re-auctioned after their robot broke down",
    "downtime_s": "robot and fixed-base robot seconds spent broken",
    "mean_fault_wait_s": "per task, seconds lost to faults (its robot or drop point down)",
    "tasks_lost": "tasks neither done nor held by a robot; always 0",
}
#: Rows of an imperfect world, shown when any of them is not 0.
FAULT_ROWS = (
    ("delayed_moves", "delayed moves"), ("robot_faults", "robot faults"), ("drop_faults", "drop-point faults"),
    ("reallocations", "reallocations"), ("downtime_s", "downtime (s)"), ("mean_fault_wait_s", "mean fault wait (s)"),
    ("tasks_lost", "tasks lost"),
)
DEFAULT_RUNS_DIR = Path("runs")
#: SimConfig's fields as `mrsched run` spells them.
RUN_FLAGS = {"tasks": "--tasks", "seed": "--seed"}


def check_out_dir(out: Path, force: bool = False) -> None:
    """Fail before the run if ``--out`` cannot become a directory of fresh results (mrsched.outputs)."""
    from mrsched.outputs import check_out_dir as check

    check(out, "--out", force)


def check_tasks(tasks: int) -> None:
    """``--tasks``: 1 to ``MAX_TASKS`` (memory grows with the number of tasks), checked before any work."""
    from mrsched.records import MAX_TASKS

    if isinstance(tasks, int) and not isinstance(tasks, bool) and tasks > MAX_TASKS:
        raise InputError(f"must be at most {MAX_TASKS:,} (memory grows with the tasks; split a longer run into "
                         f"seeds), got {tasks:,}", where="--tasks")


def _save(out: Path, result, record: dict, force: bool = False) -> None:
    """Write the run into a fresh temp dir and move it in place, so a failure leaves nothing half-written.

    With ``force`` an earlier run's files in ``out`` are removed first (check_out_dir accepted them)."""
    from mrsched.outputs import clear_dir
    from mrsched.sim import write_run
    from mrsched.sim.record import write_run_record

    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"cannot create: {e.strerror}", where=f"--out {out}") from None
    tmp = Path(tempfile.mkdtemp(prefix=".mrsched-", dir=out.parent))
    write_run(tmp, result)
    write_run_record(tmp, record)
    if force:
        clear_dir(out)
    out.mkdir(exist_ok=True)
    for f in tmp.iterdir():
        shutil.move(str(f), out / f.name)
    tmp.rmdir()


def fresh_run_dir(root: Path, planner: str, scheduler: str, seed: int) -> Path:
    """A directory name under ``root`` no earlier run used: ``20261215-163000-astar-fcfs-seed0``."""
    stem = f"{time.strftime('%Y%m%d-%H%M%S')}-{planner}-{scheduler}-seed{seed}"
    out, k = root / stem, 2
    while out.exists():
        out, k = root / f"{stem}-{k}", k + 1
    return out


def _names(kind: str) -> str:
    """The registered names of ``kind`` for a flag's help (the registry is read when the help is built)."""
    from mrsched import registry

    names = registry.names(kind)
    return ", ".join(names[:-1]) + " or " + names[-1] if len(names) > 1 else names[0]


def _budget_hits(planner: object, summary: dict) -> str | None:
    """Put the planner's budget count in the summary; the warning line when it hit its budget too often."""
    calls, hits = getattr(planner, "calls", None), getattr(planner, "budget_hits", None)
    if not isinstance(calls, int) or not isinstance(hits, int):
        return None
    summary["planner_calls"], summary["planner_budget_hits"] = calls, hits
    if calls and hits > STARVED_SHARE * calls:
        name = getattr(planner, "name", "the planner")
        opts = getattr(planner, "options", None)
        default = getattr(type(opts)(), "max_expansions", None) if opts is not None else None
        raise_it = f"e.g. {name}:max_expansions={default} (the default), " if default is not None else ""
        return (f"{name} hit its search budget or deadline in {hits} of {calls} calls ({100 * hits / calls:.1f} %): "
                f"these are the results of a starved planner; raise its budget ({raise_it}or --time-limit)")
    return None


def _next_step(planner: str, scheduler: str) -> str:
    if scheduler != "darts":
        return "--scheduler darts (the demand-aware scheduler) on the same seed"
    return "--planner cbs (coordinated paths)" if planner == "astar" else "another --seed"


def run_until_stopped(sim, progress):
    """``sim.run(progress)``, except that a SIGINT/SIGTERM stops it between two steps: (result, signal or None).

    A second signal stops at once (mrsched.interrupts.Interrupted): nothing is kept then."""
    from mrsched.interrupts import stop_between_steps
    from mrsched.sim.observe import Progress

    wall = time.perf_counter()
    watch = sim.add_observer(Progress(progress))
    try:
        with stop_between_steps() as flag:
            sim.advance(stop=lambda: flag.stopped)  # the kernel's one loop, stopped between two steps
    finally:
        sim.remove_observer(watch)
    progress(sim.done, len(sim.tasks))
    return sim.result(wall_s=time.perf_counter() - wall), flag.signum


def _replay(run_dir: Path, out: Path | None, fmt: str, force: bool = False) -> None:
    """``mrsched run --replay DIR``: rerun a saved run (no pacing) and save it like a new run."""
    from mrsched.records import check_replay
    from mrsched.sim.replay import replay

    if not (run_dir / "run.json").exists():
        raise InputError("no run.json here (not a saved run)", where=f"--replay {run_dir}")
    rec, _ = check_replay(run_dir)  # run.json and commands.json checked as strictly as a scenario
    out = out if out is not None else run_dir / "replay"
    check_out_dir(out, force)
    console = Console(stderr=True)
    with Progress(TextColumn("[bold]replaying"), BarColumn(), MofNCompleteColumn(), TextColumn("tasks"),
                  TimeElapsedColumn(), console=console, transient=fmt == "json",
                  disable=not console.is_terminal and fmt == "json") as bar:
        job = bar.add_task("run", total=int(rec["tasks"]))
        result = replay(run_dir, lambda done, total: bar.update(job, completed=done))
        bar.update(job, completed=int(rec["tasks"]))  # the last task's callback may come before its transfer ends
    if rec.get("stopped_at_s") is not None:  # a stopped run replays to where it stopped, marked as it was
        result.summary.update(complete=False, stopped_at_s=rec["stopped_at_s"])
    _save(out, result, {**rec, "replay_of": str(run_dir.resolve())}, force)
    if (run_dir / "commands.json").exists():
        shutil.copy(run_dir / "commands.json", out / "commands.json")
    if fmt == "json":
        typer.echo(json.dumps(result.summary, ensure_ascii=False))
    console.print(f"replayed {run_dir} into {out}/ (tasks.csv, summary.json, run.json)")


def register(app: typer.Typer) -> None:
    @app.command("run")
    def run_cmd(
        scenario: str = typer.Option("paper", help="Built-in scenario (paper, paper-shift) or a .toml file."),
        planner: str = typer.Option("astar", help=f"{_names('planner')}; options as wecbs:window=10:h=5 "
                                    "(docs/planning.md lists them)."),
        scheduler: str = typer.Option(
            "fcfs", help=f"{_names('scheduler')}; options as darts:discount=0.95 (docs/schedulers.md)."),
        tasks: int = typer.Option(200, help="Number of tasks to generate (1 to 100,000)."),
        seed: int = typer.Option(0, help="Seed: fixes the task stream and every random choice."),
        out: Path | None = typer.Option(
            None, help="Directory for tasks.csv, summary.json and run.json (default: a new one under runs/)."),
        sets: list[str] | None = typer.Option(
            None, "--set", metavar="KEY=VALUE",
            help="Override a scenario field by its TOML path, e.g. task.arrival_rate_per_s=0.02 (repeatable)."),
        fmt: str = typer.Option("table", "--format", help="table or json (summary on stdout)."),
        replay: Path | None = typer.Option(
            None, "--replay", metavar="DIR",
            help="Rerun the run saved in DIR from its records (run.json, commands.json); writes --out."),
        w: float | None = typer.Option(
            None, "--w", help="Suboptimality bound of ecbs and wecbs (>= 1; default 1.5); refused for the others."),
        time_limit: float = typer.Option(
            10.0, "--time-limit", help="Wall-clock safety limit per planner call (s, > 0)."),
        allocator: str = typer.Option("auction", help=f"Task allocator: {_names('allocator')} (docs/design.md §4)."),
        trace: bool = typer.Option(False, "--trace", help="Also write trace.parquet: every robot's cell each second "
                                   "(not with --bag)."),
        bag: Path | None = typer.Option(
            None, "--bag", help="Also record the run as an MCAP bag (ROS 2 messages, one per topic per second; "
                                "not with --trace)."),
        force: bool = typer.Option(
            False, "--force", help="Let --out be an earlier run's directory: its files are removed first."),
        executor: str | None = typer.Option(
            None, "--executor", help="How robots drive: grid (a cell a second) or kinematic (docs/kinematics.md); "
                                     "the same as --set execution.model=NAME. Default: the scenario's."),
    ) -> None:
        """Simulate the warehouse: robots, auction, drop-point scheduler, planner; prints the paper's metrics."""
        import math

        from mrsched import registry
        from mrsched.planning import planner_options
        from mrsched.planning.options import cli_planner_options
        from mrsched.scheduling import parse_scheduler_spec, scheduler_options
        from mrsched.sim import SimConfig, Simulation
        from mrsched.sim.record import run_record
        from mrsched.tasks.allocation import check_allocator
        from mrsched.world.builtin import load_scenario
        from mrsched.world.execution import off_as_zero
        from mrsched.world.overrides import parse_sets

        if fmt not in ("table", "json"):
            raise InputError(f"must be table or json, got {fmt!r}", where="--format")
        if replay is not None:
            _replay(replay, out, fmt, force)
            return
        check_tasks(tasks)
        if not (math.isfinite(time_limit) and time_limit > 0):
            raise InputError(f"must be a positive number of seconds, got {time_limit}", where="--time-limit")
        overrides = off_as_zero(parse_sets(sets))  # inf = off, recorded as 0 (JSON has no inf)
        if executor is not None:  # recorded as the override it is, so --replay reruns the same model
            from mrsched.sim.executor import check_executor

            overrides.pop("execution.model", None)  # and last among them, as a --set it replaces
            overrides["execution.model"] = check_executor(executor, "--executor")
        voice.check_not_directory(scenario, "--scenario")
        sc = load_scenario(scenario, overrides)  # the scenario and every --set checked before anything runs
        if out is None:  # a fresh directory under runs/ (fresh_run_dir): runs/ itself must take it
            from mrsched.outputs import probe_dir

            probe_dir(DEFAULT_RUNS_DIR, f"--out (default {DEFAULT_RUNS_DIR}/)")
        else:
            check_out_dir(out, force)
        if bag is not None:
            from mrsched.live.rosview.bag import check_bag_path
            from mrsched.outputs import check_out_file

            if trace:
                raise InputError("cannot be combined with --trace (record one or the other)", where="--bag")
            check_bag_path(bag, field="--bag")
            check_out_file(bag, "--bag")
        with voice.flags(PLANNER_FLAGS):  # names and options checked against the registry's declarations
            popts = cli_planner_options(planner, time_limit_s=time_limit, w=w)
            planner_record = registry.record(planner_options(planner, **popts))  # every option, for run.json
            sched_name, sched_opts = parse_scheduler_spec(scheduler)  # "darts" or "darts:discount=0.95"
            sched_record = registry.record(scheduler_options(scheduler))
            allocator = check_allocator(allocator)
            cfg = SimConfig(scenario=sc if overrides else scenario, planner=planner, scheduler=sched_name,
                            tasks=tasks, seed=seed, planner_options=popts, scheduler_options=dict(sched_opts),
                            allocator=allocator)
            try:
                sim = Simulation(cfg)  # validates everything before anything is written
            except InputError as e:  # the library names SimConfig's fields; here they are flags
                if e.where not in RUN_FLAGS:
                    raise
                raise InputError(str(e).removeprefix(f"{e.where}: "), where=RUN_FLAGS[e.where]) from None
        if out is None:
            out = fresh_run_dir(DEFAULT_RUNS_DIR, planner, sched_name, seed)
        from mrsched.interrupts import NAMES, Interrupted, interrupted_from, signals_raise

        console = Console(stderr=True)
        stopped = None
        try:
            with Progress(TextColumn("[bold]simulating"), BarColumn(), MofNCompleteColumn(), TextColumn("tasks"),
                          TimeElapsedColumn(), console=console, transient=fmt == "json",
                          disable=not console.is_terminal and fmt == "json") as bar:
                job = bar.add_task("run", total=cfg.tasks)
                if bag is not None:
                    from mrsched.live.rosview.bag import record_run

                    with signals_raise():
                        result = record_run(sim, bag, lambda done, total: bar.update(job, completed=done))
                    console.print(f"recorded {bag} (MCAP: ROS 2 messages under /mrsched/ros, one per topic per "
                                  "second)")
                elif trace:
                    from mrsched.sim.trace import run_traced

                    with signals_raise():
                        result, trace_frame = run_traced(sim, lambda done, total: bar.update(job, completed=done))
                else:
                    result, stopped = run_until_stopped(sim, lambda done, total: bar.update(job, completed=done))
        except (KeyboardInterrupt, Interrupted) as e:
            stop = interrupted_from(e)
            what = f"{bag} not finished (its .part file is left as recorded)" if bag is not None else "nothing"
            print(f"mrsched: interrupted by {NAMES.get(stop.signum, stop.signum)} at simulated second {sim.t}: "
                  f"nothing written to {out}/, {what}", file=sys.stderr)
            raise typer.Exit(stop.code) from None
        extra = {}
        if stopped is not None:  # what the run has, marked as stopped where it stopped
            result.summary.update(complete=False, stopped_at_s=sim.t)
            extra = {"complete": False, "stopped_at_s": sim.t}
        starved = _budget_hits(sim.planner, result.summary)
        _save(out, result, run_record(
            scenario=scenario, overrides=overrides, planner=planner, scheduler=sched_name,
            planner_options=planner_record, scheduler_options=sched_record, tasks=tasks, seed=seed, allocator=allocator,
            command="mrsched " + shlex.join(sys.argv[1:]) if sys.argv[1:2] == ["run"] else None, **extra),
            force)
        if stopped is not None:
            print(f"mrsched: interrupted by {NAMES[stopped]} at simulated second {sim.t}: kept the run so far in "
                  f"{out}/ ({sim.done} of {cfg.tasks} tasks done; marked incomplete: run.json and summary.json "
                  f"have complete=false, stopped_at_s={sim.t})", file=sys.stderr)
            raise typer.Exit(Interrupted(stopped).code)
        if trace:
            from mrsched.sim.trace import write_trace

            write_trace(out, trace_frame)
        s = result.summary
        if starved:
            console.print(f"[yellow]warning:[/yellow] {starved}", highlight=False)
        if fmt == "json":
            typer.echo(json.dumps(s, ensure_ascii=False))
            console.print(f"wrote {out}/ (tasks.csv, summary.json, run.json)")
            return
        table = Table(title=f"{s['scenario']} · {s['planner']} · {s['scheduler']} · seed {s['seed']}")
        table.add_column("metric")
        table.add_column("value", justify="right")
        rows = SUMMARY_ROWS + (FAULT_ROWS if any(s.get(k) for k, _ in FAULT_ROWS) else ())
        for key, label in rows:
            if key == "planner_budget_hits" and key in s:
                table.add_row(label, f"{s[key]} of {s['planner_calls']} calls")
            elif key in s:
                table.add_row(label, f"{s[key]:,.2f}" if isinstance(s[key], float) else str(s[key]))
        con = Console()
        con.print(table)
        width = max(len(label) for key, label in rows if key in LEGEND)
        for key, label in rows:
            if key in s and key in LEGEND:
                con.print(f"  {label:<{width}}  {LEGEND[key]}", highlight=False, markup=False, soft_wrap=True)
        for line in ("Lower is better for every time (s); compare schedulers on the same seed (docs/design.md §2).",
                     f"Results: {out}/ — tasks.csv (one row per task), summary.json (all metrics), "
                     "run.json (what ran, to repeat it).",
                     f"Next: try {_next_step(planner, sched_name)}, or `mrsched bench` for every planner × "
                     "scheduler over 10 seeds with confidence intervals."):
            con.print(line, highlight=False, markup=False, soft_wrap=True)
