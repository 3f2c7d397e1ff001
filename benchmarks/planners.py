"""One-shot MAPF benchmark: the native CBS/ECBS high level against the Python one, on the same MovingAI instances.

For each map, scenario (1-3), agent count, planner (CBS, ECBS(1.5)) and high level (``native``: native/
highlevel.cpp, ``python``: highlevel.py, cbs.py, ecbs.py; both over the native low level): success within the time
limit, runtime, sum of costs, lower bound, expansions, the native high level's bytes allocated per generated node,
and the peak memory of the process that solved it (one fresh process per run, ``--jobs`` at a time). Both high
levels return identical plans and node counts (tests/planning/test_engines.py), so the two columns differ only in
time and memory; the summary checks that the costs are identical on every instance both solve. A technique the
native high level does not have yet makes it run the Python one (the ``high_level_ran`` column says which ran).
CBS and ECBS run with the techniques ``mrsched plan`` switches on
(:data:`mrsched.planning.options.PLAN_DEFAULTS`; the ``techniques`` column of each run). ``--ablation`` runs CBS
on the native engine with each of its techniques switched off in turn (conflict prioritisation, bypass, CG
heuristic, target reasoning) and all off.

Run: ``python benchmarks/planners.py [--data DIR] [--time-limit 30] [--jobs 2] [--quick] [--ablation]``. The MovingAI
maps and scenarios are read from ``--data`` or, if not given, the directory in the environment variable
``MRSCHED_MOVINGAI``. Prints tables; writes ``docs/results/planners.csv`` (summary), ``planners.runs.csv`` (every
run), ``planners.json`` (machine, limits, speed-ups) and, with ``--ablation``, ``planners.ablation.csv``.
"""

# ruff: noqa: E402  (the BLAS thread count below must be set before numpy is first imported)
from __future__ import annotations

import os

# One BLAS thread in this process and in the workers it forks: OpenBLAS's idle threads spin, and on a 2-core
# machine running two jobs they took 2-3 % of the CPU from the other job (perf, warehouse-10-20-10-2-1 CBS).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import csv
import json
import resource
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import NoReturn

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from mrsched.errors import InputError
from mrsched.machine import machine_info, machine_line
from mrsched.world.movingai import DATA_ENV, movingai_dir

OUT = Path(__file__).resolve().parent.parent / "docs" / "results"

ENGINES = ("native", "python")  # the high levels compared
PLANNERS = [("cbs", None), ("ecbs", 1.5)]
AGENTS = {
    "random-32-32-20": {"cbs": [30, 40, 50, 60], "ecbs": [30, 40, 50, 60]},
    "warehouse-10-20-10-2-1": {"cbs": [40, 60, 80, 100], "ecbs": [50, 100, 150, 200, 250]},
}
QUICK = {
    "random-32-32-20": {"cbs": [30], "ecbs": [30, 60]},
    "warehouse-10-20-10-2-1": {"cbs": [40], "ecbs": [100]},
}
#: CBS techniques and the option that switches each off (mrsched.planning.cbs.CBS).
ABLATION = [("all on", {}), ("no prioritisation", {"prioritize": False}), ("no bypass", {"bypass": False}),
            ("no CG heuristic", {"heuristic": False}), ("no target reasoning", {"target_reasoning": False}),
            ("all off", {"prioritize": False, "bypass": False, "heuristic": False, "target_reasoning": False})]
ABLATION_AGENTS = {"random-32-32-20": [30, 40], "warehouse-10-20-10-2-1": [40]}
#: the machine's 1-minute load average, sampled after every batch (other work on the machine shows in the times)
LOADS: list[float] = []


def data_dir(given: Path | None, maps: list[str], scens: list[int]) -> Path:
    """The MovingAI directory with every file this run needs (:func:`mrsched.world.movingai.movingai_dir`); exit 2."""
    try:
        return movingai_dir(given, maps, scens)
    except InputError as e:
        _fail(str(e))


def _fail(msg: str) -> NoReturn:
    print(f"error: {msg}", file=sys.stderr)
    raise SystemExit(2)


