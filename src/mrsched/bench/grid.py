"""The benchmark grid (docs/design.md §7): parse and validate planners × schedulers × seeds, and run one cell of it."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

from mrsched.errors import InputError

#: Columns of summary.csv that do not depend on timing for astar; for cbs/ecbs a wall-clock planner deadline can
#: fire (``fallbacks``) and, if the fallback plan differs, change any of them.
DETERMINISTIC_COLUMNS = (
    "planner", "scheduler", "seed", "scenario", "tasks", "tasks_done", "completion_s", "waiting_s", "dapi",
    "dapi_task", "held_s", "dapi_with_hold", "mean_completion_s", "mean_waiting_s", "mean_dapi", "makespan_s",
    "throughput_per_h", "collisions", "blocked_moves", "replans", "deadlock_replans", "fallbacks", "planner_calls",
    "sim_time_s",
)

#: summary.csv column order: identification, the paper's sums, then everything else the run reports.
SUMMARY_COLUMNS = (
    "planner", "scheduler", "seed", "scenario", "tasks", "tasks_done", "completion_s", "waiting_s", "dapi",
    "dapi_task", "held_s", "dapi_with_hold", "mean_completion_s", "mean_waiting_s", "mean_dapi", "makespan_s",
    "throughput_per_h", "mean_allocation_delay_s", "mean_travel_s", "mean_loading_s", "mean_held_s",
    "mean_transfer_s", "collisions",
    "blocked_moves", "replans", "deadlock_replans", "fallbacks", "planner_calls", "planner_time_s", "sim_time_s",
    "wall_s",
)

DEFAULT_PLANNERS = ("astar", "cbs", "ecbs")
#: Tasks per run in the paper (paper_facts.json ``tasks``): its Tables II–IV are sums over them.
PAPER_TASKS = 200

#: Bounds that stop a typo (``--seeds 0-99999999``) from building a grid no machine could run.
MAX_SEEDS = 100_000
MAX_RUNS = 1_000_000

#: Below this many seeds per cell a 95 % t-interval is too wide and too unstable to compare schedulers by.
FEW_SEEDS = 5


def seeds_text(n_min: int, n_max: int) -> str:
    """``"10 seeds"``, ``"3–5 seeds"``; marked ``(few: intervals unreliable)`` below ``FEW_SEEDS``."""
    n = f"{n_min}" if n_min == n_max else f"{n_min}–{n_max}"
    word = "seed" if n_max == 1 else "seeds"
    return f"{n} {word}" + (" (few: intervals unreliable)" if n_min < FEW_SEEDS else "")
DEFAULT_SCHEDULERS = ("fcfs", "rm", "mi", "darts")


@dataclass(frozen=True)
class SchedulerSpec:
    """A scheduler as named in the grid: its label (``darts:discount=0.95``), registry name and options."""

    label: str
    name: str
    options: tuple[tuple[str, str], ...] = ()

    @property
    def options_dict(self) -> dict[str, str]:
        return dict(self.options)


@dataclass(frozen=True)
class RunSpec:
    """One cell of the grid: everything a worker process needs to simulate it."""

    scenario: str
    planner: str
    scheduler: SchedulerSpec
    seed: int
    tasks: int
    planner_options: tuple[tuple[str, Any], ...] = ()
    #: Scenario field overrides (TOML path → value): the fixed ``--set`` ones, then this cell's ``--sweep`` values.
    overrides: tuple[tuple[str, Any], ...] = ()
    #: The swept keys of ``overrides`` and their values here: one summary.csv column each.
    sweep: tuple[tuple[str, Any], ...] = ()
    allocator: str = "auction"  # docs/design.md §4


@dataclass
class ExperimentGrid:
    """A validated benchmark grid of experiments: the runs in a fixed order (planner, scheduler, seed)."""

    scenario: str
    planners: list[str]
    schedulers: list[SchedulerSpec]
    seeds: list[int]
    tasks: int
    planner_options: dict[str, dict[str, Any]] = field(default_factory=dict)
    overrides: dict[str, Any] = field(default_factory=dict)  # --set, applied to every run
    sweep: dict[str, list[Any]] = field(default_factory=dict)  # --sweep axes, in the order given
    allocator: str = "auction"  # --allocator, for every run

    def n_runs(self) -> int:
        n = len(self.planners) * len(self.schedulers) * len(self.seeds)
        for values in self.sweep.values():
            n *= len(values)
        return n

    def to_dict(self) -> dict[str, Any]:
        """grid.json: everything that defines the grid, so that any cell of summary.csv can be rerun."""
        return {"scenario": self.scenario, "overrides": dict(self.overrides), "sweep": dict(self.sweep),
                "planners": list(self.planners), "schedulers": [s.label for s in self.schedulers],
                "seeds": list(self.seeds), "tasks": self.tasks, "planner_options": dict(self.planner_options),
                "allocator": self.allocator}

    def sweep_points(self) -> list[tuple[tuple[str, Any], ...]]:
        """Every combination of the swept values (one empty point without a sweep), first axis slowest."""
        import itertools

        keys = list(self.sweep)
        return [tuple(zip(keys, combo, strict=True)) for combo in itertools.product(*self.sweep.values())]

    @property
    def with_paper(self) -> bool:
        """Whether the paper's figures apply: its scenario, unchanged by ``--set`` or ``--sweep``, and its task
        count (its sums are over 200 tasks; a 50-task run's sums are not comparable)."""
        return self.scenario == "paper" and not self.overrides and not self.sweep and self.tasks == PAPER_TASKS

    def labelled(self, frame):
        """``frame`` (summary or task rows) with each sweep point folded into the planner label, e.g.
        ``astar · delay_prob=0.05``, so that tables, paired tests (by seed within a point) and plots, which
        group by planner × scheduler, show the sweep axis. Unchanged without a sweep."""
        if not self.sweep or frame.empty:
            return frame
        short = [k.rsplit(".", 1)[-1] for k in self.sweep]
        names = short if len(set(short)) == len(short) else list(self.sweep)
        out = frame.copy()
        label = out["planner"].astype(str)
        for key, name in zip(self.sweep, names, strict=True):
            label = label + (" · " if name == names[0] else ", ") + f"{name}=" + out[key].astype(str)
        out["planner"] = label
        return out

    def runs(self) -> list[RunSpec]:
        """planner × scheduler × sweep point × seed, seeds innermost."""
        return [
            RunSpec(self.scenario, p, s, seed, self.tasks, tuple(sorted(self.planner_options.get(p, {}).items())),
                    tuple({**self.overrides, **dict(point)}.items()), point, self.allocator)
            for p in self.planners for s in self.schedulers for point in self.sweep_points() for seed in self.seeds
        ]


def parse_seeds(text: str) -> list[int]:
    """``"0-9"``, ``"3"`` or ``"0,2,5-7"`` → sorted distinct non-negative seeds; InputError otherwise."""
    seeds: set[int] = set()
    parts = [p.strip() for p in str(text).split(",")]
    if not any(parts):
        raise InputError("no seeds given; use e.g. 0-9 or 0,3,5", where="--seeds")
    for part in parts:
        m = re.fullmatch(r"(\d+)(?:\s*-\s*(\d+))?", part)
        if m is None:
            raise InputError(f"bad seed or range {part!r}; use e.g. 0-9 or 0,3,5", where="--seeds")
        lo = int(m.group(1))
        hi = int(m.group(2)) if m.group(2) is not None else lo
        if hi < lo:
            raise InputError(f"empty range {part!r} (end before start)", where="--seeds")
        if hi - lo + 1 + len(seeds) > MAX_SEEDS:
            raise InputError(f"more than {MAX_SEEDS:,} seeds in {text!r}", where="--seeds")
        seeds.update(range(lo, hi + 1))
    return sorted(seeds)


def _split_names(text: str) -> list[str]:
    items = [p.strip() for p in str(text).split(",")]
    if not any(items):
        return []
    out: list[str] = []
    for item in items:
        # A piece starting with a digit continues the previous option value (e.g. ``darts:prior=2,3``).
        if out and item and (item[0].isdigit() or item[0] in ".-"):
            out[-1] = f"{out[-1]},{item}"
        elif item:
            out.append(item)
        else:
            raise InputError(f"empty name in {text!r}")
    return out


def parse_scheduler(text: str) -> SchedulerSpec:
    """``"darts"`` or ``"darts:discount=0.95:epsilon=0.05"`` → SchedulerSpec (name checked, options not yet)."""
    from mrsched.scheduling import parse_scheduler_spec

    name, options = parse_scheduler_spec(text)
    label = name + "".join(f":{k}={v}" for k, v in options)
    return SchedulerSpec(label=label, name=name, options=options)


def planner_label(text: str) -> str:
    """``"cbs"`` or ``"cbs: replan=all"`` → the planner's label in the grid (``cbs:replan=all``): its registry name
    and its own options in the ``name:key=value`` form ``mrsched run --planner`` takes (not checked yet)."""
    from mrsched.planning import parse_planner_spec

    try:
        name, options = parse_planner_spec(text)
    except InputError as e:
        raise InputError(str(e)[len(e.where or "") + 2:] if e.where else str(e), where="--planners") from None
    return name + "".join(f":{k}={v}" for k, v in options.items())


def default_planners() -> list[str]:
    """The paper's planners that are registered in this install (astar always; cbs, ecbs once they exist)."""
    from mrsched.planning import PLANNERS

    return [p for p in DEFAULT_PLANNERS if p in PLANNERS]


def default_planner_options(planner: str, time_limit_s: float = 10.0, w: float | None = None) -> dict[str, Any]:
    """Planner options as ``mrsched run`` passes them (built by :func:`mrsched.planning.options.planner_options`)."""
    from mrsched.planning.options import cli_planner_options

    return cli_planner_options(planner, time_limit_s=time_limit_s, w=w)


def make_grid(
    *,
    scenario: str = "paper",
    planners: str | list[str] | None = None,
    schedulers: str | list[str] | None = None,
    seeds: str | list[int] = "0-9",
    tasks: int = 200,
    time_limit_s: float = 10.0,
    w: float | None = None,
    sets: list[str] | None = None,
    sweeps: list[str] | None = None,
    allocator: str = "auction",
    model: str | None = None,
) -> ExperimentGrid:
    """Parse and validate every name and value of a grid before anything runs; InputError on the first problem.

    ``sets`` are ``--set KEY=VALUE`` scenario overrides for every run; ``sweeps`` are ``--sweep KEY=V1,V2``
    axes (mrsched.world.overrides). Every sweep point's scenario is built and validated here. ``model`` (the
    ``--model`` flag: grid, kinematic) is the override ``execution.model`` for every run, as ``run --executor``.
    """
    from mrsched import registry
    from mrsched.planning import PLANNERS, make_planner
    from mrsched.planning.options import grid_planner_options
    from mrsched.registry import OptionError
    from mrsched.scheduling import make_scheduler
    from mrsched.tasks.allocation import check_allocator
    from mrsched.world.builtin import load_scenario

    if not isinstance(tasks, int) or isinstance(tasks, bool) or tasks < 1:
        raise InputError(f"must be a positive integer, got {tasks!r}", where="--tasks")
    from mrsched.world.execution import off_as_zero
    from mrsched.world.overrides import parse_sets, parse_sweep

    overrides = off_as_zero(parse_sets(sets))  # a kinematic factor's inf (off) kept as 0: JSON has no inf
    sweep: dict[str, list[Any]] = {}
    for text in sweeps or []:
        key, values = parse_sweep(text)
        if key in sweep:
            raise InputError("key swept twice", where=f"--sweep {text}")
        sweep[key] = [off_as_zero({key: v})[key] for v in values]
    if model is not None:  # recorded as the override it is (grid.json), as run's --executor
        from mrsched.sim.executor import check_executor

        overrides.pop("execution.model", None)  # and last among them, as a --set it replaces
        overrides["execution.model"] = check_executor(model, "--model", "model")
    sc = load_scenario(scenario, overrides)
    for key, values in sweep.items():
        for v in values:
            _check_point(scenario, {**overrides, key: v}, key, v)
    if planners is None:
        plist = default_planners()
    else:
        plist = _split_names(planners) if isinstance(planners, str) else list(planners)
    if not plist:
        raise InputError("no planners given", where="--planners")
    plist = [planner_label(p) for p in plist]  # "cbs:replan=all": the label summary.csv and the tables use
    for p in plist:
        if p.partition(":")[0] not in PLANNERS:
            registry.entry("planner", p.partition(":")[0])  # OptionError (field planner) naming the nearest name
    # --w goes to the planners that take it (ECBS); one that no planner of the grid takes is refused
    popts = grid_planner_options(plist, time_limit_s=time_limit_s, w=w)
    for p in plist:  # every planner is built once here, so a bad option is refused before any run
        try:
            make_planner(p, **popts[p])
        except OptionError:
            raise  # names its field (planner, planner.<option>); the CLI names the flag
        except InputError as e:
            if e.where and e.where != "--planner":
                raise
            msg = str(e)[len(e.where) + 2:] if e.where else str(e)
            raise InputError(f"{p}: {msg}", where="--planners") from None
    slist = _split_names(schedulers) if isinstance(schedulers, str) else list(schedulers or DEFAULT_SCHEDULERS)
    if not slist:
        raise InputError("no schedulers given", where="--schedulers")
    specs: list[SchedulerSpec] = []
    for text in slist:
        try:
            spec = parse_scheduler(text)
            make_scheduler(spec.name, true_p=sc.p, **spec.options_dict)  # options checked here
        except OptionError:
            raise  # names its field (scheduler, scheduler.<option>); the CLI names the flag
        except InputError as e:
            raise InputError(str(e), where="--schedulers") from None
        specs.append(spec)
    seed_list = parse_seeds(seeds) if isinstance(seeds, str) else sorted(set(seeds))
    if not seed_list or any(not isinstance(s, int) or s < 0 for s in seed_list):
        raise InputError(f"seeds must be non-negative integers, got {seeds!r}", where="--seeds")
    grid = ExperimentGrid(scenario=scenario, planners=_dedup(plist), schedulers=_dedup(specs), seeds=seed_list,
                tasks=tasks, planner_options=popts, overrides=overrides, sweep=sweep,
                allocator=check_allocator(allocator))
    if grid.n_runs() > MAX_RUNS:
        raise InputError(f"{grid.n_runs():,} runs (planners × schedulers × sweep values × seeds); at most {MAX_RUNS:,}",
                         where="--seeds")
    return grid


def _check_point(scenario: str, overrides: dict[str, Any], key: str, value: Any) -> None:
    """Build one sweep value's scenario; a bad value is reported as the ``--sweep`` that gave it."""
    from mrsched.world.builtin import load_scenario
    from mrsched.world.overrides import format_value

    try:
        load_scenario(scenario, overrides)
    except InputError as e:
        where = e.where or ""
        msg = str(e)[len(where) + 2:] if where else str(e)
        if where.startswith(f"--set {key}="):
            raise InputError(msg, where=f"--sweep {key}={format_value(value)}") from None
        raise


def _cell_value(value: Any) -> Any:
    """A swept value as a summary.csv cell: numbers and strings as they are, lists as their TOML text."""
    from mrsched.world.overrides import format_value

    return value if isinstance(value, (int, float, str)) else format_value(value)


def _dedup(items: list) -> list:
    seen: list = []
    for x in items:
        if x not in seen:
            seen.append(x)
    return seen


def run_one(spec: RunSpec) -> dict[str, Any]:
    """Simulate one grid cell; returns its summary row, its task rows and the bandit's estimates (picklable)."""
    from mrsched.sim import SimConfig, run
    from mrsched.sim.metrics import task_row
    from mrsched.world.builtin import load_scenario

    scenario = load_scenario(spec.scenario, dict(spec.overrides)) if spec.overrides else spec.scenario
    cfg = SimConfig(scenario=scenario, planner=spec.planner, scheduler=spec.scheduler.name, tasks=spec.tasks,
                    seed=spec.seed, planner_options=dict(spec.planner_options),
                    scheduler_options=spec.scheduler.options_dict, allocator=spec.allocator)
    res = run(cfg)
    ident = {"planner": spec.planner, "scheduler": spec.scheduler.label, "seed": spec.seed,
             "scenario": spec.scenario, **{k: _cell_value(v) for k, v in spec.sweep}}
    summary = {**res.summary, **ident, "allocator": spec.allocator}
    rows = [{**ident, **task_row(rec)} for rec in res.records]
    estimates = [
        {**ident, "t": e["t"], "task": e["task"], "group": g + 1, "estimate": float(v)}
        for e in res.estimates for g, v in enumerate(e.get("estimates", []))
    ]
    return {"summary": summary, "tasks": rows, "estimates": estimates}
