"""One-shot MAPF benchmark: CBS and ECBS(w) on public MovingAI instances (issue #3).

For each map, scenario (1-3), agent count and planner (``cbs-plain`` = CBS without its improvements, the
baseline): success within the time limit, runtime, sum of costs,
lower bound, expansions and the peak memory of the process that solved it (one fresh process per run, two
at a time on a 2-core machine). Agent counts stop growing for a planner once no scenario is solved.

Run: ``python benchmarks/planners.py [--data DIR] [--time-limit 60] [--jobs 2] [--quick]``. The MovingAI maps and
scenarios are read from ``--data`` or, if not given, the directory in the environment variable ``MRSCHED_MOVINGAI``.
Prints a table; writes ``docs/results/planners.csv`` (summary), ``planners.runs.csv`` (every run) and
``planners.json`` (machine).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import resource
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import NoReturn

from rich.console import Console
from rich.table import Table

from mrsched.machine import machine_info, machine_line

ENV_DATA = "MRSCHED_MOVINGAI"
OUT = Path(__file__).resolve().parent.parent / "docs" / "results"

PLANNERS = [("cbs-plain", None), ("cbs", None), ("ecbs", 1.1), ("ecbs", 1.5)]
AGENTS = {
    "random-32-32-20": {"cbs-plain": [20, 30, 40], "cbs": [20, 30, 40, 50, 60], "ecbs": [50, 100, 150, 200]},
    "warehouse-10-20-10-2-1": {"cbs-plain": [], "cbs": [20, 40, 60, 80], "ecbs": [100, 150, 200, 250]},
}
QUICK = {
    "random-32-32-20": {"cbs-plain": [20], "cbs": [20, 30], "ecbs": [40, 60]},
    "warehouse-10-20-10-2-1": {"cbs-plain": [], "cbs": [20], "ecbs": [100, 150]},
}


def data_dir(given: Path | None, maps: list[str], scens: list[int]) -> Path:
    """The MovingAI directory (``--data`` or ``$MRSCHED_MOVINGAI``), with every file this run needs; exit 2 if not."""
    if given is None:
        env = os.environ.get(ENV_DATA)
        if not env:
            _fail(f"no MovingAI data directory: pass --data DIR or set {ENV_DATA}")
        given = Path(env)
    need = [given / f"{m}.map" for m in maps] + [given / f"{m}-random-{s}.scen" for m in maps for s in scens]
    missing = [p for p in need if not p.is_file()]
    if missing:
        _fail(f"{missing[0]}: no such file (MovingAI data directory {given})")
    return given


def _fail(msg: str) -> NoReturn:
    print(f"error: {msg}", file=sys.stderr)
    raise SystemExit(2)


def run_one(job: tuple[Path, str, int, int, str, float | None, float]) -> dict:
    """Solve one instance in this (fresh) process and report its statistics and peak memory."""
    from mrsched.planning.solve import solve
    from mrsched.world.movingai import read_map, read_scen

    data, mapname, scen, agents, planner, w, limit = job
    grid = read_map(data / f"{mapname}.map")
    entries = read_scen(data / f"{mapname}-random-{scen}.scen", grid, agents)
    t0 = time.perf_counter()
    res = solve(grid, [e.start for e in entries], [e.goal for e in entries], planner,
                w=w, time_limit_s=limit, max_nodes=2_000_000)
    wall = time.perf_counter() - t0
    return {
        "map": mapname, "scen": scen, "agents": agents, "planner": planner, "w": w or "",
        "status": res.status.value, "valid": res.stats.get("valid", ""),
        "runtime_s": round(wall, 4), "sum_of_costs": res.sum_of_costs if res.paths else "",
        "lower_bound": res.lower_bound, "high_level_expanded": res.high_level_expanded,
        "low_level_expanded": res.low_level_expanded,
        "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
    }


def summarise(runs: list[dict], limit: float) -> list[dict]:
    groups: dict[tuple, list[dict]] = {}
    for r in runs:
        groups.setdefault((r["map"], r["planner"], r["w"], r["agents"]), []).append(r)
    out = []
    for (m, p, w, k), rs in sorted(groups.items(), key=lambda kv: (kv[0][0], kv[0][1], str(kv[0][2]), kv[0][3])):
        ok = [r for r in rs if r["status"] == "solved" and r["valid"] is True and r["runtime_s"] <= limit]
        times = [r["runtime_s"] if r in ok else limit for r in rs]
        out.append({
            "map": m, "planner": p, "w": w, "agents": k, "runs": len(rs), "solved": len(ok),
            "success_rate": round(len(ok) / len(rs), 3),
            "median_runtime_s": round(statistics.median(times), 3),
            "median_runtime_solved_s": round(statistics.median([r["runtime_s"] for r in ok]), 3) if ok else "",
            "median_sum_of_costs": statistics.median([r["sum_of_costs"] for r in ok]) if ok else "",
            "median_lower_bound": statistics.median([r["lower_bound"] for r in ok]) if ok else "",
            "peak_rss_mb": max(r["peak_rss_mb"] for r in rs),
        })
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--data", type=Path, default=None, help=f"MovingAI maps and scenarios (default: ${ENV_DATA})")
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--scens", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--maps", nargs="+", default=list(AGENTS))
    ap.add_argument("--quick", action="store_true", help="a few agent counts only")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()
    counts = QUICK if args.quick else AGENTS
    data = data_dir(args.data, args.maps, args.scens)
    console = Console(width=150)
    machine = machine_info()
    runs: list[dict] = []
    with ProcessPoolExecutor(max_workers=args.jobs, max_tasks_per_child=1) as pool:
        for m in args.maps:
            for planner, w in PLANNERS:
                for k in counts[m][planner]:
                    jobs = [(data, m, s, k, planner, w, args.time_limit) for s in args.scens]
                    batch = list(pool.map(run_one, jobs))
                    runs.extend(batch)
                    solved = sum(r["status"] == "solved" for r in batch)
                    console.log(f"{m} {planner}{'' if w is None else f'({w})'} k={k}: {solved}/{len(batch)} "
                                f"solved, times {[r['runtime_s'] for r in batch]}")
                    if solved == 0:
                        break  # larger counts will not be solved either
    summary = summarise(runs, args.time_limit)
    table = Table(title=f"MAPF planners · success within {args.time_limit:g} s · {machine_line()}")
    for col in ("map", "planner", "agents", "solved", "median s", "median s (solved)", "median SoC",
                "peak MB"):
        table.add_column(col, justify="right")
    for s in summary:
        name = s["planner"] + (f"({s['w']})" if s["w"] != "" else "")
        table.add_row(s["map"], name, str(s["agents"]), f"{s['solved']}/{s['runs']}", str(s["median_runtime_s"]),
                      str(s["median_runtime_solved_s"]), str(s["median_sum_of_costs"]), str(s["peak_rss_mb"]))
    console.print(table)
    args.out.mkdir(parents=True, exist_ok=True)
    for path, rows in ((args.out / "planners.csv", summary), (args.out / "planners.runs.csv", runs)):
        with path.open("w", newline="") as fh:
            wr = csv.DictWriter(fh, fieldnames=list(rows[0]) + ["machine"])
            wr.writeheader()
            for row in rows:
                wr.writerow({**row, "machine": machine_line()})
    (args.out / "planners.json").write_text(json.dumps(
        {"machine": machine, "time_limit_s": args.time_limit, "scens": args.scens,
         "agent_counts": {m: counts[m] for m in args.maps}}, indent=2) + "\n")
    console.print(f"wrote {args.out / 'planners.csv'}, planners.runs.csv, planners.json")


if __name__ == "__main__":
    main()
