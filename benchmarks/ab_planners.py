"""Interleaved A/B of two checkouts' one-shot planners on the MovingAI instances of ``benchmarks/planners.py``.

Two benchmark runs made one after the other can differ by the machine's drift alone (on the shared 2-core VM the same
code ran 1.28x slower 2.5 h later), so this runs both sides in the same minutes: for every instance, ``--rounds``
rounds of one fresh process of this checkout (its native high level) and one fresh process of ``--base`` (a
checkout with its extension built, run on its native engine), one process at a time, the order alternating from
round to round. A side's runtime is its median over the rounds; the speed-up is base over this checkout; the sums of
costs must agree. An instance neither side solves in the first round is not run again. Prints a table per planner
and writes ``--out`` (JSON: the machine, every runtime, the medians).

Run: ``python benchmarks/ab_planners.py --base DIR [--data DIR] [--rounds 3] [--planners cbs ecbs] [--maps ...]
[--quick] [--out FILE]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path
from typing import NoReturn

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from mrsched.errors import InputError
from mrsched.machine import machine_info, machine_line
from mrsched.world.movingai import DATA_ENV, movingai_dir

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
#: the instances of benchmarks/planners.py (kept equal to its AGENTS)
AGENTS = {
    "random-32-32-20": {"cbs": [30, 40, 50, 60], "ecbs": [30, 40, 50, 60]},
    "warehouse-10-20-10-2-1": {"cbs": [40, 60, 80, 100], "ecbs": [50, 100, 150, 200, 250]},
}
# One instance in a fresh interpreter of a checkout: its benchmarks/planners.py's run_one (which takes the engine
# as "engine" in older checkouts and the high level as "high_level" in newer ones; both are given).
CHILD = """
import json, os, sys
for v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(v, "1")
job = json.loads(sys.argv[1])
sys.path.insert(0, job.pop("benchmarks"))
from planners import run_one
r = run_one(job)
print(json.dumps({k: r[k] for k in ("status", "runtime_s", "sum_of_costs")}))
"""


def _fail(msg: str) -> NoReturn:
    print(f"ab_planners: error: {msg}", file=sys.stderr)
    raise SystemExit(2)


def run(tree: Path, job: dict, limit: float) -> dict:
    """One instance in a fresh process of the checkout ``tree`` (its src/ first on the path)."""
    env = {**os.environ, "PYTHONPATH": str(tree / "src")}
    full = {**job, "benchmarks": str(tree / "benchmarks"), "engine": "native", "high_level": "native",
            "limit": limit, "w": 1.5 if job["planner"] == "ecbs" else None}
    p = subprocess.run([sys.executable, "-c", CHILD, json.dumps(full)], capture_output=True, text=True, env=env,
                       cwd=tree, timeout=limit * 4 + 120)
    lines = p.stdout.strip().splitlines()
    if p.returncode != 0 or not lines:
        _fail(f"{tree}: {job}: the run failed: {(p.stderr.strip().splitlines() or ['no output'])[-1]}")
    return json.loads(lines[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--base", type=Path, required=True, help="the other checkout (its extension built)")
    ap.add_argument("--data", type=Path, default=None, help=f"MovingAI maps and scenarios (default: ${DATA_ENV})")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--time-limit", type=float, default=30.0)
    ap.add_argument("--planners", nargs="+", choices=["cbs", "ecbs"], default=["cbs", "ecbs"])
    ap.add_argument("--maps", nargs="+", choices=list(AGENTS), default=list(AGENTS))
    ap.add_argument("--quick", action="store_true", help="the smallest agent count of each map only")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "results" / "ab-planners.json")
    a = ap.parse_args()
    if a.rounds < 1:
        _fail(f"--rounds: must be at least 1, got {a.rounds}")
    base = a.base.resolve()
    if not (base / "benchmarks" / "planners.py").is_file() or not (base / "src" / "mrsched").is_dir():
        _fail(f"--base: {base} is not a mrsched checkout (no benchmarks/planners.py or src/mrsched)")
    try:
        data = movingai_dir(a.data, a.maps, [1, 2, 3])
    except InputError as e:
        _fail(str(e))
    console = Console()
    jobs = [{"data": str(data), "map": m, "scen": s, "agents": k, "planner": p}
            for p in a.planners for m in a.maps for k in AGENTS[m][p][:1 if a.quick else None] for s in (1, 2, 3)]
    results: dict[str, dict] = {}
    with Progress(TextColumn("[bold]A/B"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  TextColumn("{task.description}"), console=console) as bar:
        task = bar.add_task("", total=len(jobs))
        for job in jobs:
            key = f"{job['planner']} {job['map']} {job['scen']} {job['agents']}"
            bar.update(task, description=key)
            this, other = [], []
            for r in range(a.rounds):
                for side in (("this", "base") if r % 2 == 0 else ("base", "this")):
                    (this if side == "this" else other).append(run(ROOT if side == "this" else base, job,
                                                                   a.time_limit))
                if r == 0 and not any(x["status"] == "solved" for x in this + other):
                    break
            results[key] = {"this": this, "base": other}
            bar.advance(task)
    summary = {}
    for planner in a.planners:
        ratios, same, solved = [], True, [0, 0, 0]
        for key, v in results.items():
            if not key.startswith(planner + " "):
                continue
            solved[2] += 1
            ok_t = all(x["status"] == "solved" and x["runtime_s"] <= a.time_limit for x in v["this"])
            ok_b = all(x["status"] == "solved" and x["runtime_s"] <= a.time_limit for x in v["base"])
            solved[0] += ok_t
            solved[1] += ok_b
            if ok_t and ok_b:
                mt = statistics.median(x["runtime_s"] for x in v["this"])
                mb = statistics.median(x["runtime_s"] for x in v["base"])
                v["speedup"] = mb / max(mt, 1e-6)
                ratios.append(v["speedup"])
                same = same and v["this"][0]["sum_of_costs"] == v["base"][0]["sum_of_costs"]
        summary[planner] = {"median_speedup": statistics.median(ratios) if ratios else None,
                            "both_solved": len(ratios), "solved_this": solved[0], "solved_base": solved[1],
                            "instances": solved[2], "same_sum_of_costs": same}
    table = Table(title=f"A/B, {a.rounds} rounds · {machine_line()}")
    for col in ("planner", "solved this / base", "both solved", "median speed-up base/this", "same SoC"):
        table.add_column(col, justify="right")
    for planner, s in summary.items():
        med = f"{s['median_speedup']:.2f}x" if s["median_speedup"] is not None else "-"
        table.add_row(planner, f"{s['solved_this']}/{s['instances']} / {s['solved_base']}/{s['instances']}",
                      str(s["both_solved"]), med, str(s["same_sum_of_costs"]))
    console.print(table)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps({"machine": machine_info(), "base": str(base.name), "rounds": a.rounds,
                                 "time_limit_s": a.time_limit, "summary": summary, "runs": results}, indent=1))
    console.print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
