"""The paper's Tables II–IV from a grid's summary rows: mean ± 95 % CI per cell, the paper's figure, paired tests."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import pandas as pd

from mrsched.bench import fairness
from mrsched.bench.paper_facts import PAPER_TABLES
from mrsched.bench.stats import Equivalence, Interval, Paired, holm, paired, t_interval, tost

#: (table number, summary column, title, paper_facts key)
TABLES = (
    ("II", "completion_s", "Overall task completion time (s), sum over the tasks", "table_II_completion"),
    ("III", "waiting_s", "Overall robot waiting time (s), sum over the tasks", "table_III_waiting"),
    ("IV", "dapi", "Demand-aware performance index DAPI (s), Σ waiting × p_pickup", "table_IV_dapi"),
)

#: Our scheduler names → the paper's row names (and their order in the paper's tables).
PAPER_NAMES = {"mi": "min-interference", "rm": "rate-monotonic", "darts": "darts", "fcfs": "fcfs"}
PAPER_ROWS = {"mi": "Min-Interference", "rm": "Rate-monotonic", "darts": "DARTS", "fcfs": "FCFS"}
PAPER_PLANNERS = ("astar", "cbs", "ecbs")

def paper_value(table_key: str, scheduler: str, planner: str) -> float | None:
    """The paper's figure for a cell, or None for schedulers and planners the paper has not run."""
    name = PAPER_NAMES.get(scheduler)
    if name is None:
        return None
    return PAPER_TABLES[table_key].get(name, {}).get(planner)


@dataclass(frozen=True)
class Cell:
    """One table cell: scheduler × planner, its interval across seeds and the paper's figure."""

    table: str
    metric: str
    scheduler: str
    planner: str
    interval: Interval | None
    paper: float | None


def _row_order(schedulers: list[str]) -> list[str]:
    paper = [s for s in PAPER_ROWS if s in schedulers]
    return paper + [s for s in schedulers if s not in PAPER_ROWS]


def build_cells(summary: pd.DataFrame, *, with_paper: bool = True) -> list[Cell]:
    """Every cell of Tables II–IV that was run (scheduler × planner), with the paper's figure beside it.

    Planners and schedulers that were not run get no row or column: a table shows what this bench measured."""
    schedulers = _row_order(list(dict.fromkeys(summary["scheduler"])))
    planners = list(dict.fromkeys(summary["planner"]))
    cells = []
    for num, col, _title, key in TABLES:
        for s in schedulers:
            for p in planners:
                vals = summary.loc[(summary["scheduler"] == s) & (summary["planner"] == p), col]
                iv = t_interval(vals.to_numpy()) if len(vals) else None
                if iv is None:
                    continue
                pv = paper_value(key, s, p) if with_paper else None
                cells.append(Cell(num, col, s, p, iv, pv))
    return cells


@dataclass(frozen=True)
class Comparison:
    """DARTS (or another reference) minus one other scheduler on one metric and planner, paired by seed.

    ``p_holm``: the paired t-test's p adjusted by Holm over the family of every comparison built together
    (``build_comparisons``); ``equivalence``: TOST at ± a margin of the other's mean, when one was asked for.
    """

    planner: str
    metric: str
    reference: str
    other: str
    result: Paired
    p_holm: float = math.nan
    equivalence: Equivalence | None = None


def family_text(comps: list[Comparison]) -> str:
    """The family the Holm adjustment is over, in words: how many tests of what."""
    n = sum(1 for c in comps if not math.isnan(c.result.p_t))
    planners = len(dict.fromkeys(c.planner for c in comps))
    metrics = len(dict.fromkeys(c.metric for c in comps))
    pairs = len(dict.fromkeys((c.reference, c.other) for c in comps))
    return (f"all {n} paired t-tests of this benchmark ({planners} planner(s) × {metrics} metric(s) × {pairs} "
            "scheduler pair(s))")


