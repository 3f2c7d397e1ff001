"""Single-run rankings (issue 23): the paper reports one run per cell — how often does one of our seeds rank the
schedulers as the paper's table does?

For every planner, metric and seed, the paper's four schedulers are ranked by that seed's value (lower is
better; a tie keeps the paper's row order). ``rank_counts`` counts each ranking over the seeds; ``paper_ranking``
is the paper's own order from its Tables II–IV (``paper_facts``); ``rank_summary`` says, per planner and metric,
how often the paper's exact ranking and its winner occur, and our most frequent ranking.
"""

from __future__ import annotations

import pandas as pd

from mrsched.bench.tables import PAPER_ROWS, TABLES, paper_value

#: The schedulers the paper ranks (its Tables II–IV rows), in its row order.
PAPER_SCHEDULERS = tuple(PAPER_ROWS)


def ranking_text(order: tuple[str, ...]) -> str:
    """``"darts < mi < fcfs < rm"``: best (lowest) first."""
    return " < ".join(order)


def paper_ranking(table_key: str, planner: str) -> tuple[str, ...] | None:
    """The paper's order of its four schedulers in one column of one table (lowest first), or None if missing."""
    vals = {s: paper_value(table_key, s, planner) for s in PAPER_SCHEDULERS}
    if any(v is None for v in vals.values()):
        return None
    return tuple(sorted(PAPER_SCHEDULERS, key=lambda s: (vals[s], PAPER_SCHEDULERS.index(s))))


def seed_rankings(summary: pd.DataFrame, metric: str, schedulers: tuple[str, ...] = PAPER_SCHEDULERS) -> pd.DataFrame:
    """One row per planner × seed with every scheduler present: the ranking of ``schedulers`` by ``metric``."""
    rows = []
    sub = summary[summary["scheduler"].isin(schedulers)]
    for p in dict.fromkeys(sub["planner"]):
        wide = sub[sub["planner"] == p].pivot_table(index="seed", columns="scheduler", values=metric, aggfunc="first")
        if any(s not in wide for s in schedulers):
            continue
        for seed, r in wide[list(schedulers)].dropna().iterrows():
            order = tuple(sorted(schedulers, key=lambda s: (float(r[s]), schedulers.index(s))))
            rows.append({"planner": p, "metric": metric, "seed": int(seed), "ranking": ranking_text(order),
                         "first": order[0]})
    return pd.DataFrame(rows, columns=["planner", "metric", "seed", "ranking", "first"])


def rank_counts(summary: pd.DataFrame) -> pd.DataFrame:
    """planner, metric, ranking, seeds (how many show it), share, is_paper: every ranking seen, commonest first."""
    rows = []
    for _num, col, _title, key in TABLES:
        ranks = seed_rankings(summary, col)
        for p in dict.fromkeys(ranks["planner"]):
            sub = ranks[ranks["planner"] == p]
            paper = paper_ranking(key, p)
            counts = sub["ranking"].value_counts()
            for ranking, n in counts.items():
                rows.append({"planner": p, "metric": col, "ranking": ranking, "seeds": int(n),
                             "share": n / len(sub), "is_paper": paper is not None and ranking == ranking_text(paper)})
    return pd.DataFrame(rows, columns=["planner", "metric", "ranking", "seeds", "share", "is_paper"])


def rank_summary(summary: pd.DataFrame) -> pd.DataFrame:
    """Per planner and metric: seeds, the paper's ranking and how many seeds show it, the paper's winner and how
    many seeds rank it first, our commonest ranking and its count, how many distinct rankings occur."""
    rows = []
    for _num, col, _title, key in TABLES:
        ranks = seed_rankings(summary, col)
        for p in dict.fromkeys(ranks["planner"]):
            sub = ranks[ranks["planner"] == p]
            paper = paper_ranking(key, p)
            counts = sub["ranking"].value_counts()
            rows.append({
                "planner": p, "metric": col, "seeds": len(sub),
                "paper_ranking": ranking_text(paper) if paper else None,
                "paper_ranking_seeds": int((sub["ranking"] == ranking_text(paper)).sum()) if paper else None,
                "paper_first": paper[0] if paper else None,
                "paper_first_seeds": int((sub["first"] == paper[0]).sum()) if paper else None,
                "commonest": counts.index[0], "commonest_seeds": int(counts.iloc[0]), "distinct": len(counts),
                "darts_first_seeds": int((sub["first"] == "darts").sum()),
            })
    return pd.DataFrame(rows)


