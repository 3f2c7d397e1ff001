"""Run a grid and write its outputs (summary.csv, tasks.parquet, tables, plots) all at once into a directory."""

from __future__ import annotations

import json
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from mrsched.bench import fairness, plots, tables
from mrsched.bench.bound import percent_above, run_bound
from mrsched.bench.executors import Done, execute
from mrsched.bench.grid import SUMMARY_COLUMNS, ExperimentGrid
from mrsched.machine import machine_info


@dataclass
class BenchResult:
    """What a benchmark leaves in memory: the summary rows, every task row, the bandits' estimates."""

    summary: pd.DataFrame
    tasks: pd.DataFrame
    estimates: pd.DataFrame
    wall_s: float


#: Columns the offline bound adds to summary.csv (docs/design.md §7): the least DAPI the run's bay arrivals allow,
#: whether it is the proven optimum (else a valid lower bound), and how far the run's DAPI lies above it.
BOUND_COLUMNS = ("dapi_bound", "dapi_bound_exact", "dapi_above_bound_pct")


def bound_columns(task_rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The offline bound of one run from its task rows (drop, drop_arrival_s, transfer times, p_pickup)."""
    done = [r for r in task_rows if r.get("transfer_end_s") is not None and r.get("drop_arrival_s") is not None]
    if not done:
        return {"dapi_bound": None, "dapi_bound_exact": None, "dapi_above_bound_pct": None}
    durations = {round(float(r["transfer_end_s"]) - float(r["transfer_start_s"]), 6) for r in done}
    # varying transfer times (an execution model): the shortest makes the problem a relaxation, still a bound
    b = run_bound(done, min(durations))
    dapi = sum(float(r["waiting_s"]) * float(r["p_pickup"]) for r in done)
    return {"dapi_bound": round(b.value, 3), "dapi_bound_exact": b.exact and len(durations) == 1,
            "dapi_above_bound_pct": round(percent_above(dapi, b.value), 3)}


def collect(results: list[dict[str, Any]], wall_s: float) -> BenchResult:
    """Frames from the executors' per-run dicts, summary columns in the documented order, the bound and the
    per-group waiting (fairness) added."""
    summary = pd.DataFrame([{**r["summary"], **bound_columns(r["tasks"]), **fairness.run_columns(r["tasks"])}
                            for r in results])
    cols = [c for c in SUMMARY_COLUMNS if c in summary] + [c for c in summary if c not in SUMMARY_COLUMNS]
    summary = summary[cols]
    tasks = pd.DataFrame([row for r in results for row in r["tasks"]])
    est = pd.DataFrame([row for r in results for row in r["estimates"]],
                       columns=["planner", "scheduler", "seed", "scenario", "t", "task", "group", "estimate"])
    return BenchResult(summary, tasks, est, wall_s)


def run_grid(grid: ExperimentGrid, executor: str = "local", workers: int | None = None, address: str | None = None,
             on_done: Done | None = None) -> BenchResult:
    """Execute every run of ``grid`` and gather the results in grid order."""
    t0 = time.perf_counter()
    results = execute(grid.runs(), executor, workers, address, on_done)
    return collect(results, time.perf_counter() - t0)


def truth_frame(scenario: str, n_tasks: int, overrides: dict[str, Any] | None = None) -> pd.DataFrame:
    """The generator's pickup probability per task index and group (after a demand shift where there is one)."""
    from mrsched.world.builtin import load_scenario

    sc = load_scenario(scenario, overrides)
    rows = []
    for k in range(n_tasks):
        p = sc.shift.p if (sc.shift is not None and k >= sc.shift.after_tasks) else sc.p
        rows += [{"task": k, "group": g + 1, "p": float(v)} for g, v in enumerate(p)]
    return pd.DataFrame(rows)


def write_outputs(res: BenchResult, grid: ExperimentGrid, out: Path, meta: dict[str, Any] | None = None, *,
                  margin_pct: float | None = None, pairs: tuple[tuple[str, str], ...] = ()) -> list[Path]:
    """Write everything into a temp dir next to ``out``, then move the files in; returns the files written.

    ``margin_pct`` adds TOST (± that % of the other's mean) to every paired comparison; ``pairs`` adds a − b
    comparisons beyond DARTS − each other scheduler (all of them in the one Holm family).
    """
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".mrsched-bench-", dir=out.parent))
    try:
        with_paper = grid.with_paper
        res.summary.to_csv(tmp / "summary.csv", index=False)
        (tmp / "grid.json").write_text(json.dumps(grid.to_dict(), indent=2, ensure_ascii=False) + "\n")
        res.tasks.to_parquet(tmp / "tasks.parquet", index=False)
        if not res.estimates.empty:
            res.estimates.to_parquet(tmp / "estimates.parquet", index=False)
        res = BenchResult(grid.labelled(res.summary), grid.labelled(res.tasks), res.estimates, res.wall_s)
        info = {**(meta or {}), **machine_info(), "wall time": f"{res.wall_s:.1f} s for {len(res.summary)} runs"}
        info.setdefault("scenario", grid.scenario)
        info.setdefault("tasks per run", str(grid.tasks))
        info.setdefault("seeds", _seed_text(grid.seeds))
        shift = _shift_after(grid.scenario, grid.overrides)
        phases = tables.phase_frame(res.tasks, shift) if shift is not None and not res.tasks.empty else None
        if phases is not None:
            phases.to_csv(tmp / "phases.csv", index=False)
        (tmp / "tables.md").write_text(
            tables.markdown(res.summary, info, with_paper=with_paper, phases=phases, after_tasks=shift,
                            margin_pct=margin_pct, pairs=pairs) + "\n")
        tables.cells_frame(res.summary, with_paper=with_paper).to_csv(tmp / "tables.csv", index=False)
        tables.comparisons_frame(res.summary, margin_pct=margin_pct, pairs=pairs).to_csv(tmp / "comparisons.csv",
                                                                                         index=False)
        (tmp / "tables.tex").write_text(tables.latex(res.summary, with_paper=with_paper) + "\n")
        write_plots(res, grid.scenario, grid.tasks, tmp, with_paper=with_paper, overrides=grid.overrides)
        out.mkdir(parents=True, exist_ok=True)
        written = []
        for f in sorted(tmp.iterdir()):
            shutil.move(str(f), out / f.name)
            written.append(out / f.name)
        return written
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def write_plots(res: BenchResult, scenario: str, n_tasks: int, out: Path, with_paper: bool | None = None,
                overrides: dict[str, Any] | None = None) -> list[Path]:
    """tables.png, waiting_by_group.png, fairness.png and estimates.png of a benchmark into ``out``."""
    paths = [plots.plot_tables(res.summary, out, with_paper=scenario == "paper" if with_paper is None else with_paper)]
    if "jain_waiting" in res.summary:
        paths.append(plots.plot_fairness(res.summary, out))
    if not res.tasks.empty:
        paths.append(plots.plot_waiting_by_group(res.tasks, out))
    est = plots.plot_estimates(res.estimates, truth_frame(scenario, n_tasks, overrides), out)
    return paths + ([est] if est else [])


def load_outputs(out: Path) -> BenchResult:
    """Read back a benchmark directory (summary.csv, tasks.parquet, estimates.parquet) to redraw or re-table it."""
    out = Path(out)
    est = out / "estimates.parquet"
    return BenchResult(pd.read_csv(out / "summary.csv"), pd.read_parquet(out / "tasks.parquet"),
                       pd.read_parquet(est) if est.is_file() else pd.DataFrame(), wall_s=float("nan"))


def _shift_after(scenario: str, overrides: dict[str, Any] | None = None) -> int | None:
    from mrsched.world.builtin import load_scenario

    sc = load_scenario(scenario, overrides)
    return sc.shift.after_tasks if sc.shift is not None else None


def _seed_text(seeds: list[int]) -> str:
    if seeds == list(range(seeds[0], seeds[-1] + 1)) and len(seeds) > 1:
        return f"{seeds[0]}-{seeds[-1]} ({len(seeds)})"
    return ",".join(map(str, seeds))
