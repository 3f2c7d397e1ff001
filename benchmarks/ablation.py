"""Ablation of the EECBS high-level techniques: each one on and off, on public MovingAI instances (issue #15).

CBS (optimal) with WDG, corridor and rectangle reasoning on their own and together (and with target conflicts
first, target claims and disjoint splitting on top), and ECBS(w) with each of
conflict prioritisation, bypass and explicit estimation search on its own and all together, on random-32-32-20
(30-60 agents) and warehouse-10-20-10-2-1 (40-100 agents), scenarios 1-2 by default (``--scens 1,2,3`` for
three). Per configuration: instances solved within the time limit, median runtime (an unsolved run counts as
the limit), median high-level nodes expanded over the instances *every* configuration of that search solved,
and the median sum of costs there.
One fresh process per run, one run at a time by default (the machine is shared).

Run: ``python benchmarks/ablation.py [--data DIR] [--time-limit 10] [--scens 1,2] [--jobs 1] [--quick]
[--only cbs] [--maps M1,M2] [--configs 'LABEL;LABEL'] [--name STEM]``. The
MovingAI maps and scenarios are read from ``--data`` or, if not given, the directory in ``MRSCHED_MOVINGAI``.
Prints a table; writes ``docs/results/ablation-planning.md`` (the table and the machine), ``ablation-planning.csv``
(every run) and ``ablation-planning.json`` (machine and settings); ``--name`` changes the file stem.
"""

from __future__ import annotations

import argparse
import csv
import json
import shlex
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, NoReturn

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from mrsched.errors import InputError
from mrsched.machine import machine_info, machine_line
from mrsched.world.movingai import DATA_ENV, movingai_dir

OUT = Path(__file__).resolve().parent.parent / "docs" / "results"
AGENTS = {"random-32-32-20": [30, 40, 50, 60], "warehouse-10-20-10-2-1": [40, 60, 80, 100]}
QUICK = {"random-32-32-20": [30, 40], "warehouse-10-20-10-2-1": [40, 60]}

#: (search, label, technique switches); the first of each search is its baseline (today's default).
CONFIGS: list[tuple[str, str, dict[str, bool]]] = [
    ("cbs", "CBS (ICBS + CG + target)", {}),
    ("cbs", "CBS + WDG", {"wdg": True}),
    ("cbs", "CBS + corridor", {"corridor": True}),
    ("cbs", "CBS + WDG + corridor", {"wdg": True, "corridor": True}),
    ("cbs", "CBS + rectangle", {"rectangle": True}),
    ("cbs", "CBS + corridor + rectangle", {"corridor": True, "rectangle": True}),
    ("cbs", "CBS + WDG + corridor + rectangle", {"wdg": True, "corridor": True, "rectangle": True}),
    ("cbs", "CBS + corridor + rectangle + target first", {"corridor": True, "rectangle": True, "target_first": True}),
    ("cbs", "CBS + corridor + rectangle + target first + claims",
     {"corridor": True, "rectangle": True, "target_first": True, "target_claim": True}),
    ("cbs", "CBS + corridor + rectangle + disjoint", {"corridor": True, "rectangle": True, "disjoint": True}),
    ("cbs", "CBS + corridor + rectangle + target first + claims + disjoint (mrsched plan)",
     {"corridor": True, "rectangle": True, "target_first": True, "target_claim": True, "disjoint": True}),
    ("cbs", "CBS + WDG + corridor + rectangle + target first + claims + disjoint",
     {"wdg": True, "corridor": True, "rectangle": True, "target_first": True, "target_claim": True,
      "disjoint": True}),
    ("ecbs", "ECBS", {}),
    ("ecbs", "ECBS + prioritize", {"prioritize": True}),
    ("ecbs", "ECBS + bypass", {"bypass": True}),
    ("ecbs", "ECBS + EES", {"ees": True}),
    ("ecbs", "ECBS + EES + prioritize + bypass", {"ees": True, "prioritize": True, "bypass": True}),
]


def _fail(msg: str) -> NoReturn:
    print(f"error: {msg}", file=sys.stderr)
    raise SystemExit(2)


def data_dir(given: Path | None, maps: list[str], scens: list[int]) -> Path:
    """The MovingAI directory with every file this run needs (:func:`mrsched.world.movingai.movingai_dir`); exit 2."""
    try:
        return movingai_dir(given, maps, scens)
    except InputError as e:
        _fail(str(e))


def _shown(argv: list[str]) -> list[str]:
    """The command line as recorded in the results, without the data directory (a path outside the repository)."""
    out, skip = [], False
    for a in argv:
        if skip:
            skip = False
        elif a == "--data":
            skip = True
        elif not a.startswith("--data="):
            out.append(a)
    return out