def markdown_lines(summary: pd.DataFrame) -> list[str]:
    """The single-run ranking section: per planner and metric, the paper's ranking's frequency and ours."""
    s = rank_summary(summary)
    if s.empty:
        return []
    n = int(s["seeds"].max())
    lines = ["## Single-run rankings: how often one seed shows the paper's order", "",
             f"For each seed (of {n}), planner and metric, the paper's four schedulers ranked by that one run (lower "
             "is better), as the paper's single-run tables rank them. *paper's order*: the paper's ranking in that "
             "column of its table; seeds: how many of ours show exactly it; *paper's best*: how many rank the "
             "paper's lowest scheduler first.", "",
             "| planner | metric | paper's order | seeds | paper's best | seeds | our commonest order | seeds | "
             "orders seen | DARTS first |", "|---|---|---|---:|---|---:|---|---:|---:|---:|"]
    for _, r in s.iterrows():
        n = r["seeds"]
        lines.append(f"| {r['planner']} | {r['metric']} | {r['paper_ranking']} | {r['paper_ranking_seeds']}/{n} | "
                     f"{r['paper_first']} | {r['paper_first_seeds']}/{n} | {r['commonest']} | "
                     f"{r['commonest_seeds']}/{n} | {r['distinct']} | {r['darts_first_seeds']}/{n} |")
    return [*lines, ""]


def differ_lines(summary: pd.DataFrame) -> list[str]:
    """The paper's 36 single-run figures beside our means (± 95 % CI), and each column's order, paper vs ours."""
    from mrsched.bench.stats import t_interval

    planners = [p for p in ("astar", "cbs", "ecbs") if p in set(summary["planner"])]
    if not planners or any(s not in set(summary["scheduler"]) for s in PAPER_SCHEDULERS):
        return []
    head = "| scheduler | planner | " + " | ".join(f"{num} paper | {num} ours" for num, *_ in TABLES) + " |"
    lines = ["## The paper's 36 numbers beside ours", "",
             "Tables II (Σ completion), III (Σ waiting) and IV (DAPI), seconds: the paper's single run, and our mean "
             "± 95 % CI over seeds. Then each column's order, lowest first.", "", head,
             "|---|---|" + "---:|---:|" * len(TABLES)]
    for s in PAPER_SCHEDULERS:
        for p in planners:
            cells = []
            for _num, col, _t, key in TABLES:
                iv = t_interval(summary.loc[(summary["scheduler"] == s) & (summary["planner"] == p), col].to_numpy())
                pv = paper_value(key, s, p)
                cells += [f"{pv:.0f}" if pv is not None else "—", f"{iv.mean:.0f} ± {iv.half_width:.0f}"]
            lines.append(f"| {PAPER_ROWS[s]} | {p} | " + " | ".join(cells) + " |")
    lines += ["", "| planner | table | paper's order | our order (means) |", "|---|---|---|---|"]
    for p in planners:
        for num, col, _t, key in TABLES:
            means = {s: float(summary.loc[(summary["scheduler"] == s) & (summary["planner"] == p), col].mean())
                     for s in PAPER_SCHEDULERS}
            ours = tuple(sorted(PAPER_SCHEDULERS, key=lambda s: means[s]))
            paper = paper_ranking(key, p)
            lines.append(f"| {p} | {num} | {ranking_text(paper) if paper else '—'} | {ranking_text(ours)} |")
    return [*lines, ""]