def run_one(job: dict) -> dict:
    """Solve one instance in this (fresh) process on the high level asked for (over the native low level);
    statistics and peak memory."""
    from mrsched.planning import engine
    from mrsched.planning.cbs import cbs, ecbs
    from mrsched.planning.conflicts import validate
    from mrsched.planning.options import PLAN_DEFAULTS
    from mrsched.planning.space import Domain
    from mrsched.types import Deadline
    from mrsched.world.movingai import read_map, read_scen

    engine.use("native")
    engine.use_high_level(job["high_level"])
    data, mapname = Path(job["data"]), job["map"]
    grid = read_map(data / f"{mapname}.map")
    entries = read_scen(data / f"{mapname}-random-{job['scen']}.scen", grid, job["agents"])
    starts, goals = [e.start for e in entries], [e.goal for e in entries]
    # the techniques `mrsched plan` switches on (options.PLAN_DEFAULTS); an ablation job (a variant) names its own
    techniques = dict(job.get("options", {})) if job.get("variant") else dict(PLAN_DEFAULTS.get(job["planner"], {}))
    opts = {"deadline": Deadline(job["limit"]), "max_nodes": 5_000_000, "max_expansions": 2_000_000_000,
            "max_memory_mb": 1900.0, **techniques}
    t0 = time.perf_counter()
    if job["planner"] == "cbs":
        res = cbs(Domain(grid), starts, goals, **opts)
    else:
        res = ecbs(Domain(grid), starts, goals, w=job["w"], **opts)
    wall = time.perf_counter() - t0
    valid = res.paths is not None and not validate(grid, starts, goals, res.paths)
    return {
        "map": mapname, "scen": job["scen"], "agents": job["agents"], "planner": job["planner"],
        "w": job["w"] or "", "high_level": job["high_level"], "variant": job.get("variant", ""),
        "status": res.status.value, "valid": valid if res.paths is not None else "",
        "runtime_s": round(wall, 4), "sum_of_costs": res.sum_of_costs if res.paths else "",
        "lower_bound": res.lower_bound, "high_level_expanded": res.high_level_expanded,
        "low_level_expanded": res.low_level_expanded,
        "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        "high_level_ran": res.stats.get("high_level", ""), "bytes_per_node": res.stats.get("bytes_per_node", ""),
        "techniques": " ".join(f"{k}={int(v)}" for k, v in sorted(techniques.items())),
    }


def _solved(r: dict, limit: float) -> bool:
    return r["status"] == "solved" and r["valid"] is True and r["runtime_s"] <= limit


def _label(planner: str, w) -> str:
    return planner if w in (None, "") else f"{planner}({w})"


def summarise(runs: list[dict], limit: float) -> list[dict]:
    groups: dict[tuple, list[dict]] = {}
    for r in runs:
        groups.setdefault((r["map"], r["planner"], r["w"], r["high_level"], r["agents"]), []).append(r)
    out = []
    for (m, p, w, eng, k), rs in sorted(groups.items(), key=lambda kv: (kv[0][0], kv[0][1], kv[0][4], kv[0][3])):
        ok = [r for r in rs if _solved(r, limit)]
        out.append({
            "map": m, "planner": p, "w": w, "high_level": eng, "agents": k, "runs": len(rs), "solved": len(ok),
            "median_runtime_s": round(statistics.median([r["runtime_s"] if r in ok else limit for r in rs]), 3),
            "median_sum_of_costs": statistics.median([r["sum_of_costs"] for r in ok]) if ok else "",
            "peak_rss_mb": max(r["peak_rss_mb"] for r in rs),
            "median_bytes_per_node": statistics.median(b) if (b := [r["bytes_per_node"] for r in rs
                                                                     if r.get("bytes_per_node") not in ("", None)])
            else "",
        })
    return out


