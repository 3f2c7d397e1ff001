"""The paper's Tables II–IV held against ours cell by cell, a fit search over the operating points the paper does
not fix, and the planner-gap table (issue 22).

Usage (every subcommand takes ``--workers`` and writes only below ``--out``, default docs/results/paper-tables)::

    python benchmarks/paper_tables.py cells --name grid --set execution.model=grid --seeds 0-29
    python benchmarks/paper_tables.py cells --name grid --from docs/results/summary.csv   # recorded runs
    python benchmarks/paper_tables.py fit --model kinematic --seeds 0-2 --final-seeds 0-29
    python benchmarks/paper_tables.py gap --seeds 0-29
    python benchmarks/paper_tables.py compare grid kinematic-fit

- ``cells``: the paper's 12 cells (astar, cbs, ecbs × fcfs, rm, mi, darts) at one operating point (``--set``
  scenario overrides, as ``mrsched bench --set``) for N seeds — the same seed gives the same task stream in every
  cell — and, in ``OUT/NAME/``: ``cells.csv`` (the 36 numbers: paper, our mean and 95 % CI, relative error),
  ``ranks.csv`` (per planner and table the paper's order of the schedulers, ours, Kendall τ between them),
  ``ratios.csv`` (DAPI / Σ waiting per planner × scheduler, ours and the paper's), ``tables.md``, ``tables.tex``
  and the runs' ``summary.csv``.
- ``fit``: a greedy coordinate search from the calibrated point over the axes of ``AXES`` that this build's
  scenario accepts (arrival rate, bay size, hold policy, planning latency, delays, the kinematic parameters), a
  few seeds per point; objective: the mean absolute relative error over the 36 numbers. ``OUT/fit/search.csv``
  and ``search.md`` list every point; the best is re-run with ``--final-seeds`` as ``cells`` into
  ``OUT/NAME/`` (default ``kinematic-fit``).
- ``gap``: with the kinematic model, Σ completion of cbs − astar and ecbs − astar paired by seed, one factor at
  a time and all together (``FACTORS``; a factor this build's scenario does not accept is left out and named),
  in ``OUT/gap/gap.csv`` and ``gap.md``.
- ``compare``: the 36 numbers of the paper beside two or more ``cells`` directories, with the rank agreement,
  in ``OUT/compare.md``.

Runs go through the bench package's runner (``make_grid`` / ``run_grid``); every run's summary row is kept in
``OUT/runs/<point>.csv`` (the point's overrides in ``OUT/runs/<point>.json``), and a later command reuses rows
it finds there, so a table can be rebuilt without rerunning it.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import sys
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from scipy import stats

from mrsched.bench import tables as bench_tables
from mrsched.bench.paper_facts import PAPER_TABLES, paper_ratio
from mrsched.bench.stats import paired, t_interval
from mrsched.errors import InputError

PLANNERS = ("astar", "cbs", "ecbs")
SCHEDULERS = ("fcfs", "rm", "mi", "darts")  # ours; the paper's row names are bench.tables.PAPER_NAMES
METRICS = tuple((num, col, key) for num, col, _title, key in bench_tables.TABLES)  # II, III, IV
OUT = Path("docs/results/paper-tables")

#: The aisle cells in front of each drop point's bay where robots queue with ``hold = "queue"`` (x = 22, one
#: column west of the lane along the bays; six per drop point, the bay's rows), as ``--set`` overrides.
QUEUE_CELLS = {f"drops[{j}].queue": [[22, r] for r in rows]
               for j, rows in enumerate((range(3, 9), range(11, 17), range(19, 25)))}
QUEUE = {"stations.hold": "queue", **QUEUE_CELLS}

#: Fit-search axes: name, the overrides of each value (the first value is the calibrated default, where the
#: search starts). An axis whose keys this build's scenario refuses is skipped and reported. ``cell_m`` must stay
#: at least two radii, so the 0.2 m cell comes with a 0.1 m robot. ``radius_m`` enters only the safety check
#: (centre distance >= 2 radii; cells keep robots apart), never a motion time: its points repeat the others.
AXES: tuple[tuple[str, tuple[tuple[str, dict[str, Any]], ...]], ...] = (
    ("arrival rate", (("0.0285", {}), ("0.025", {"task.arrival_rate_per_s": 0.025}),
                      ("0.032", {"task.arrival_rate_per_s": 0.032}))),
    ("v_max", (("0.22 m/s", {}), ("0.3 m/s", {"kinematics.v_max": 0.3}), ("0.4 m/s", {"kinematics.v_max": 0.4}))),
    ("cell_m", (("0.25 m", {}), ("0.2 m (radius 0.1 m)", {"kinematics.cell_m": 0.2, "kinematics.radius_m": 0.1}),
                ("0.35 m", {"kinematics.cell_m": 0.35}))),
    ("hold", (("at_pickup", {}), ("queue", QUEUE))),
    ("bay size", (("6", {}), ("4", {f"drops[{j}].bay": [[24, r] for r in rows]
                                    for j, rows in enumerate((range(3, 7), range(11, 15), range(19, 23)))}))),
    ("a_max", (("0.5 m/s²", {}), ("1.5 m/s²", {"kinematics.a_max": 1.5}))),
    ("turn_rate", (("2.84 rad/s", {}), ("off", {"kinematics.turn_rate": 0}))),
    ("planning latency", (("0", {}), ("2 s/kexp", {"execution.planning_latency_s_per_kexp": 2.0}))),
    ("radius_m", (("0.11 m", {}), ("0.08 m", {"kinematics.radius_m": 0.08}))),
)

#: Planner-gap factors beyond the robot's motion, each as the overrides that switch it on.
EXTRA_FACTORS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("blocking planning (2 s/kexp)", {"execution.planning_latency_s_per_kexp": 2.0}),
    ("physical queues", QUEUE),
    ("delays (p = 0.05)", {"execution.delay_prob": 0.05}),
)
#: The kinematic model with the turn cost and the acceleration switched off (its ``[kinematics]`` "off" values).
TURN_OFF = {"kinematics.turn_rate": 0}  # 0 (or inf): turning costs no time
ACCEL_OFF = {"kinematics.a_max": 0}  # 0 (or inf): top speed at once


def gap_factors() -> tuple[list[tuple[str, dict[str, Any]]], list[tuple[str, str]]]:
    """The planner-gap rows (name, overrides) this build can run, and the rows it cannot with the reason.

    With turn cost and acceleration switchable: every factor alone on the bare kinematic model, then all together.
    Without: the kinematic model as it is (turn cost and acceleration on), each other factor on top of it, all
    together; the grid model is the reference in both."""
    kin = {"execution.model": "kinematic"}
    rows: list[tuple[str, dict[str, Any]]] = []
    left_out: list[tuple[str, str]] = []
    off_refused = accepted({**kin, **TURN_OFF, **ACCEL_OFF})
    every = {k: v for _n, ov in EXTRA_FACTORS for k, v in ov.items()}
    if off_refused is None:
        bare = {**kin, **TURN_OFF, **ACCEL_OFF}
        rows += [("kinematic, no factor (constant speed, no turn cost)", bare),
                 ("turn cost alone", {**kin, **ACCEL_OFF}), ("acceleration alone", {**kin, **TURN_OFF})]
        rows += [(f"{n} alone", {**bare, **ov}) for n, ov in EXTRA_FACTORS]
    else:
        left_out += [(n, off_refused) for n in ("kinematic, no factor", "turn cost alone", "acceleration alone")]
        left_out += [(f"{n} alone (on the bare kinematic model)", off_refused) for n, _ov in EXTRA_FACTORS]
    rows.append(("kinematic model (turn cost + acceleration)", kin))
    if off_refused is not None:
        rows += [(f"kinematic + {n}", {**kin, **ov}) for n, ov in EXTRA_FACTORS]
    rows.append(("all together (kinematic + " + " + ".join(n for n, _ov in EXTRA_FACTORS) + ")", {**kin, **every}))
    rows.append(("grid model (a cell a second; reference)", {"execution.model": "grid"}))
    runnable = []
    for name, ov in rows:
        why = accepted(ov)
        if why:
            left_out.append((name, why))
        else:
            runnable.append((name, ov))
    return runnable, left_out


# ---------------------------------------------------------------------------------------------------------------
# The tables, from summary rows (one per run: planner, scheduler, seed, completion_s, waiting_s, dapi)


def cell_frame(summary: pd.DataFrame) -> pd.DataFrame:
    """The 36 numbers: table, metric, planner, scheduler, paper, mean, ci_low, ci_high, n, rel_err.

    ``rel_err`` = (our mean − paper) / paper. A cell that was not run has n = 0 and NaN values."""
    rows = []
    for num, col, key in METRICS:
        for p in PLANNERS:
            for s in SCHEDULERS:
                vals = summary.loc[(summary["planner"] == p) & (summary["scheduler"] == s), col].to_numpy()
                iv = t_interval(vals)
                paper = PAPER_TABLES[key][bench_tables.PAPER_NAMES[s]][p]
                rows.append({"table": num, "metric": col, "planner": p, "scheduler": s, "paper": paper,
                             "mean": iv.mean, "ci_low": iv.low, "ci_high": iv.high, "n": iv.n,
                             "rel_err": (iv.mean - paper) / paper if iv.n else math.nan})
    return pd.DataFrame(rows)


def order(values: dict[str, float]) -> tuple[str, ...]:
    """The schedulers lowest first (a tie keeps SCHEDULERS' order)."""
    return tuple(sorted(values, key=lambda s: (values[s], SCHEDULERS.index(s))))


def rank_frame(cells: pd.DataFrame) -> pd.DataFrame:
    """Per table and planner: the paper's order of the four schedulers, ours (by means), Kendall τ and its p."""
    rows = []
    for num, col, _key in METRICS:
        for p in PLANNERS:
            sub = cells[(cells["table"] == num) & (cells["planner"] == p)].set_index("scheduler")
            if any(s not in sub.index for s in SCHEDULERS) or sub.loc[list(SCHEDULERS), "mean"].isna().any():
                continue
            sub = sub.loc[list(SCHEDULERS)]
            tau = stats.kendalltau(sub["paper"].to_numpy(), sub["mean"].to_numpy())
            rows.append({"table": num, "metric": col, "planner": p,
                         "paper_order": " < ".join(order(sub["paper"].to_dict())),
                         "our_order": " < ".join(order(sub["mean"].to_dict())),
                         "kendall_tau": float(tau.statistic), "p": float(tau.pvalue),
                         "same_best": order(sub["paper"].to_dict())[0] == order(sub["mean"].to_dict())[0]})
    return pd.DataFrame(rows)


def ratio_frame(summary: pd.DataFrame) -> pd.DataFrame:
    """DAPI / Σ waiting per planner × scheduler: the mean over seeds of each run's ratio (95 % CI), the paper's."""
    rows = []
    for p in PLANNERS:
        for s in SCHEDULERS:
            sub = summary[(summary["planner"] == p) & (summary["scheduler"] == s)]
            iv = t_interval((sub["dapi"] / sub["waiting_s"]).to_numpy())
            rows.append({"planner": p, "scheduler": s, "mean": iv.mean, "ci_low": iv.low, "ci_high": iv.high,
                         "n": iv.n, "paper": paper_ratio(bench_tables.PAPER_NAMES[s], p)})
    return pd.DataFrame(rows)


@dataclass(frozen=True)
class Fit:
    """How close one operating point comes to the paper: over the cells that were run."""

    mare: float  # mean |relative error| over the 36 numbers
    max_abs_err: float
    mean_tau: float  # mean Kendall τ over the 9 columns (table × planner)
    same_order: int  # columns whose order of the four schedulers is the paper's
    same_best: int  # columns whose lowest scheduler is the paper's


def fit_of(cells: pd.DataFrame) -> Fit:
    ranks = rank_frame(cells)
    err = cells["rel_err"].abs()
    return Fit(float(err.mean()), float(err.max()), float(ranks["kendall_tau"].mean()),
               int((ranks["paper_order"] == ranks["our_order"]).sum()), int(ranks["same_best"].sum()))


def gap_frame(summaries: Sequence[tuple[str, pd.DataFrame]], scheduler: str = "fcfs") -> pd.DataFrame:
    """Per factor row: Σ completion of cbs − astar and ecbs − astar, paired by seed (mean, 95 % CI, p, n), on the
    seeds every planner of the row ran (``astar``: its mean over those seeds)."""
    rows = []
    for name, summary in summaries:
        sub = summary[summary["scheduler"] == scheduler]
        wide = sub.pivot_table(index="seed", columns="planner", values="completion_s", aggfunc="first").dropna()
        row: dict[str, Any] = {"factor": name, "scheduler": scheduler,
                               "astar": float(wide["astar"].mean()) if "astar" in wide else math.nan}
        for p in ("cbs", "ecbs"):
            if p not in wide or "astar" not in wide:
                row.update({f"{p}_minus_astar": math.nan, f"{p}_ci_low": math.nan, f"{p}_ci_high": math.nan,
                            f"{p}_p": math.nan, f"{p}_n": 0})
                continue
            both = wide[[p, "astar"]].dropna()
            r = paired(both[p].to_numpy(), both["astar"].to_numpy())
            row.update({f"{p}_minus_astar": r.diff.mean, f"{p}_ci_low": r.diff.low, f"{p}_ci_high": r.diff.high,
                        f"{p}_p": r.p_t, f"{p}_n": r.diff.n})
        rows.append(row)
    return pd.DataFrame(rows)


# ---------------------------------------------------------------------------------------------------------------
# Markdown


def _f(x: float, digits: int = 0) -> str:
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:,.{digits}f}"


