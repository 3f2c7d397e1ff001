"""``mrsched bench``: the paper's benchmark grid (planners × schedulers × seeds) with tables, statistics, plots."""

from __future__ import annotations

import shlex
import sys
import time
from pathlib import Path

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from mrsched.cli import voice
from mrsched.errors import InputError

DEFAULT_OUT = Path("runs/bench")
#: The fields ``mrsched bench`` sets through its flags.
BENCH_FLAGS = {"planner": "--planners", "scheduler": "--schedulers", "planner.w": "--w",
               "planner.time_limit_s": "--time-limit"}


def check_distinct_seeds(text: str) -> None:
    """``InputError`` for a seed given twice (``0,0,1``, ``0-3,2``): each seed is one run, never silently merged."""
    from mrsched.bench.grid import parse_seeds

    seen: dict[int, str] = {}
    for part in (p.strip() for p in str(text).split(",")):
        if not part:
            continue
        for s in parse_seeds(part):
            if s in seen:
                raise InputError(f"seed {s} is given twice ({seen[s]!r} and {part!r}); each seed is one run",
                                 where=f"--seeds {text}")
            seen[s] = part


def register(app: typer.Typer) -> None:
    @app.command("bench")
    def bench_cmd(
        scenario: str = typer.Option("paper", help="Built-in scenario (paper, paper-shift) or a .toml file."),
        planners: str = typer.Option(None, help="Comma-separated planners (default: astar,cbs,ecbs if registered)."),
        schedulers: str = typer.Option(
            "fcfs,rm,mi,darts,cmu",
            help="Comma-separated schedulers; options as name:key=value, e.g. darts:discount=0.95.",
        ),
        seeds: str = typer.Option("0-9", help="Seeds: a range 0-9, a list 0,3,5, or both (each seed once)."),
        tasks: int = typer.Option(200, help="Tasks per run (1 to 100,000; the paper's columns need 200)."),
        out: Path = typer.Option(DEFAULT_OUT, help="Output directory (created; must be new or empty, see --force)."),
        executor: str = typer.Option("local", help="local (worker processes) or ray: where the runs run."),
        model: str = typer.Option(
            None, "--model", help="How robots drive in every run: grid (a cell a second) or kinematic "
                                  "(docs/kinematics.md); the same as --set execution.model=NAME (run's --executor)."),
        workers: int = typer.Option(None, help="Parallel runs (default: the cores available)."),
        address: str = typer.Option(None, help="Ray cluster to join (ray executor); a local one otherwise."),
        time_limit: float = typer.Option(
            10.0, "--time-limit", help="Wall-clock safety limit per planner call (s)."),
        w: float | None = typer.Option(
            None, "--w", help="Suboptimality bound (>= 1; default 1.5); goes to the planners that take it."),
        sets: list[str] | None = typer.Option(
            None, "--set", metavar="KEY=VALUE",
            help="Override a scenario field in every run, e.g. task.arrival_rate_per_s=0.02 (repeatable)."),
        sweeps: list[str] | None = typer.Option(
            None, "--sweep", metavar="KEY=V1,V2,...",
            help="Add an axis to the grid: run every value of a scenario field, e.g. "
                 "task.arrival_rate_per_s=0.02,0.03 (repeatable; summary.csv gets a column per key)."),
        allocator: str = typer.Option("auction", help="Task allocator for every run: auction or demand."),
        equivalence_margin: float | None = typer.Option(
            None, "--equivalence-margin", metavar="PCT",
            help="Add a TOST equivalence test (± PCT % of the other's mean) to every paired comparison."),
        pair: list[str] | None = typer.Option(
            None, "--pair", metavar="A,B",
            help="Also compare scheduler A − B (labels as in --schedulers), e.g. --pair cmu,cmu:known=1 (repeatable)."),
        resume: Path | None = typer.Option(
            None, "--resume", metavar="DIR",
            help="Finish the bench in DIR (interrupted or killed): run only the runs it does not hold yet."),
        force: bool = typer.Option(
            False, "--force", help="Let --out be an earlier run's or bench's directory: its files are removed first."),
    ) -> None:
        """Run every planner × scheduler × seed on identical task streams; write summary, tables and plots.

        Each run is kept in OUT/runs/ as it finishes: Ctrl-C (exit 130), SIGTERM (143) or kill -9 lose only the runs
        under way, and --resume OUT finishes the grid. A run that fails or stalls is recorded with its reason, the
        others go on, and the bench exits 1 at the end, listing them.
        """
        from mrsched.bench import make_grid, write_outputs
        from mrsched.bench.executors import check_executor, execute
        from mrsched.bench.grid import FEW_SEEDS, seeds_text
        from mrsched.bench.report import collect
        from mrsched.bench.store import TABLE_ARGS, RunStore, read_bench_json, write_bench_json
        from mrsched.bench.tables import markdown
        from mrsched.cli.run import check_tasks
        from mrsched.errors import InputError
        from mrsched.interrupts import NAMES, Interrupted, interrupted_from, signals_raise
        from mrsched.outputs import check_out_dir, clear_dir, probe_dir
        from mrsched.world.overrides import format_value

        if resume is not None:
            args = read_bench_json(resume)
            out = resume
            probe_dir(out, f"--resume {out}")
        else:
            check_tasks(tasks)
            args = {"scenario": scenario, "planners": planners, "schedulers": schedulers, "seeds": seeds,
                    "tasks": tasks, "time_limit_s": time_limit, "w": w, "sets": sets, "sweeps": sweeps,
                    "allocator": allocator, "model": model, "equivalence_margin": equivalence_margin, "pair": pair}
        margin, pairs = _equivalence_args(args.get("equivalence_margin"), args.get("pair"))
        voice.check_not_directory(args["scenario"], "--scenario")
        check_distinct_seeds(args["seeds"])
        with voice.flags(BENCH_FLAGS):
            grid = make_grid(**{k: v for k, v in args.items() if k not in TABLE_ARGS})
        scenario, planners, schedulers, seeds, tasks = (args["scenario"], args["planners"], args["schedulers"],
                                                        args["seeds"], args["tasks"])
        sets, sweeps = args["sets"], args["sweeps"]
        labels = {s.label for s in grid.schedulers}
        for a, b in pairs:
            for name in (a, b):
                if name not in labels:
                    raise InputError(f"--pair names {name!r}, which is not in --schedulers ({', '.join(labels)})")
        n_workers = check_executor(executor, workers, address)
        specs = grid.runs()
        if resume is None:
            check_out_dir(out, "--out", force)
            if force:
                clear_dir(out)
            out.mkdir(parents=True, exist_ok=True)
            write_bench_json(out, args, len(specs))
        store = RunStore(out, specs)
        kept = store.loaded()
        todo = [s for i, s in enumerate(specs) if i not in kept]
        console = Console(stderr=True)
        console.print(f"{len(specs)} runs: planners {','.join(grid.planners)} × schedulers "
                      f"{','.join(s.label for s in grid.schedulers)} × "
                      + "".join(f"{k} ({len(v)} values) × " for k, v in grid.sweep.items())
                      + f"{len(grid.seeds)} seeds, {grid.tasks} tasks, "
                      f"{executor} executor, {n_workers} workers → {out}")
        if len(grid.seeds) < FEW_SEEDS:
            console.print(f"[yellow]warning:[/yellow] {seeds_text(len(grid.seeds), len(grid.seeds))}: the 95 % "
                          "intervals and paired tests need more to compare schedulers (e.g. --seeds 0-9)",
                          highlight=False)
        if resume is not None:
            console.print(f"resuming {out}: {len(kept)} of {len(specs)} runs kept, {len(todo)} to run",
                          soft_wrap=True, highlight=False)
        t0 = time.perf_counter()
        finished = [len(kept)]
        try:
            with signals_raise(), Progress(
                    TextColumn("[bold]bench"), BarColumn(), MofNCompleteColumn(), TextColumn("runs"),
                    TimeElapsedColumn(), TimeRemainingColumn(), TextColumn("{task.description}"),
                    console=console) as bar:
                job = bar.add_task("", total=len(specs), completed=len(kept))

                def done(spec, result) -> None:
                    store.save(spec, result)  # kept the moment it ends
                    finished[0] += 1
                    bar.update(job, advance=1, description=f"{spec.planner} {spec.scheduler.label} seed {spec.seed}")

                if todo:
                    execute(todo, executor, n_workers, address, done)
        except (KeyboardInterrupt, Interrupted) as e:
            stop = interrupted_from(e)
            print(f"mrsched: interrupted by {NAMES.get(stop.signum, stop.signum)}: kept {finished[0]} of "
                  f"{len(specs)} runs in {out}/runs/ (no tables yet); finish with: mrsched bench --resume {out}",
                  file=sys.stderr)
            raise typer.Exit(stop.code) from None
        results = store.loaded()  # every table is made from the stored runs, resumed or not
        failed = {i: r["failed"] for i, r in results.items() if "failed" in r}
        ok = [results[i] for i in sorted(results) if i not in failed]
        res = collect(ok, time.perf_counter() - t0)
        meta = {"command": "mrsched bench " + _args_text(scenario, planners, schedulers, seeds, tasks, executor,
                                                          n_workers, sets, sweeps, args.get("model")),
                "executor": f"{executor}, {n_workers} workers", "allocator": grid.allocator}
        if grid.overrides:
            meta["overrides"] = ", ".join(f"{k}={format_value(v)}" for k, v in grid.overrides.items())
        if grid.sweep:
            meta["sweep"] = "; ".join(f"{k} = {', '.join(map(format_value, v))}" for k, v in grid.sweep.items())
        meta["command"] += (f" --equivalence-margin {margin:g}" if margin is not None else "") + "".join(
            f" --pair {shlex.quote(a + ',' + b)}" for a, b in pairs)
        if margin is not None:
            meta["equivalence margin"] = f"± {margin:g} % of the other scheduler's mean (TOST)"
        if ok:
            write_outputs(res, grid, out, meta, margin_pct=margin, pairs=pairs)
            typer.echo(markdown(grid.labelled(res.summary), None, with_paper=grid.with_paper, margin_pct=margin,
                                pairs=pairs))
            console.print(f"{len(ok)} runs in {time.perf_counter() - t0:.1f} s; wrote summary.csv, tasks.parquet, "
                          f"tables.md/.csv/.tex and plots to {out}")
        if failed:
            _write_failures(out / "failures.csv", specs, failed)
            for i, reason in sorted(failed.items()):
                s = specs[i]
                print(f"mrsched: run {i} failed ({s.planner} {s.scheduler.label} seed {s.seed}): {reason}",
                      file=sys.stderr)
            print(f"mrsched: {len(failed)} of {len(specs)} runs failed (listed in {out}/failures.csv); the tables "
                  "leave them out", file=sys.stderr)
            raise typer.Exit(1)