def speedups(runs: list[dict], limit: float) -> dict:
    """Per planner: median of python/native runtime over instances both high levels solved, success counts and
    whether the costs are identical on every instance both solved."""
    by: dict[tuple, dict[str, dict]] = {}
    for r in runs:
        by.setdefault((r["map"], r["planner"], r["w"], r["agents"], r["scen"]), {})[r["high_level"]] = r
    out: dict[str, dict] = {}
    for (m, p, w, _k, _s), pair in by.items():
        if set(pair) != set(ENGINES):
            continue
        d = out.setdefault(_label(p, w), {"ratios": [], "native_s": [], "python_s": [], "instances": 0,
                                          "solved": {e: 0 for e in ENGINES}, "identical_soc": True, "by_map": {}})
        d["instances"] += 1
        bm = d["by_map"].setdefault(m, {"instances": 0, **{e: 0 for e in ENGINES}})
        bm["instances"] += 1
        for e in ENGINES:
            if _solved(pair[e], limit):
                d["solved"][e] += 1
                bm[e] += 1
        if _solved(pair["native"], limit) and _solved(pair["python"], limit):
            d["ratios"].append(pair["python"]["runtime_s"] / max(pair["native"]["runtime_s"], 1e-6))
            d["native_s"].append(pair["native"]["runtime_s"])
            d["python_s"].append(pair["python"]["runtime_s"])
            d["identical_soc"] &= pair["native"]["sum_of_costs"] == pair["python"]["sum_of_costs"]
    for d in out.values():
        d["median_speedup"] = round(statistics.median(d["ratios"]), 2) if d["ratios"] else None
        d["speedup_of_medians"] = (round(statistics.median(d["python_s"]) / max(statistics.median(d["native_s"]), 1e-6),
                                         2) if d["ratios"] else None)
        d["both_solved"] = len(d.pop("ratios"))
        d.pop("native_s")
        d.pop("python_s")
    return out