def _pct(x: float) -> str:
    return "—" if math.isnan(x) else f"{100 * x:+.1f} %"


def cells_markdown(cells: pd.DataFrame, ranks: pd.DataFrame, ratios: pd.DataFrame) -> list[str]:
    fit = fit_of(cells)
    n = int(cells["n"].min())
    lines = [f"Seeds per cell: {n}. Ours: mean ± half-width of the 95 % t-interval over seeds of the sum over a run's "
             "tasks (s); paper: its single run; error: (ours − paper) / paper.", "",
             f"**Fit**: mean |relative error| over the 36 numbers {100 * fit.mare:.1f} % (largest "
             f"{100 * fit.max_abs_err:.1f} %); mean Kendall τ over the 9 columns {fit.mean_tau:+.2f}; the paper's "
             f"exact order in {fit.same_order} of 9 columns, its lowest scheduler first in {fit.same_best} of 9.", ""]
    for num, _col, key in METRICS:
        title = next(t for n_, _c, t, k in bench_tables.TABLES if k == key)
        lines += [f"## Table {num}: {title}", "", "| scheduler | planner | paper | ours | error |",
                  "|---|---|---:|---:|---:|"]
        for s in SCHEDULERS:
            for p in PLANNERS:
                c = cells[(cells["table"] == num) & (cells["planner"] == p) & (cells["scheduler"] == s)].iloc[0]
                half = (c["ci_high"] - c["ci_low"]) / 2
                lines.append(f"| {bench_tables.PAPER_ROWS[s]} | {p} | {_f(c['paper'])} | {_f(c['mean'])} ± {_f(half)} "
                             f"| {_pct(c['rel_err'])} |")
        lines.append("")
    lines += ["## Rank order of the schedulers (lowest first) and Kendall τ against the paper's", "",
              "| table | planner | paper | ours | τ |", "|---|---|---|---|---:|"]
    for r in ranks.itertuples():
        lines.append(f"| {r.table} | {r.planner} | {r.paper_order} | {r.our_order} | {r.kendall_tau:+.2f} |")
    lines += ["", "## DAPI / Σ waiting per scheduler (mean over seeds of each run's ratio ± 95 % CI; paper)", "",
              "| scheduler | " + " | ".join(PLANNERS) + " |", "|---|" + "---:|" * len(PLANNERS)]
    for s in SCHEDULERS:
        parts = []
        for p in PLANNERS:
            r = ratios[(ratios["planner"] == p) & (ratios["scheduler"] == s)].iloc[0]
            parts.append(f"{r['mean']:.3f} ± {(r['ci_high'] - r['ci_low']) / 2:.3f} ({r['paper']:.3f})")
        lines.append(f"| {bench_tables.PAPER_ROWS[s]} | " + " | ".join(parts) + " |")
    return [*lines, ""]