def run_one(job: dict[str, Any]) -> dict[str, Any]:
    """Solve one instance in this (fresh) process with one configuration."""
    from mrsched.planning import engine
    from mrsched.planning.solve import solve
    from mrsched.world.movingai import read_map, read_scen

    data = Path(job["data"])
    grid = read_map(data / f"{job['map']}.map")
    entries = read_scen(data / f"{job['map']}-random-{job['scen']}.scen", grid, job["agents"])
    t0 = time.perf_counter()
    res = solve(grid, [e.start for e in entries], [e.goal for e in entries], job["search"],
                w=job["w"] if job["search"] == "ecbs" else None, time_limit_s=job["limit"],
                max_nodes=2_000_000, options=job["options"])
    wall = time.perf_counter() - t0
    return {
        "map": job["map"], "scen": job["scen"], "agents": job["agents"], "config": job["config"],
        "search": job["search"], "w": job["w"] if job["search"] == "ecbs" else "",
        "engine": engine.name(),
        "status": res.status.value, "valid": res.stats.get("valid", ""), "runtime_s": round(wall, 4),
        "sum_of_costs": res.sum_of_costs if res.paths is not None else "", "lower_bound": res.lower_bound,
        "high_level_expanded": res.high_level_expanded, "high_level_generated": res.high_level_generated,
        "bypasses": res.stats.get("bypasses", 0),
    }


def _solved(r: dict[str, Any], limit: float) -> bool:
    return r["status"] == "solved" and r["valid"] is True and r["runtime_s"] <= limit


def summarise(runs: list[dict[str, Any]], limit: float) -> list[dict[str, Any]]:
    """One row per (map, configuration); nodes and costs compared on the instances all configurations solved."""
    out = []
    for m in sorted({r["map"] for r in runs}):
        for search in ("cbs", "ecbs"):
            rs = [r for r in runs if r["map"] == m and r["search"] == search]
            if not rs:
                continue
            inst = sorted({(r["scen"], r["agents"]) for r in rs})
            configs = [c for s, c, _ in CONFIGS if s == search and any(r["config"] == c for r in rs)]
            by = {(r["config"], r["scen"], r["agents"]): r for r in rs}
            common = [i for i in inst if all(_solved(by[(c, *i)], limit) for c in configs if (c, *i) in by)]
            for c in configs:
                mine = [by[(c, *i)] for i in inst if (c, *i) in by]
                ok = [r for r in mine if _solved(r, limit)]
                both = [by[(c, *i)] for i in common if (c, *i) in by]
                out.append({
                    "map": m, "config": c, "instances": len(mine), "solved": len(ok),
                    "median_runtime_s": round(statistics.median(
                        [r["runtime_s"] if _solved(r, limit) else limit for r in mine]), 3) if mine else "",
                    "common": len(both),
                    "median_hl_expanded_common": statistics.median([r["high_level_expanded"] for r in both])
                    if both else "",
                    "median_soc_common": statistics.median([r["sum_of_costs"] for r in both]) if both else "",
                    "invalid": sum(1 for r in mine if r["status"] == "solved" and r["valid"] is not True),
                })
    return out