def build_comparisons(summary: pd.DataFrame, reference: str = "darts", *, margin_pct: float | None = None,
                      pairs: tuple[tuple[str, str], ...] = ()) -> list[Comparison]:
    """For each planner and metric, ``reference`` against every other scheduler (then each extra ``(a, b)`` of
    ``pairs``: a − b), paired on the common seeds; Holm over all of them; TOST at ± ``margin_pct`` % if given."""
    present = set(summary["scheduler"])
    todo = []
    if reference in present:
        todo += [(reference, s) for s in _row_order(list(dict.fromkeys(summary["scheduler"]))) if s != reference]
    todo += [(a, b) for a, b in pairs if (a, b) not in todo]
    raw = []
    for p in dict.fromkeys(summary["planner"]):
        sub = summary[summary["planner"] == p]
        for _num, col, _title, _key in TABLES:
            wide = sub.pivot_table(index="seed", columns="scheduler", values=col, aggfunc="first")
            for a, b in todo:
                if a not in wide or b not in wide:
                    continue
                both = wide[[a, b]].dropna()
                eq = None
                if margin_pct is not None:
                    eq = tost((both[a] - both[b]).to_numpy(), margin_pct / 100.0 * abs(float(both[b].mean())))
                raw.append(Comparison(p, col, a, b, paired(both[a], both[b]), equivalence=eq))
    adjusted = holm([c.result.p_t for c in raw])
    return [Comparison(c.planner, c.metric, c.reference, c.other, c.result, q, c.equivalence)
            for c, q in zip(raw, adjusted, strict=True)]


def _fmt(x: float | None, digits: int = 2) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    return f"{x:.{digits}f}"


def _fmt_p(p: float) -> str:
    if math.isnan(p):
        return "—"
    return f"{p:.2g}" if p >= 0.001 else f"{p:.1e}"


def _cell_text(iv: Interval | None) -> str:
    if iv is None:
        return "not run"
    if math.isnan(iv.low):
        return _fmt(iv.mean)
    return f"{_fmt(iv.mean)} ± {_fmt(iv.half_width)}"


def _layout(cells: list[Cell], table: str) -> tuple[list[str], list[str], dict[tuple[str, str], Cell]]:
    sub = [c for c in cells if c.table == table]
    rows = list(dict.fromkeys(c.scheduler for c in sub))
    cols = list(dict.fromkeys(c.planner for c in sub))
    return rows, cols, {(c.scheduler, c.planner): c for c in sub}


def _row_name(s: str) -> str:
    return PAPER_ROWS.get(s, s)


def phase_frame(tasks: pd.DataFrame, after_tasks: int) -> pd.DataFrame:
    """DAPI and waiting summed per run before and after a demand shift (task ids < / ≥ ``after_tasks``)."""
    t = tasks.assign(dapi=tasks["waiting_s"] * tasks["p_pickup"],
                     phase=(tasks["id"] >= after_tasks).map({False: "before", True: "after"}))
    return (t.groupby(["planner", "scheduler", "seed", "phase"], sort=False)[["waiting_s", "dapi"]].sum()
            .reset_index())


def phase_tests(phases: pd.DataFrame, reference: str = "darts") -> pd.DataFrame:
    """One row per (planner, phase, scheduler ≠ reference): the paired Δ DAPI (scheduler − reference) and its
    t-test p, with ``p_holm`` adjusted by Holm over the family of every row (all planner × phase × scheduler tests
    of the phase table)."""
    wide = phases.pivot_table(index=["planner", "phase", "seed"], columns="scheduler", values="dapi")
    have = set(wide.index.droplevel("seed"))
    rows = []
    for p in dict.fromkeys(phases["planner"]):
        for ph in ("before", "after"):
            if (p, ph) not in have:
                continue
            sub = wide.loc[(p, ph)]
            if reference not in sub:
                continue
            for s in _row_order(list(dict.fromkeys(phases["scheduler"]))):
                if s == reference or s not in sub:
                    continue
                both = sub[[s, reference]].dropna()
                r = paired(both[s].to_numpy(), both[reference].to_numpy())
                rows.append({"planner": p, "phase": ph, "scheduler": s, "delta": r.diff.mean, "ci_low": r.diff.low,
                             "ci_high": r.diff.high, "p_ttest": r.p_t, "n": r.diff.n})
    out = pd.DataFrame(rows, columns=["planner", "phase", "scheduler", "delta", "ci_low", "ci_high", "p_ttest", "n"])
    out["p_holm"] = holm(out["p_ttest"].tolist()) if len(out) else []
    return out