def gap_markdown(gap: pd.DataFrame) -> list[str]:
    lines = ["| factor | Σ completion astar | cbs − astar [95 % CI], p | ecbs − astar [95 % CI], p | seeds |",
             "|---|---:|---|---|---:|"]
    for r in gap.to_dict("records"):
        parts = [f"{_f(r[f'{p}_minus_astar'])} [{_f(r[f'{p}_ci_low'])}, {_f(r[f'{p}_ci_high'])}], "
                 f"p = {r[f'{p}_p']:.2g}" for p in ("cbs", "ecbs")]
        lines.append(f"| {r['factor']} | {_f(r['astar'])} | {parts[0]} | {parts[1]} | {r['cbs_n']} |")
    return lines


# ---------------------------------------------------------------------------------------------------------------
# Running: the bench package's runner, with every run's summary row kept per operating point


def point_key(overrides: dict[str, Any]) -> str:
    """A short stable name for an operating point (its overrides, sorted, as JSON)."""
    text = json.dumps(overrides, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def accepted(overrides: dict[str, Any]) -> str | None:
    """None if this build's paper scenario takes ``overrides``; else the one-line reason it refuses them."""
    from mrsched.world.builtin import load_scenario

    try:
        load_scenario("paper", dict(overrides))
    except InputError as e:
        return str(e)
    return None


def measure(out: Path, overrides: dict[str, Any], seeds: list[int], workers: int,
            planners: Iterable[str] = PLANNERS, schedulers: Iterable[str] = SCHEDULERS) -> pd.DataFrame:
    """Summary rows of planners × schedulers × seeds at one operating point: those already in
    ``out/runs/<point>.csv`` are reused, the missing ones run (bench runner, local executor) and appended.
    With ``workers`` = 0 nothing runs: the rows already kept (a table of what was measured so far)."""
    from mrsched.bench.executors import execute
    from mrsched.bench.grid import make_grid
    from mrsched.world.overrides import format_value

    runs = out / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    key = point_key(overrides)
    path = runs / f"{key}.csv"
    (runs / f"{key}.json").write_text(json.dumps(overrides, sort_keys=True, indent=1) + "\n")
    have = pd.read_csv(path) if path.is_file() else pd.DataFrame(columns=["planner", "scheduler", "seed"])
    done = set(zip(have["planner"], have["scheduler"], have["seed"].astype(int), strict=True))
    planners, schedulers = list(planners), list(schedulers)
    sets = [f"{k}={format_value(v)}" for k, v in overrides.items()]
    todo = sorted({s for s in seeds for p in planners for sc in schedulers if (p, sc, s) not in done})
    if todo and workers > 0:  # one grid over the seeds some cell still lacks; each finished run is kept at once
        grid = make_grid(planners=",".join(planners), schedulers=",".join(schedulers), seeds=todo, sets=sets)
        t0 = time.perf_counter()
        fresh: list[pd.DataFrame] = []

        specs = list(grid.runs())
        bar = Progress(TextColumn(f"point {key}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
        task = bar.add_task("runs", total=len(specs))

        def keep(spec: Any, result: dict[str, Any]) -> None:
            bar.advance(task)
            if "failed" in result:
                print(f"  point {key}: {spec.planner} {spec.scheduler.label} seed {spec.seed} failed: "
                      f"{result['failed']}", flush=True)
                return
            if (spec.planner, spec.scheduler.label, spec.seed) in done:
                return
            fresh.append(pd.DataFrame([result["summary"]]))  # the run's summary row (no offline bound: not used)
            _save(path, fresh)

        with bar:
            execute(specs, "local", workers, None, keep)
        print(f"  point {key}: {len(fresh)} runs, {time.perf_counter() - t0:.0f} s "
              f"(load {os.getloadavg()[0]:.1f})", flush=True)
        have = pd.read_csv(path) if path.is_file() else have
    want = have["planner"].isin(planners) & have["scheduler"].isin(schedulers) & have["seed"].astype(int).isin(seeds)
    return have[want].reset_index(drop=True)


def _save(path: Path, fresh: list[pd.DataFrame]) -> None:
    """Append the newest of ``fresh`` to ``path`` (re-read first: another command may share the point)."""
    now = pd.read_csv(path) if path.is_file() else None
    frame = pd.concat([f for f in (now, fresh[-1]) if f is not None], ignore_index=True)
    tmp = path.with_suffix(".csv.tmp")
    frame.drop_duplicates(["planner", "scheduler", "seed"]).to_csv(tmp, index=False)
    tmp.replace(path)


def meta_lines(command: str, extra: dict[str, str] | None = None) -> list[str]:
    from mrsched.machine import machine_info

    info = {"command": f"`{command}`", **machine_info(), "load average (1/5/15 min) at the end":
            " / ".join(f"{x:.2f}" for x in os.getloadavg()), **(extra or {})}
    return [f"- **{k}**: {v}" for k, v in info.items()] + [""]


def write_cells(out: Path, name: str, overrides: dict[str, Any], summary: pd.DataFrame, command: str,
                wall_s: float, recorded: Path | None = None) -> Fit:
    """``OUT/NAME/``: cells.csv, ranks.csv, ratios.csv, point.json, tables.md, tables.tex, and the runs'
    summary.csv unless they were ``recorded`` elsewhere (then tables.md names that file)."""
    d = out / name
    d.mkdir(parents=True, exist_ok=True)
    cells = cell_frame(summary)
    ranks = rank_frame(cells)
    ratios = ratio_frame(summary)
    cells.to_csv(d / "cells.csv", index=False)
    ranks.to_csv(d / "ranks.csv", index=False)
    ratios.to_csv(d / "ratios.csv", index=False)
    if recorded is None:
        summary.sort_values(["planner", "scheduler", "seed"]).to_csv(d / "summary.csv", index=False)
    (d / "point.json").write_text(json.dumps(overrides, sort_keys=True, indent=1) + "\n")
    head = [f"# The paper's Tables II–IV, cell by cell: {name}", "",
            *meta_lines(command, {"operating point (scenario overrides)": f"`{json.dumps(overrides)}`" if overrides
                                  else "the calibrated paper scenario",
                                  **({"runs": f"recorded in `{recorded}` (its tables.md has their command and "
                                      "revision)"} if recorded else {"wall time": f"{wall_s:.0f} s"})})]
    (d / "tables.md").write_text("\n".join(head + cells_markdown(cells, ranks, ratios)))
    (d / "tables.tex").write_text(bench_tables.latex(summary, with_paper=True) + "\n")
    return fit_of(cells)


def parse_sets(texts: list[str]) -> dict[str, Any]:
    from mrsched.world.overrides import parse_sets as parse

    return parse(texts)


def _seeds(text: str) -> list[int]:
    from mrsched.bench.grid import parse_seeds

    return parse_seeds(text)


def _command() -> str:
    return "python benchmarks/paper_tables.py " + " ".join(sys.argv[1:])


def cmd_cells(args: argparse.Namespace) -> int:
    overrides = parse_sets(args.set)
    t0 = time.perf_counter()
    if args.from_summary is not None:  # a recorded bench's runs (its own tables.md names its command)
        if not args.from_summary.is_file():
            raise InputError("no such file", where=f"--from {args.from_summary}")
        summary = pd.read_csv(args.from_summary)
        summary = summary[summary["seed"].isin(_seeds(args.seeds))]
    else:
        summary = measure(args.out, overrides, _seeds(args.seeds), args.workers)
    fit = write_cells(args.out, args.name, overrides, summary, _command(), time.perf_counter() - t0,
                      args.from_summary)
    print(f"{args.out / args.name}: MARE {100 * fit.mare:.1f} %, mean τ {fit.mean_tau:+.2f}")
    return 0


def cmd_fit(args: argparse.Namespace) -> int:
    base = {"execution.model": args.model}
    seeds = _seeds(args.seeds)
    planners = [p.strip() for p in args.planners.split(",")]
    skipped, axes = [], []
    wanted = [a.strip() for a in args.axes.split(",")] if args.axes else [n for n, _ in AXES]
    unknown = sorted(set(wanted) - {n for n, _ in AXES})
    if unknown:
        raise InputError(f"unknown axis {unknown[0]!r}; known: {', '.join(n for n, _ in AXES)}", where="--axes")
    for name, values in sorted((a for a in AXES if a[0] in wanted), key=lambda a: wanted.index(a[0])):
        refused = next((why for _v, ov in values if (why := accepted({**base, **ov}))), None)
        if refused:
            skipped.append((name, refused))
        else:
            axes.append((name, values))
    results: dict[str, tuple[dict[str, str], dict[str, Any], Fit]] = {}
    t0 = time.perf_counter()

    def evaluate(choice: dict[str, str]) -> Fit:
        ov = overrides_of(choice)
        k = point_key(ov)
        if k not in results:
            cells = cell_frame(measure(args.out, ov, seeds, args.workers, planners=planners))
            fit = fit_of(cells[cells["n"] > 0])
            results[k] = (dict(choice), ov, fit)
            write_search()
            print(f"{choice}: MARE {100 * fit.mare:.1f} %, τ {fit.mean_tau:+.2f}", flush=True)
        return results[k][2]

    def overrides_of(choice: dict[str, str]) -> dict[str, Any]:
        ov = dict(base)
        for name, values in axes:
            ov.update(dict(values)[choice[name]])
        return ov

    d = args.out / "fit"
    d.mkdir(parents=True, exist_ok=True)
    names = [n for n, _ in axes]

    def write_search() -> None:
        rows = [{**choice, "point": k, "mare": f.mare, "max_abs_err": f.max_abs_err, "mean_tau": f.mean_tau,
                 "same_order": f.same_order, "same_best": f.same_best, "seeds": len(seeds)}
                for k, (choice, _ov, f) in results.items()]
        frame = pd.DataFrame(rows).sort_values("mare")
        frame.to_csv(d / f"search-{args.model}.csv", index=False)
        md = [f"# Fit search, {args.model} model", "",
              *meta_lines(_command(), {"seeds per point": str(len(seeds)), "points": str(len(results)),
                                       "cells in the objective": f"{', '.join(planners)} × {', '.join(SCHEDULERS)} "
                                       f"× Tables II–IV ({12 * len(planners)} numbers)",
                                       "search wall time so far": f"{time.perf_counter() - t0:.0f} s"}),
              "Greedy coordinate search from the calibrated point: each axis in turn (in this order), every value "
              "with the others at the best so far, kept if the mean |relative error| (MARE) over the objective's "
              "numbers drops. Sorted best first.", "",
              "| " + " | ".join(names) + " | MARE | largest error | mean τ | paper's order | paper's best |",
              "|" + "---|" * len(names) + "---:|---:|---:|---:|---:|"]
        n_cols = 3 * len(planners)
        for r in frame.to_dict("records"):
            md.append("| " + " | ".join(str(r[n]) for n in names) + f" | {100 * r['mare']:.1f} % | "
                      f"{100 * r['max_abs_err']:.1f} % | {r['mean_tau']:+.2f} | {r['same_order']}/{n_cols} | "
                      f"{r['same_best']}/{n_cols} |")
        if skipped:
            md += ["", "Axes this build's scenario refuses (left out of the search):", ""]
            md += [f"- {name}: {why}" for name, why in skipped]
        (d / f"search-{args.model}.md").write_text("\n".join(md) + "\n")

    best = {name: values[0][0] for name, values in axes}
    best_fit = evaluate(best)
    for _round in range(args.rounds):
        improved = False
        for name, values in axes:
            for v, _ov in values:
                if v == best[name]:
                    continue
                trial = {**best, name: v}
                f = evaluate(trial)
                if f.mare < best_fit.mare:
                    best, best_fit, improved = trial, f, True
        if not improved:
            break
    ov = overrides_of(best)
    print(f"best {best}: MARE {100 * best_fit.mare:.1f} % at {len(seeds)} seeds; re-running at {args.final_seeds}")
    if args.final_seeds:
        t1 = time.perf_counter()
        summary = measure(args.out, ov, _seeds(args.final_seeds), args.workers)
        fit = write_cells(args.out, args.name or f"{args.model}-fit", ov, summary, _command(),
                          time.perf_counter() - t1)
        print(f"final: MARE {100 * fit.mare:.1f} %, mean τ {fit.mean_tau:+.2f}")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    """The fit at every point of a recorded ``mrsched bench --sweep`` (its summary.csv has one column per axis)."""
    if not args.summary.is_file():
        raise InputError("no such file", where=f"sweep {args.summary}")
    summary = pd.read_csv(args.summary)
    if args.axis not in summary:
        raise InputError(f"no column {args.axis!r}", where=f"sweep {args.summary}")
    rows = []
    for value, sub in summary.groupby(args.axis, sort=False):
        cells = cell_frame(sub)
        f = fit_of(cells[cells["n"] > 0])
        rows.append({args.axis: value, "cells": int((cells["n"] > 0).sum()), "seeds": int(sub["seed"].nunique()),
                     "mare": f.mare, "max_abs_err": f.max_abs_err, "mean_tau": f.mean_tau,
                     "same_order": f.same_order, "same_best": f.same_best})
    frame = pd.DataFrame(rows).sort_values("mare")
    d = args.out / "fit"
    d.mkdir(parents=True, exist_ok=True)
    name = args.name or args.axis.replace("[", "").replace("]", "").replace(".", "-")
    frame.to_csv(d / f"sweep-{name}.csv", index=False)
    md = [f"# Fit at each point of a recorded sweep: `{args.axis}`", "", *meta_lines(_command()),
          f"Runs: `{args.summary}` (its tables.md has their command). Objective as in the search: mean |relative "
          "error| over the cells that sweep ran.", "",
          f"| {args.axis} | cells | seeds | MARE | largest error | mean τ | paper's order | paper's best |",
          "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in frame.to_dict("records"):
        n_cols = r["cells"] // 4
        md.append(f"| {r[args.axis]} | {r['cells']} | {r['seeds']} | {100 * r['mare']:.1f} % | "
                  f"{100 * r['max_abs_err']:.1f} % | {r['mean_tau']:+.2f} | {r['same_order']}/{n_cols} | "
                  f"{r['same_best']}/{n_cols} |")
    (d / f"sweep-{name}.md").write_text("\n".join(md) + "\n")
    print("\n".join(md[-len(frame) - 2:]))
    return 0


def cmd_gap(args: argparse.Namespace) -> int:
    seeds = _seeds(args.seeds)
    rows = []
    t0 = time.perf_counter()
    factors, left_out = gap_factors()
    for name, ov in factors:
        print(f"{name}", flush=True)
        if args.grid_from is not None and ov == {"execution.model": "grid"}:  # the recorded grid runs
            rec = pd.read_csv(args.grid_from)
            rows.append((f"{name} (runs of `{args.grid_from}`)", rec[rec["seed"].isin(seeds)]))
            continue
        rows.append((name, measure(args.out, ov, seeds, args.workers, schedulers=[args.scheduler])))
    gap = gap_frame(rows, args.scheduler)
    d = args.out / "gap"
    d.mkdir(parents=True, exist_ok=True)
    gap.to_csv(d / "gap.csv", index=False)
    md = ["# Where the planner gap comes from: Σ completion, cbs − astar and ecbs − astar", "",
          *meta_lines(_command(), {"scheduler": args.scheduler, "wall time": f"{time.perf_counter() - t0:.0f} s"}),
          "Paired by seed (the same task stream for the three planners); mean difference with its 95 % t-interval "
          "and the paired t-test's p (raw). Positive: the coupled planner completes later than A*, as in the paper "
          "(+2,500 … +4,400 s there).", "", *gap_markdown(gap)]
    if left_out:
        md += ["", "Rows left out (this build's scenario refuses their settings):", ""]
        md += [f"- {name}: {why}" for name, why in left_out]
    (d / "gap.md").write_text("\n".join(md) + "\n")
    print("\n".join(gap_markdown(gap)))
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    frames = {n: pd.read_csv(args.out / n / "cells.csv") for n in args.names}
    first = next(iter(frames.values()))
    lines = ["# The paper's 36 numbers beside ours", "", *meta_lines(_command()),
             "Our mean over seeds (relative error to the paper's single run). Directories: "
             + ", ".join(f"`{n}/` ({int(f['n'].min())} seeds)" for n, f in frames.items()) + ".", "",
             "| table | scheduler | planner | paper | " + " | ".join(frames) + " |",
             "|---|---|---|---:|" + "---:|" * len(frames)]
    for i, c in first.iterrows():
        parts = [f"{_f(f.loc[i, 'mean'])} ({_pct(f.loc[i, 'rel_err'])})" for f in frames.values()]
        lines.append(f"| {c['table']} | {bench_tables.PAPER_ROWS[c['scheduler']]} | {c['planner']} | "
                     f"{_f(c['paper'])} | " + " | ".join(parts) + " |")
    lines += ["", "| | " + " | ".join(frames) + " |", "|---|" + "---:|" * len(frames)]
    fits = {n: fit_of(f) for n, f in frames.items()}
    astar = {n: fit_of(f[f["planner"] == "astar"]) for n, f in frames.items()}
    lines.append("| mean abs. relative error, astar's 12 (the search's objective) | "
                 + " | ".join(f"{100 * f.mare:.1f} %" for f in astar.values()) + " |")
    for label, get in (("mean abs. relative error", lambda f: f"{100 * f.mare:.1f} %"),
                       ("largest abs. relative error", lambda f: f"{100 * f.max_abs_err:.1f} %"),
                       ("mean Kendall τ (9 columns)", lambda f: f"{f.mean_tau:+.2f}"),
                       ("columns in the paper's order", lambda f: f"{f.same_order}/9"),
                       ("columns with the paper's lowest first", lambda f: f"{f.same_best}/9")):
        lines.append(f"| {label} | " + " | ".join(get(f) for f in fits.values()) + " |")
    lines += ["", "| table | planner | paper's order | " + " | ".join(frames) + " |",
              "|---|---|---|" + "---|" * len(frames)]
    ranks = {n: rank_frame(f) for n, f in frames.items()}
    r0 = next(iter(ranks.values()))
    for i, r in r0.iterrows():
        lines.append(f"| {r['table']} | {r['planner']} | {r['paper_order']} | "
                     + " | ".join(f"{rk.loc[i, 'our_order']} (τ {rk.loc[i, 'kendall_tau']:+.2f})"
                                  for rk in ranks.values()) + " |")
    (args.out / "compare.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--workers", type=int, default=2, help="0: run nothing, table the runs already kept.")
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("cells", help="The 12 cells at one operating point.")
    c.add_argument("--name", required=True)
    c.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    c.add_argument("--seeds", default="0-29")
    c.add_argument("--from", dest="from_summary", type=Path, default=None,
                   help="Table a recorded bench's summary.csv (the grid at these --set values) instead of running.")
    f = sub.add_parser("fit", help="Coordinate search over the operating points the paper does not fix.")
    f.add_argument("--model", default="kinematic")
    f.add_argument("--seeds", default="0-2")
    f.add_argument("--final-seeds", default="0-29", help="Re-run the best point with these seeds ('' : don't).")
    f.add_argument("--rounds", type=int, default=1)
    f.add_argument("--planners", default=",".join(PLANNERS),
                   help="Search on these planners' cells only (the final run has all three).")
    f.add_argument("--name", default=None)
    f.add_argument("--axes", default=None, help="Comma-separated axes to search, in this order (default: all of "
                   "AXES in its order).")
    g = sub.add_parser("gap", help="cbs/ecbs − astar on Σ completion, factor by factor.")
    g.add_argument("--seeds", default="0-29")
    g.add_argument("--scheduler", default="fcfs")
    g.add_argument("--grid-from", type=Path, default=None,
                   help="The grid model's row from a recorded bench's summary.csv instead of running it.")
    w = sub.add_parser("sweep", help="The fit at every point of a recorded mrsched bench --sweep.")
    w.add_argument("summary", type=Path)
    w.add_argument("--axis", required=True, help="The swept column, e.g. task.arrival_rate_per_s.")
    w.add_argument("--name", default=None)
    m = sub.add_parser("compare", help="The paper's 36 numbers beside two or more cells directories.")
    m.add_argument("names", nargs="+")
    args = ap.parse_args(argv)
    try:
        return {"cells": cmd_cells, "fit": cmd_fit, "sweep": cmd_sweep, "gap": cmd_gap,
                "compare": cmd_compare}[args.cmd](args)
    except InputError as e:
        print(f"paper_tables: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
