"""One-shot LaCAM (and PIBT) at scale: random starts and goals on a MovingAI map, both engines (issue 24).

Run: ``python benchmarks/lacam_scale.py [--data DIR] [--map warehouse-20-40-10-2-2] [--agents 1000,5000,10000]
[--engines native,python] [--planners lacam] [--seed 0] [--time-limit 600] [--out FILE.md]``.

The map is read from ``--data`` or ``$MRSCHED_MOVINGAI``. Each instance draws its starts and its goals (each set
distinct) from the map's largest 4-connected component with ``random.Random(seed)``, so a seed fixes it. Every
run is its own fresh process, so its peak resident memory is its own. A row: the planner's time (distance tables
included), the validator's time (:func:`mrsched.planning.conflicts.validate`, as ``mrsched plan`` runs it), each
as wall and CPU seconds (on a shared machine the CPU time is the steadier figure), sum of costs, makespan, peak
RSS and the load average. Prints a table
and the machine; ``--out`` also writes it as markdown.
"""

from __future__ import annotations

import argparse
import os
import random
import resource
import sys
import time
from collections import deque
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, NoReturn

from rich.console import Console
from rich.table import Table

from mrsched.errors import InputError
from mrsched.machine import machine_line
from mrsched.world.movingai import movingai_dir

COLUMNS = ("map", "agents", "planner", "engine", "status", "plan_s", "plan_cpu_s", "validate_s", "validate_cpu_s",
           "sum_of_costs", "makespan", "high_level", "peak_rss_mb", "load_1min")


def _fail(msg: str) -> NoReturn:
    sys.stderr.write(f"lacam_scale: error: {msg}\n")
    raise SystemExit(2)


def largest_component(grid: Any) -> list[int]:
    """The free cells of the grid's largest 4-connected component, in cell order."""
    seen = bytearray(grid.size)
    best: list[int] = []
    for s in range(grid.size):
        if not grid.free[s] or seen[s]:
            continue
        comp, dq = [s], deque([s])
        seen[s] = 1
        while dq:
            c = dq.popleft()
            for v in grid.neighbors[c]:
                if not seen[v]:
                    seen[v] = 1
                    comp.append(v)
                    dq.append(v)
        if len(comp) > len(best):
            best = comp
    return sorted(best)


def instance(grid: Any, agents: int, seed: int) -> tuple[list[int], list[int]]:
    """``agents`` distinct starts and ``agents`` distinct goals in the largest component (seeded)."""
    cells = largest_component(grid)
    if agents > len(cells):
        raise InputError(f"--agents: {agents} agents but the map's largest component has {len(cells)} cells")
    rng = random.Random(seed)
    return rng.sample(cells, agents), rng.sample(cells, agents)


def run_one(job: dict[str, Any]) -> dict[str, Any]:
    """Plan one instance in this (fresh) process on the engine asked for."""
    from mrsched.planning.conflicts import validate
    from mrsched.planning.lacam import lacam_solve
    from mrsched.planning.pibt import pibt_solve
    from mrsched.types import Deadline
    from mrsched.world.movingai import read_map

    grid = read_map(Path(job["map_file"]))
    starts, goals = instance(grid, job["agents"], job["seed"])
    solver = lacam_solve if job["planner"] == "lacam" else pibt_solve
    t0, c0 = time.perf_counter(), time.process_time()
    res = solver(grid, starts, goals, deadline=Deadline(job["time_limit"]), backend=job["engine"])
    plan_s, plan_cpu_s = time.perf_counter() - t0, time.process_time() - c0
    validate_s: float | str = ""
    validate_cpu_s: float | str = ""
    if res.paths is not None:
        t1, c1 = time.perf_counter(), time.process_time()
        errors = validate(grid, starts, goals, res.paths, backend=job["engine"])
        validate_s, validate_cpu_s = round(time.perf_counter() - t1, 2), round(time.process_time() - c1, 2)
        if errors:
            raise AssertionError(f"{job['planner']} on {job['engine']}: invalid plan: {errors[0]}")
    return {"map": Path(job["map_file"]).stem, "agents": job["agents"], "planner": job["planner"],
            "engine": job["engine"], "status": res.status.value, "plan_s": round(plan_s, 2),
            "plan_cpu_s": round(plan_cpu_s, 2), "validate_s": validate_s, "validate_cpu_s": validate_cpu_s,
            "sum_of_costs": res.sum_of_costs, "makespan": res.makespan,
            "high_level": res.high_level_expanded,
            "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
            "load_1min": round(os.getloadavg()[0], 2)}


def markdown(rows: list[dict[str, Any]], caption: str) -> str:
    head = "| " + " | ".join(COLUMNS) + " |"
    rule = "|" + "|".join("---:" for _ in COLUMNS) + "|"
    body = ["| " + " | ".join(str(r[c]) for c in COLUMNS) + " |" for r in rows]
    return "\n".join([caption, "", head, rule, *body, ""])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, default=None, help="MovingAI directory (default: $MRSCHED_MOVINGAI)")
    ap.add_argument("--map", default="warehouse-20-40-10-2-2", help="map name (without .map)")
    ap.add_argument("--agents", default="1000,5000,10000", help="comma-separated agent counts")
    ap.add_argument("--engines", default="native,python", help="comma-separated: native, python")
    ap.add_argument("--planners", default="lacam", help="comma-separated: lacam, pibt")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--time-limit", type=float, default=600.0, help="seconds per run")
    ap.add_argument("--out", type=Path, default=None, help="also write the table as markdown here")
    args = ap.parse_args()
    try:
        agents = [int(x) for x in args.agents.split(",")]
    except ValueError:
        _fail(f"--agents: not a list of integers: {args.agents!r}")
    engines = args.engines.split(",")
    planners = args.planners.split(",")
    for e in engines:
        if e not in ("native", "python"):
            _fail(f"--engines: unknown engine {e!r}; valid: native, python")
    for p in planners:
        if p not in ("lacam", "pibt"):
            _fail(f"--planners: unknown planner {p!r}; valid: lacam, pibt")
    try:
        data = movingai_dir(args.data, [args.map], [])
    except InputError as e:
        _fail(str(e))
    if "native" in engines:
        from mrsched.planning import engine

        if not engine.available():
            _fail(f"--engines: the native planning engine is {engine.why_not()}")
    console = Console()
    rows = []
    for k in agents:
        for p in planners:
            for e in engines:
                job = {"map_file": str(data / f"{args.map}.map"), "agents": k, "planner": p, "engine": e,
                       "seed": args.seed, "time_limit": args.time_limit}
                with ProcessPoolExecutor(max_workers=1, max_tasks_per_child=1) as pool:
                    try:
                        row = pool.submit(run_one, job).result()
                    except InputError as err:
                        _fail(str(err))
                rows.append(row)
                console.print(" ".join(f"{c}={row[c]}" for c in COLUMNS), highlight=False)
    caption = (f"One-shot {', '.join(planners)} on {args.map}, random starts and goals (seed {args.seed}), "
               f"a fresh process per run · {machine_line()}")
    table = Table(title=caption)
    for c in COLUMNS:
        table.add_column(c, justify="right")
    for r in rows:
        table.add_row(*(str(r[c]) for c in COLUMNS))
    console.print(table)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(markdown(rows, caption))


if __name__ == "__main__":
    main()