def _phase_lines(phases: pd.DataFrame, after_tasks: int, reference: str = "darts") -> list[str]:
    tests = phase_tests(phases, reference)
    by = {(t.planner, t.phase, t.scheduler): t for t in tests.itertuples()}
    n_pl = tests["planner"].nunique()
    family = (f"the {len(tests)} paired t-tests of this table ({n_pl} planner{'s' if n_pl != 1 else ''} × "
              f"{tests['phase'].nunique()} phases × {tests['scheduler'].nunique()} schedulers vs {reference}, DAPI)")
    lines = [f"## DAPI before and after the demand shift (tasks 0–{after_tasks - 1} and from task {after_tasks} on)",
             "", "Sum of waiting × true p over the tasks of each phase, mean ± 95 % CI over seeds; Δ: paired "
             f"difference to {reference} (negative = lower than {reference}), p: paired t-test; p (Holm): that p "
             f"adjusted by Holm–Bonferroni over {family} — a difference holds at 5 % over the family if it is "
             "below 0.05.", "",
             "| planner | scheduler | before | Δ before | p | p (Holm) | after | Δ after | p | p (Holm) |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    wide = phases.pivot_table(index=["planner", "phase", "seed"], columns="scheduler", values="dapi")
    for p in dict.fromkeys(phases["planner"]):
        for s in _row_order(list(dict.fromkeys(phases["scheduler"]))):
            row = [p, _row_name(s)]
            for ph in ("before", "after"):
                if (p, ph) not in wide.index.droplevel("seed"):
                    row += ["—", "—", "—", "—"]  # a run too short to reach the shift has no "after"
                    continue
                row.append(_cell_text(t_interval(wide.loc[(p, ph)][s].to_numpy())))
                t = by.get((p, ph, s))
                if t is not None:
                    row += [f"{_fmt(t.delta)} [{_fmt(t.ci_low)}, {_fmt(t.ci_high)}]", _fmt_p(t.p_ttest),
                            _fmt_p(t.p_holm)]
                else:
                    row += ["—", "—", "—"]
            lines.append("| " + " | ".join(row) + " |")
    lines.append("")
    return lines


def _bound_lines(summary: pd.DataFrame) -> list[str]:
    """The offline bound: each scheduler's DAPI in % above the least DAPI its own run's arrivals allow."""
    if "dapi_above_bound_pct" not in summary or summary["dapi_above_bound_pct"].isna().all():
        return []
    schedulers = _row_order(list(dict.fromkeys(summary["scheduler"])))
    planners = list(dict.fromkeys(summary["planner"]))
    exact = summary["dapi_bound_exact"].astype(bool)
    lines = ["## DAPI above the offline bound (%)", "",
             "Per run and drop point, the bound is the least Σ waiting × p any service order could give for the bay "
             "arrivals *of that run* (a single machine, non-preemptive, release times; docs/design.md §7). The "
             "arrivals themselves depend on the schedule, so this measures the ordering at the drop points, not the "
             "best DAPI reachable. Cells: mean ± 95 % CI over seeds of (DAPI − bound) / bound. "
             f"Bounds proven optimal in {int(exact.sum())} of {len(summary)} runs; the others are valid lower "
             "bounds (HiGHS' dual bound).", "",
             "| scheduler ↓ planner → | " + " | ".join(planners) + " |",
             "|" + "|".join(["---"] + ["---:"] * len(planners)) + "|"]
    for s in schedulers:
        row = [_row_name(s)]
        for p in planners:
            vals = summary.loc[(summary["scheduler"] == s) & (summary["planner"] == p), "dapi_above_bound_pct"]
            row.append(_cell_text(t_interval(vals.dropna().to_numpy())) if len(vals) else "not run")
        lines.append("| " + " | ".join(row) + " |")
    lines.append("")
    return lines


def markdown(summary: pd.DataFrame, meta: dict[str, Any] | None = None, *, with_paper: bool = True,
             phases: pd.DataFrame | None = None, after_tasks: int | None = None, margin_pct: float | None = None,
             pairs: tuple[tuple[str, str], ...] = ()) -> str:
    """tables.md: run metadata, Tables II–IV (ours ± 95 % CI next to the paper's), paired comparisons (raw and
    Holm-adjusted p, TOST with ``margin_pct``), fairness per group."""
    cells = build_cells(summary, with_paper=with_paper)
    n_seeds = summary.groupby(["planner", "scheduler"])["seed"].nunique()
    lines = ["# Benchmark: the paper's Tables II–IV", ""]
    if meta:
        for k, v in meta.items():
            lines.append(f"- **{k}**: {v}")
        lines.append("")
    from mrsched.bench.grid import FEW_SEEDS, seeds_text

    lines += [
        f"Cells: mean over {seeds_text(int(n_seeds.min()), int(n_seeds.max()))} of the sum over the tasks of a run, "
        "± half-width of the 95 % t-interval across seeds. *paper*: the paper's single run (no interval).",
        "",
    ]
    if int(n_seeds.min()) < FEW_SEEDS:
        lines += [f"> **Few seeds**: with fewer than {FEW_SEEDS} seeds per cell the intervals are wide and unstable "
                  "and the paired tests have little power; run `--seeds 0-9` or more before comparing.", ""]
    for num, _col, title, _key in TABLES:
        rows, cols, by = _layout(cells, num)
        lines += [f"## Table {num}: {title}", ""]
        head = ["scheduler ↓ planner →"]
        for p in cols:
            head += [p] + ([f"{p} (paper)"] if with_paper else [])
        lines.append("| " + " | ".join(head) + " |")
        lines.append("|" + "|".join(["---"] + ["---:"] * (len(head) - 1)) + "|")
        for s in rows:
            row = [_row_name(s)]
            for p in cols:
                c = by.get((s, p))
                row.append(_cell_text(c.interval if c else None))
                if with_paper:
                    row.append(_fmt(c.paper if c else None))
            lines.append("| " + " | ".join(row) + " |")
        lines.append("")
    comps = build_comparisons(summary, margin_pct=margin_pct, pairs=pairs)
    if comps:
        refs = list(dict.fromkeys(c.reference for c in comps))
        title = "DARTS − other scheduler" if refs == ["darts"] else "a − b"
        eq_head = f" | TOST p (± {margin_pct:g} %)" if margin_pct is not None else ""
        lines += [f"## Paired comparisons: {title}, per planner (negative = the first lower = better)", "",
                  "Paired by seed (identical task streams). CI: 95 % t-interval of the mean difference; p: paired "
                  "t-test and Wilcoxon signed-rank test (two-sided); **p (Holm)**: the t-test's p adjusted by "
                  f"Holm–Bonferroni over the family of {family_text(comps)} — a claim holds at 5 % over the "
                  "family if it is below 0.05; wins: seeds where the first is lower; "
                  "MDE: the smallest true mean difference these seeds detect with 80 % power at the 5 % level "
                  "(from the spread of the paired differences)."
                  + (f" TOST: two one-sided paired t-tests against ± {margin_pct:g} % of the second's mean; "
                     "p < 0.05 means equivalent within that margin (not corrected: each equivalence claim "
                     "needs both tests)." if margin_pct is not None else ""), ""]
        for p in dict.fromkeys(c.planner for c in comps):
            lines += [f"### {p}", "",
                      "| metric | a − b | mean diff | 95 % CI | t | p (t-test) | p (Holm) | p (Wilcoxon) | wins | MDE"
                      + eq_head + " |",
                      "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|" + ("---:|" if eq_head else "")]
            for c in comps:
                if c.planner != p:
                    continue
                r = c.result
                ci = f"[{_fmt(r.diff.low)}, {_fmt(r.diff.high)}]"
                pair = (f"vs {_row_name(c.other)}" if c.reference == "darts"
                        else f"{_row_name(c.reference)} − {_row_name(c.other)}")
                eq = ""
                if c.equivalence is not None:
                    e = c.equivalence
                    eq = f" | {_fmt_p(e.p)}{' equivalent' if e.equivalent else ''}"
                lines.append(f"| {c.metric} | {pair} | {_fmt(r.diff.mean)} | {ci} | {_fmt(r.t)} | "
                             f"{_fmt_p(r.p_t)} | {_fmt_p(c.p_holm)} | {_fmt_p(r.p_wilcoxon)} | {r.wins}/{r.diff.n} | "
                             f"{_fmt(r.mde)}{eq} |")
            lines.append("")
    lines += fairness.markdown_lines(summary, _row_order(list(dict.fromkeys(summary["scheduler"]))), _row_name)
    if with_paper:
        from mrsched.bench import ranks

        lines += ranks.differ_lines(summary) + ranks.markdown_lines(summary)
    lines += _bound_lines(summary)
    if phases is not None and after_tasks is not None and not phases.empty:
        lines += _phase_lines(phases, after_tasks)
    return "\n".join(lines)


def cells_frame(summary: pd.DataFrame, *, with_paper: bool = True) -> pd.DataFrame:
    """tables.csv: one row per cell (table, metric, scheduler, planner, mean, CI, n, paper)."""
    rows = []
    for c in build_cells(summary, with_paper=with_paper):
        iv = c.interval
        rows.append({"table": c.table, "metric": c.metric, "scheduler": c.scheduler, "planner": c.planner,
                     "mean": iv.mean if iv else None, "ci_low": iv.low if iv else None,
                     "ci_high": iv.high if iv else None, "n": iv.n if iv else 0, "paper": c.paper})
    return pd.DataFrame(rows)


def comparisons_frame(summary: pd.DataFrame, *, margin_pct: float | None = None,
                      pairs: tuple[tuple[str, str], ...] = ()) -> pd.DataFrame:
    """comparisons.csv: one row per (planner, metric, pair) paired comparison; ``p_holm`` over all the rows,
    and the TOST columns when a margin is given."""
    rows = []
    for c in build_comparisons(summary, margin_pct=margin_pct, pairs=pairs):
        r = c.result
        row = {"planner": c.planner, "metric": c.metric, "reference": c.reference, "other": c.other,
               "mean_diff": r.diff.mean, "ci_low": r.diff.low, "ci_high": r.diff.high, "n": r.diff.n,
               "t": r.t, "p_ttest": r.p_t, "p_holm": c.p_holm, "p_wilcoxon": r.p_wilcoxon, "wins": r.wins,
               "mde_80": r.mde}
        if c.equivalence is not None:
            e = c.equivalence
            row.update(tost_margin=e.margin, tost_p=e.p, ci90_low=e.low90, ci90_high=e.high90,
                       equivalent=e.equivalent)
        rows.append(row)
    return pd.DataFrame(rows)


def _tex_escape(s: str) -> str:
    return s.replace("_", r"\_").replace("%", r"\%").replace("&", r"\&")


def latex(summary: pd.DataFrame, *, with_paper: bool = True) -> str:
    """tables.tex: Tables II–IV as booktabs tabulars, mean ± CI with the paper's figure in parentheses."""
    cells = build_cells(summary, with_paper=with_paper)
    out = ["% generated by mrsched bench; needs \\usepackage{booktabs}"]
    for num, _col, title, _key in TABLES:
        rows, cols, by = _layout(cells, num)
        out += [r"\begin{table}[t]", r"\centering", f"\\caption{{{_tex_escape(title)}; mean $\\pm$ 95\\% CI"
                + (" (paper)" if with_paper else "") + "}", f"\\label{{tab:bench-{num}}}",
                r"\begin{tabular}{l" + "r" * len(cols) + "}", r"\toprule",
                "Scheduler & " + " & ".join(cols) + r" \\", r"\midrule"]
        for s in rows:
            parts = []
            for p in cols:
                c = by.get((s, p))
                iv = c.interval if c else None
                txt = "--" if iv is None else (_fmt(iv.mean) if math.isnan(iv.low)
                                              else f"{_fmt(iv.mean)} $\\pm$ {_fmt(iv.half_width)}")
                if with_paper and c is not None and c.paper is not None:
                    txt += f" ({_fmt(c.paper)})"
                parts.append(txt)
            out.append(_tex_escape(_row_name(s)) + " & " + " & ".join(parts) + r" \\")
        out += [r"\bottomrule", r"\end{tabular}", r"\end{table}", ""]
    return "\n".join(out)