def _write_failures(path: Path, specs, failed: dict[int, str]) -> None:
    import csv

    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["run", "planner", "scheduler", "seed", *(k for k, _ in specs[0].sweep), "reason"])
        for i, reason in sorted(failed.items()):
            s = specs[i]
            w.writerow([i, s.planner, s.scheduler.label, s.seed, *(v for _, v in s.sweep), reason])


def _equivalence_args(margin: float | None,
                      pairs: list[str] | None) -> tuple[float | None, tuple[tuple[str, str], ...]]:
    """``--equivalence-margin`` (a percentage in (0, 100)) and each ``--pair A,B`` checked; InputError otherwise."""
    import math

    from mrsched.errors import InputError

    if margin is not None and not (math.isfinite(margin) and 0 < margin < 100):
        raise InputError(f"--equivalence-margin must be a percentage in (0, 100), got {margin}")
    out = []
    for text in pairs or []:
        a, comma, b = text.partition(",")
        if not comma or not a.strip() or not b.strip() or "," in b:
            raise InputError(f"--pair takes two scheduler labels A,B, got {text!r}")
        out.append((a.strip(), b.strip()))
    return margin, tuple(out)


def _args_text(scenario, planners, schedulers, seeds, tasks, executor, workers, sets=None, sweeps=None,
               model=None) -> str:
    parts = [f"--scenario {scenario}"]
    if planners:
        parts.append(f"--planners {planners}")
    parts += [f"--schedulers {schedulers}", f"--seeds {seeds}", f"--tasks {tasks}", f"--executor {executor}",
              f"--workers {workers}"]
    parts += [f"--model {model}"] if model else []
    parts += [f"--set {shlex.quote(t)}" for t in sets or []] + [f"--sweep {shlex.quote(t)}" for t in sweeps or []]
    return " ".join(parts)