def _run_all(jobs: list[dict], n_jobs: int, console: Console, grow: bool) -> list[dict]:
    """Run jobs grouped by (map, planner, high level, variant); with ``grow``, stop a group's counts once none is
    solved."""
    groups: dict[tuple, dict[int, list[dict]]] = {}
    for j in jobs:
        groups.setdefault((j["map"], j["planner"], j["high_level"], j.get("variant", "")), {}).setdefault(
            j["agents"], []).append(j)
    runs: list[dict] = []
    LOADS.append(os.getloadavg()[0])
    with ProcessPoolExecutor(max_workers=n_jobs, max_tasks_per_child=1) as pool, Progress(
            TextColumn("[bold]planners"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
            TextColumn("{task.description}"), console=console) as bar:
        task = bar.add_task("", total=len(jobs))
        for (m, p, eng, var), counts in groups.items():
            for k in sorted(counts):
                batch = list(pool.map(run_one, counts[k]))
                runs.extend(batch)
                LOADS.append(os.getloadavg()[0])
                bar.update(task, advance=len(batch), description=f"{m} {p} {eng} {var} k={k}")
                if grow and not any(r["status"] == "solved" for r in batch):
                    for k2 in sorted(counts):  # larger counts: recorded as not run, counted as unsolved
                        if k2 > k:
                            for j in counts[k2]:
                                runs.append({**{x: j.get(x, "") for x in ("map", "scen", "agents", "planner",
                                                                           "high_level", "variant")},
                                             "w": j["w"] or "", "status": "not run (smaller count unsolved)",
                                             "valid": "", "runtime_s": j["limit"], "sum_of_costs": "",
                                             "lower_bound": "", "high_level_expanded": "", "low_level_expanded": "",
                                             "peak_rss_mb": 0.0, "techniques": ""})
                            bar.update(task, advance=len(counts[k2]))
                    break
    return runs


def _write_csv(path: Path, rows: list[dict]) -> None:
    with path.open("w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=list(rows[0]) + ["machine"])
        wr.writeheader()
        for row in rows:
            wr.writerow({**row, "machine": machine_line()})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--data", type=Path, default=None, help=f"MovingAI maps and scenarios (default: ${DATA_ENV})")
    ap.add_argument("--time-limit", type=float, default=30.0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--scens", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--maps", nargs="+", default=list(AGENTS))
    ap.add_argument("--planners", nargs="+", default=["cbs", "ecbs"], choices=["cbs", "ecbs"])
    ap.add_argument("--quick", action="store_true", help="a few agent counts only")
    ap.add_argument("--ablation", action="store_true", help="CBS techniques on/off (native engine) instead")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()
    from mrsched.planning import engine

    if not engine.available():
        _fail("the native planning engine is not built (pip install -e .); nothing to compare")
    data = data_dir(args.data, args.maps, args.scens)
    console = Console(width=160)
    machine = machine_info()
    base = {"data": str(data), "limit": args.time_limit}
    args.out.mkdir(parents=True, exist_ok=True)
    if args.ablation:
        jobs = [{**base, "map": m, "scen": s, "agents": k, "planner": "cbs", "w": None, "high_level": "native",
                 "variant": name, "options": opts}
                for m in args.maps for name, opts in ABLATION for k in ABLATION_AGENTS[m] for s in args.scens]
        runs = _run_all(jobs, args.jobs, console, grow=False)
        table = Table(title=f"CBS ablation, native engine · solved within {args.time_limit:g} s · {machine_line()}")
        for col in ("map", "variant", "solved", "median s", "median HL nodes"):
            table.add_column(col, justify="right")
        rows = []
        for m in args.maps:
            for name, _ in ABLATION:
                rs = [r for r in runs if r["map"] == m and r["variant"] == name]
                ok = [r for r in rs if _solved(r, args.time_limit)]
                row = {"map": m, "variant": name, "runs": len(rs), "solved": len(ok),
                       "median_runtime_s": round(statistics.median(
                           [r["runtime_s"] if r in ok else args.time_limit for r in rs]), 3),
                       "median_high_level_expanded": statistics.median([r["high_level_expanded"] for r in rs])}
                rows.append(row)
                table.add_row(m, name, f"{len(ok)}/{len(rs)}", str(row["median_runtime_s"]),
                              str(row["median_high_level_expanded"]))
        console.print(table)
        _write_csv(args.out / "planners.ablation.csv", rows)
        _write_csv(args.out / "planners.ablation.runs.csv", runs)
        console.print(f"wrote {args.out / 'planners.ablation.csv'} and planners.ablation.runs.csv")
        return
    counts = QUICK if args.quick else AGENTS
    jobs = [{**base, "map": m, "scen": s, "agents": k, "planner": p, "w": w, "high_level": eng}
            for m in args.maps for p, w in PLANNERS if p in args.planners for eng in ENGINES
            for k in counts[m][p] for s in args.scens]
    runs = _run_all(jobs, args.jobs, console, grow=True)
    summary = summarise(runs, args.time_limit)
    table = Table(title=f"MAPF planners · solved within {args.time_limit:g} s · {machine_line()}")
    for col in ("map", "planner", "agents", "high level", "solved", "median s", "median SoC", "peak MB",
                "bytes/node"):
        table.add_column(col, justify="right")
    for s in summary:
        table.add_row(s["map"], _label(s["planner"], s["w"]), str(s["agents"]), s["high_level"],
                      f"{s['solved']}/{s['runs']}", str(s["median_runtime_s"]), str(s["median_sum_of_costs"]),
                      str(s["peak_rss_mb"]), str(s["median_bytes_per_node"]))
    console.print(table)
    sp = speedups(runs, args.time_limit)
    for name, d in sp.items():
        console.print(f"{name}: median speed-up of the native high level over the Python one "
                      f"{d['median_speedup']}x over {d['both_solved']} "
                      f"instances both solved (ratio of medians {d['speedup_of_medians']}x); solved native "
                      f"{d['solved']['native']}/{d['instances']}, python {d['solved']['python']}/{d['instances']}; "
                      f"per map {d['by_map']}; same SoC: {d['identical_soc']}")
    peak = max(r["peak_rss_mb"] for r in runs)
    console.print(f"peak memory of any run: {peak} MB")
    load = {"min": round(min(LOADS), 2), "median": round(statistics.median(LOADS), 2), "max": round(max(LOADS), 2)}
    console.print(f"1-minute load average during the run: {load}")
    _write_csv(args.out / "planners.csv", summary)
    _write_csv(args.out / "planners.runs.csv", runs)
    (args.out / "planners.json").write_text(json.dumps(
        {"machine": machine, "time_limit_s": args.time_limit, "scens": args.scens, "jobs": args.jobs,
         "agent_counts": {m: counts[m] for m in args.maps}, "speedups": sp, "peak_rss_mb": peak,
         "load_average_1min": load}, indent=2) + "\n")
    console.print(f"wrote {args.out / 'planners.csv'}, planners.runs.csv, planners.json")


if __name__ == "__main__":
    main()
