"""Which conclusions survive a layout change: the paper's pickup stations permuted over the map's dock sites.

Usage: ``python benchmarks/layouts.py [--seeds 0-19] [--workers 2] [--out docs/results/layouts] [--table-only]``.

The ``paper`` map has five pickup docks down its west wall, P1 at the top (nearest D1, top of the east wall) to
P5 at the bottom. A layout is an order of the docks from the top; each pickup point keeps its own dock (as many
loading cells as its group has robots), its probability and its drop table; groups keep their parking pockets.
So only the distances change: which pickup point is near D1, and so the nominal cycles that rate-monotonic
ranks by. Layouts: the paper's (P5 farthest from D1), P5 in the middle, P5 nearest, and three random orders
(``numpy.random.default_rng(23)``). Each is written as ``<out>/<layout>/scenario.toml`` and run as one
``mrsched bench`` (astar; fcfs, rm, ``rm:period=observed``, mi, cmu, darts) into ``<out>/<layout>/``, whose
tables.md records the machine and the wall time. Then ``<out>/layouts.md`` and ``layouts.csv``: per layout the
mean DAPI of every scheduler and DARTS − each, paired (95 % CI, raw p, Holm p over the whole layout family, TOST
at ± ``--margin`` % of the other's mean), and the conclusions checked in every layout.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from mrsched.bench.stats import holm, paired, t_interval, tost
from mrsched.cli import main
from mrsched.machine import machine_info
from mrsched.world.builtin import PAPER_GROUP_SIZES, paper_scenario
from mrsched.world.grid import Grid
from mrsched.world.scenario import PickupPoint, Scenario
from mrsched.world.scenario_toml import scenario_to_toml_text

SCHEDULERS = ("fcfs", "rm", "rm:period=observed", "mi", "cmu", "darts")
REFERENCE = "darts"
NAMED = {"paper": (0, 1, 2, 3, 4), "p5-middle": (0, 1, 4, 2, 3), "p5-nearest": (4, 0, 1, 2, 3)}
#: Layouts whose groups also park in dock order (the top dock's group in the first north pockets, ...), so that a
#: group near D1 also starts near it; the others keep the paper's pockets (Ψ5 on the south wall).
HOMES = {"p5-nearest-homes": (4, 0, 1, 2, 3)}


def layouts(n_random: int = 3, seed: int = 23) -> dict[str, tuple[int, ...]]:
    """Layout name → dock order from the top (pickup indices): the named three, then ``n_random`` new orders."""
    out = {**NAMED, **HOMES}
    rng = np.random.default_rng(seed)
    while len(out) < len(NAMED) + len(HOMES) + n_random:
        order = tuple(int(i) for i in rng.permutation(len(PAPER_GROUP_SIZES)))
        if order not in out.values():
            out["random-" + "".join(str(i + 1) for i in order)] = order
    return out


def permuted_paper(order: tuple[int, ...], name: str, homes: bool = False) -> Scenario:
    """The paper scenario with its pickup docks stacked down the west wall in ``order`` (top first); with
    ``homes`` the parking pockets, north wall first, are handed out to the groups in the same order."""
    sc = paper_scenario()
    g = sc.grid
    if sorted(order) != list(range(len(sc.pickups))):
        raise ValueError(f"{order} is not a permutation of the {len(sc.pickups)} pickup points")
    rows = [["." if g.free[r * g.width + c] else "@" for c in range(g.width)] for r in range(g.height)]
    docks: dict[int, list[int]] = {}
    r = 2
    for i in order:
        docks[i] = list(range(r, r + PAPER_GROUP_SIZES[i]))
        r += PAPER_GROUP_SIZES[i] + 1
    dock_rows = {rr for d in docks.values() for rr in d}
    for rr in range(1, g.height - 1):
        rows[rr][1] = "." if rr in dock_rows else "@"
    grid = Grid.from_lines(["".join(row) for row in rows])
    sc.grid = grid
    sc.pickups = [PickupPoint(pk.name, [grid.cell(rr, 1) for rr in docks[i]], [grid.cell(rr, 0) for rr in docks[i]])
                  for i, pk in enumerate(sc.pickups)]
    if homes:
        pockets = [c for gr in sc.groups for c in gr.parking]  # paper order: north wall first, then south
        k = 0
        for i in order:
            sc.groups[i].parking = pockets[k:k + len(sc.groups[i].parking)]
            k += len(sc.groups[i].parking)
    sc.name = f"paper-{name}"
    sc.description = "paper, pickup docks from the top: " + ", ".join(f"P{i + 1}" for i in order)
    sc.validate(sc.name)
    return sc


def distance_to_d1(sc: Scenario, pickup: int) -> int:
    """Grid distance from the pickup point's first loading cell to D1's first bay cell."""
    return int(sc.grid.distance(sc.pickups[pickup].cells[0], sc.drops[0].bay[0]))


def layout_rows(summary: pd.DataFrame, layout: str, margin_pct: float) -> list[dict]:
    """DARTS − every other scheduler on DAPI in one layout, paired by seed (raw p; Holm added by the caller)."""
    wide = summary.pivot_table(index="seed", columns="scheduler", values="dapi", aggfunc="first")
    rows = []
    for s in SCHEDULERS:
        if s not in wide:
            continue
        iv = t_interval(wide[s].to_numpy())
        row = {"layout": layout, "scheduler": s, "dapi": iv.mean, "dapi_ci": iv.half_width, "n": iv.n}
        if s != REFERENCE and REFERENCE in wide:
            both = wide[[REFERENCE, s]].dropna()
            r = paired(both[REFERENCE], both[s])
            eq = tost((both[REFERENCE] - both[s]).to_numpy(), margin_pct / 100.0 * float(both[s].mean()))
            row.update(diff=r.diff.mean, ci_low=r.diff.low, ci_high=r.diff.high, pct=100 * r.diff.mean / both[s].mean(),
                       p=r.p_t, wins=r.wins, tost_p=eq.p, equivalent=eq.equivalent)
        rows.append(row)
    return rows


def _p(p: float) -> str:
    return "—" if p != p else (f"{p:.2g}" if p >= 0.001 else f"{p:.1e}")


def table(out: Path, order_of: dict[str, tuple[int, ...]], margin_pct: float) -> tuple[pd.DataFrame, dict]:
    """layouts.csv / layouts.md from every layout directory already written under ``out``."""
    rows, info = [], {}
    for name, order in order_of.items():
        f = out / name / "summary.csv"
        if not f.is_file():
            continue
        summary = pd.read_csv(f)
        rows += layout_rows(summary, name, margin_pct)
        sc = permuted_paper(order, name, name in HOMES)
        info[name] = {"order": ", ".join(f"P{i + 1}" for i in order), "slot": order.index(4) + 1,
                      "p5_d1": distance_to_d1(sc, 4), "p1_d1": distance_to_d1(sc, 0)}
    df = pd.DataFrame(rows)
    if df.empty:
        return df, info
    df["p_holm"] = holm(df["p"].to_numpy())
    df.to_csv(out / "layouts.csv", index=False)
    return df, info


def markdown(df: pd.DataFrame, info: dict, margin_pct: float, seeds: str) -> str:
    n_tests = int(df["p"].notna().sum())
    lines = ["# DAPI per layout: the paper's pickup docks permuted down the west wall", "",
             f"astar, 200 tasks, seeds {seeds} per layout. Cells: mean Σ waiting × p over seeds; Δ: DARTS − other, "
             "paired by seed, 95 % CI, % of the other's mean; p: paired t-test, raw and Holm-adjusted over the "
             f"family of all {n_tests} DARTS-vs-other tests of this table; TOST: equivalence within ± {margin_pct:g} % "
             "of the other's mean (p < 0.05: equivalent).", "",
             "- **machine**: " + ", ".join(f"{k}: {v}" for k, v in machine_info().items()), "",
             "| layout | docks from the top | P5 slot | P5→D1 | P1→D1 |", "|---|---|---:|---:|---:|"]
    for name, d in info.items():
        lines.append(f"| {name} | {d['order']} | {d['slot']} | {d['p5_d1']} | {d['p1_d1']} |")
    lines += ["", "| layout | scheduler | DAPI | Δ DARTS − it [95 % CI] | Δ % | p | p (Holm) | wins | TOST p |",
              "|---|---|---:|---|---:|---:|---:|---:|---:|"]
    for _, r in df.iterrows():
        if r["scheduler"] == REFERENCE:
            lines.append(f"| {r['layout']} | **{r['scheduler']}** | {r['dapi']:.0f} ± {r['dapi_ci']:.0f} | — | — | — "
                         "| — | — | — |")
            continue
        lines.append(f"| {r['layout']} | {r['scheduler']} | {r['dapi']:.0f} ± {r['dapi_ci']:.0f} | "
                     f"{r['diff']:+.0f} [{r['ci_low']:+.0f}, {r['ci_high']:+.0f}] | {r['pct']:+.1f} | {_p(r['p'])} | "
                     f"{_p(r['p_holm'])} | {int(r['wins'])}/{int(r['n'])} | {_p(r['tost_p'])} |")
    lines += ["", "## Conclusions, layout by layout", "",
              "below: DARTS lower with Holm p < 0.05; level: TOST equivalent; — neither (no evidence either way).", "",
              "| layout | " + " | ".join(s for s in SCHEDULERS if s != REFERENCE) + " | ranking by mean DAPI |",
              "|---|" + "---|" * (len(SCHEDULERS) - 1) + "---|"]
    for name in info:
        sub = df[df["layout"] == name]
        cells = []
        for s in SCHEDULERS:
            if s == REFERENCE:
                continue
            r = sub[sub["scheduler"] == s]
            if r.empty:
                cells.append("not run")
                continue
            r = r.iloc[0]
            cells.append("below" if (r["p_holm"] < 0.05 and r["diff"] < 0) else
                         "level" if r["equivalent"] else "**above**" if (r["p_holm"] < 0.05 and r["diff"] > 0)
                         else "—")
        rank = " < ".join(sub.sort_values("dapi")["scheduler"])
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {rank} |")
    return "\n".join(lines) + "\n"


def run(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0-19")
    ap.add_argument("--tasks", default="200")
    ap.add_argument("--workers", default="2")
    ap.add_argument("--margin", type=float, default=5.0, help="TOST margin, %% of the other scheduler's mean DAPI.")
    ap.add_argument("--out", type=Path, default=Path("docs/results/layouts"))
    ap.add_argument("--only", help="Run only these layouts (comma-separated names).")
    ap.add_argument("--schedulers", default=",".join(SCHEDULERS), help="Schedulers (default: all six).")
    ap.add_argument("--table-only", action="store_true", help="Rebuild layouts.md from the runs already written.")
    args = ap.parse_args(argv)
    order_of = layouts()
    timings = []
    for name, order in order_of.items():
        if args.table_only or (args.only and name not in args.only.split(",")):
            continue
        d = args.out / name
        d.mkdir(parents=True, exist_ok=True)
        toml = d / "scenario.toml"
        toml.write_text(scenario_to_toml_text(permuted_paper(order, name, name in HOMES)))
        t0 = time.perf_counter()
        rc = main(["bench", "--scenario", str(toml), "--planners", "astar", "--schedulers", args.schedulers,
                   "--seeds", args.seeds, "--tasks", args.tasks, "--workers", args.workers, "--out", str(d)])
        if rc:
            return rc
        timings.append((name, time.perf_counter() - t0))
    df, info = table(args.out, order_of, args.margin)
    if not df.empty:
        (args.out / "layouts.md").write_text(markdown(df, info, args.margin, args.seeds))
        print((args.out / "layouts.md").read_text())
    if timings:
        print("\n| layout | wall (s) |\n|---|---:|")
        for name, wall in timings:
            print(f"| {name} | {wall:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(run())
