"""LoRR 2024 problems: tasks finished, steps per wall second, setup time, peak memory, beside the best known.

Run: ``python benchmarks/lorr.py --data DIR [PROBLEM[@TEAM][:STEPS] ...] [--assign rematch] [--out-dir DIR]``,
where DIR holds LoRR problem JSONs (e.g. the start kit's ``example_problems``; PROBLEM is a path relative to DIR).
``@TEAM`` runs the problem's map and tasks with TEAM robots: its start cells, then seeded random free cells
(``mrsched.lorr.scale``; how warehouse_large_5000 and a 10,000-robot warehouse are made from
warehouse_large_4000, which is shipped: ``warehouse.domain/warehouse_large_4000.json@5000:300``). Each
problem runs in its own process (so peak memory is its own), writes its output JSON as it goes and is checked by
``mrsched lorr check``'s code. Prints a table and the machine (with the load average: the CPU seconds column is
the figure to compare on a shared machine).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import resource
import sys
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

from mrsched.machine import machine_line

# Published LoRR 2024 best-known results (tasks, steps) and the start kit's default entry measured on this
# machine (tasks, steps, wall seconds), by problem name; the 4,000-agent warehouse shares the 5,000-agent
# instance's map and tasks, so its row shows that instance's figures for scale.
BEST_KNOWN = {
    "random_32_32_20_100": (1186, 500),
    "warehouse_large_5000": (94232, 5000),
    "warehouse_large_4000": (94232, 5000),
    "sortation_large_2000": (15508, 2000),
}
KIT_DEFAULT = {
    "random_32_32_20_100": (912, 500, 490.0),
    "warehouse_large_5000": (3332, 300, 287.0),
    "warehouse_large_4000": (3332, 300, 287.0),
}
DEFAULT_PROBLEMS = ["random.domain/random_32_32_20_100.json:500", "warehouse.domain/warehouse_small_200.json:500",
                    "warehouse.domain/warehouse_large_4000.json@5000:300"]


def _one(path: str, steps: int, assign: str, out: str, queue) -> None:
    from mrsched.lorr.check import check_output
    from mrsched.lorr.problem import read_problem
    from mrsched.lorr.run import LorrRun

    t0, c0 = time.perf_counter(), time.process_time()
    problem = read_problem(path)
    sim = LorrRun(problem, assign=assign)
    setup = time.perf_counter() - t0
    first = []

    def progress(s) -> None:
        if s.t == 1:
            first.append(s.wall_s)
        if s.t % 100 == 0:
            print(f"  {problem.name}: step {s.t}/{steps}, {s.finished} tasks, {s.wall_s:.0f} s", file=sys.stderr,
                  flush=True)

    t1 = time.perf_counter()
    result = sim.run(steps, Path(out), save_every_s=60.0, on_step=progress)
    wall = time.perf_counter() - t1
    cpu = time.process_time() - c0
    report = check_output(result, problem)
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    queue.put(dict(name=problem.name, agents=problem.team_size, steps=steps, tasks=result["numTaskFinished"],
                   setup=setup, first=first[0] if first else 0.0, wall=wall, cpu=cpu, peak=peak_mb,
                   valid=report.ok, why=report.problems[:1], tables=sim.cache.computed))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("problems", nargs="*", default=DEFAULT_PROBLEMS, help="PROBLEM.json[:STEPS] relative to --data")
    ap.add_argument("--data", required=True, type=Path, help="Directory holding the LoRR problems.")
    ap.add_argument("--assign", default="rematch")
    ap.add_argument("--out-dir", type=Path, default=Path("lorr-out"))
    ap.add_argument("--seed", type=int, default=0, help="Seed of the extra start cells (@TEAM).")
    args = ap.parse_args()
    args.out_dir.mkdir(parents=True, exist_ok=True)
    ctx = mp.get_context("fork")
    rows = []
    for spec in args.problems:
        rel, _, steps = spec.partition(":")
        rel, _, team = rel.partition("@")
        path = args.data / rel
        if not path.is_file():
            sys.exit(f"benchmarks/lorr.py: error: no problem file {path}")
        if team:
            from mrsched.lorr.scale import write_scaled

            path = write_scaled(path, int(team), args.seed, args.out_dir / "problems")
        queue = ctx.Queue()
        out = args.out_dir / f"{path.stem}.json"
        proc = ctx.Process(target=_one, args=(str(path), int(steps or 500), args.assign, str(out), queue))
        proc.start()
        rows.append(queue.get())
        proc.join()
    table = Table(title=f"LoRR 2024 · scheduler {args.assign} · planner pibt")
    for col in ("problem", "agents", "steps", "tasks", "best known", "kit default here", "setup s", "1st step s",
                "steps/wall s", "CPU s", "peak MB", "tables", "valid"):
        table.add_column(col, justify="right")
    for r in rows:
        best = BEST_KNOWN.get(r["name"])
        kit = KIT_DEFAULT.get(r["name"])
        table.add_row(r["name"], f"{r['agents']:,}", f"{r['steps']:,}", f"{r['tasks']:,}",
                      f"{best[0]:,} / {best[1]:,} steps" if best else "—",
                      f"{kit[0]:,} / {kit[1]} steps, {kit[2]:.0f} s" if kit else "—",
                      f"{r['setup']:.2f}", f"{r['first']:.2f}", f"{r['steps'] / r['wall']:.2f}", f"{r['cpu']:.1f}",
                      f"{r['peak']:,.0f}", f"{r['tables']:,}", "yes" if r["valid"] else f"NO: {r['why']}")
    con = Console(width=200)
    con.print(table)
    con.print(f"machine: {machine_line()}; load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