def table_markdown(rows: list[dict[str, Any]], limit: float, w: float, scens: list[int], engine: str) -> str:
    lines = [
        "| map | configuration | solved | median runtime (s) | HL nodes (median, common) | SoC (median, common) |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(f"| {r['map']} | {r['config']} | {r['solved']}/{r['instances']} | {r['median_runtime_s']} | "
                     f"{r['median_hl_expanded_common']} ({r['common']} inst.) | {r['median_soc_common']} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=None, help=f"MovingAI directory (default: ${DATA_ENV})")
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--w", type=float, default=1.1, help="ECBS bound (default 1.1: the high level matters)")
    ap.add_argument("--scens", default="1,2", help="scenario numbers, comma-separated (default 1,2)")
    ap.add_argument("--jobs", type=int, default=1, help="runs at a time (default 1: the machine is shared)")
    ap.add_argument("--quick", action="store_true", help="two agent counts per map, scenario 1")
    ap.add_argument("--only", choices=("cbs", "ecbs"), default=None, help="one search's configurations only")
    ap.add_argument("--configs", default=None,
                    help="only these configurations: their labels, separated by ';' (e.g. 'CBS + corridor;"
                         "CBS + corridor + rectangle')")
    ap.add_argument("--maps", default=None, help=f"only these maps, comma-separated (of {', '.join(AGENTS)})")
    ap.add_argument("--name", default="ablation-planning",
                    help="file stem of the outputs in --out (default ablation-planning)")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    try:
        scens = [int(s) for s in args.scens.split(",") if s.strip()]
    except ValueError:
        _fail(f"--scens: not a list of numbers: {args.scens!r}")
    if not scens or args.time_limit <= 0 or args.jobs < 1 or args.w < 1:
        _fail("--scens must list at least one scenario, --time-limit > 0, --jobs >= 1, --w >= 1")
    agents = QUICK if args.quick else AGENTS
    if args.maps is not None:
        wanted = [m.strip() for m in args.maps.split(",") if m.strip()]
        unknown = [m for m in wanted if m not in AGENTS]
        if unknown or not wanted:
            _fail(f"--maps: unknown map(s) {', '.join(unknown) or '(none given)'}; valid: {', '.join(AGENTS)}")
        agents = {m: ks for m, ks in agents.items() if m in wanted}
    if args.quick:
        scens = scens[:1]
    data = data_dir(args.data, list(agents), scens)
    configs = [c for c in CONFIGS if args.only is None or c[0] == args.only]
    if args.configs is not None:
        labels = [x.strip() for x in args.configs.split(";") if x.strip()]
        unknown = [x for x in labels if x not in {c[1] for c in CONFIGS}]
        if unknown or not labels:
            _fail(f"--configs: unknown configuration(s) {', '.join(unknown) or '(none given)'}; valid: "
                  f"{'; '.join(c[1] for c in CONFIGS)}")
        configs = [c for c in configs if c[1] in labels]
        if not configs:
            _fail("--configs: none of them is a configuration of --only's search")
    jobs = [{"data": str(data), "map": m, "scen": s, "agents": k, "search": search, "config": label,
             "options": opts, "w": args.w, "limit": args.time_limit}
            for m, ks in agents.items() for k in ks for s in scens for search, label, opts in configs]
    console = Console(stderr=True)
    console.print(f"{len(jobs)} runs, time limit {args.time_limit:g} s · {machine_line()}")
    runs: list[dict[str, Any]] = []
    with ProcessPoolExecutor(max_workers=args.jobs, max_tasks_per_child=1) as pool, Progress(
            TextColumn("[bold]ablation"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
            TextColumn("{task.description}"), console=console) as bar:
        task = bar.add_task("", total=len(jobs))
        for r in pool.map(run_one, jobs):
            runs.append(r)
            bar.update(task, advance=1, description=f"{r['map']} {r['agents']} {r['config']}")
    rows = summarise(runs, args.time_limit)
    engine = ",".join(sorted({r["engine"] for r in runs}))
    table = Table(title=f"EECBS ablation · limit {args.time_limit:g} s · ECBS w={args.w:g} · engine {engine}")
    for col in ("map", "configuration", "solved", "median s", "HL nodes (common)", "SoC (common)"):
        table.add_column(col, justify="left" if col in ("map", "configuration") else "right")
    for r in rows:
        table.add_row(r["map"], r["config"], f"{r['solved']}/{r['instances']}", str(r["median_runtime_s"]),
                      f"{r['median_hl_expanded_common']} ({r['common']})", str(r["median_soc_common"]))
    Console(width=150).print(table)
    invalid = sum(r["invalid"] for r in rows)
    if invalid:
        console.print(f"[red]{invalid} solved runs had an invalid plan[/red]")
    args.out.mkdir(parents=True, exist_ok=True)
    info = machine_info()
    settings = {"time_limit_s": args.time_limit, "w": args.w, "scenarios": scens, "agents": agents,
                "jobs": args.jobs, "engine": engine, "configs": [c[1] for c in configs]}
    with (args.out / f"{args.name}.csv").open("w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=list(runs[0]))
        wr.writeheader()
        wr.writerows(runs)
    (args.out / f"{args.name}.json").write_text(json.dumps({"machine": info, "settings": settings,
                                                                 "summary": rows}, indent=2) + "\n")
    md = [
        "# Ablation of the EECBS techniques (generated by `python benchmarks/ablation.py"
        + "".join(f" {shlex.quote(a)}" for a in _shown(sys.argv[1:] if argv is None else argv)) + "`)",
        "",
        f"Time limit {args.time_limit:g} s per run, ECBS w = {args.w:g}, scenarios {', '.join(map(str, scens))}, "
        f"agents {'; '.join(f'{m}: {ks}' for m, ks in agents.items())}; {args.jobs} run(s) at a time, one "
        f"fresh process each; planning engine: {engine}. Runtimes are wall-clock on a shared, loaded machine.",
        "",
        f"Machine: {machine_line()}",
        "",
        "*solved*: valid plan within the limit. *median runtime*: over all instances, an unsolved one counted as "
        "the limit. *HL nodes* and *SoC*: medians over the instances every configuration of that search solved "
        "(their number in brackets).",
        "",
        table_markdown(rows, args.time_limit, args.w, scens, engine),
        "",
    ]
    (args.out / f"{args.name}.md").write_text("\n".join(md))
    console.print(f"wrote {args.out / (args.name + '.md')}")
    return 1 if invalid else 0


if __name__ == "__main__":
    raise SystemExit(main())
