"""Tables II–IV from summary rows: the cells that were run, the paper's figures beside them, means, CIs, comparisons."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from mrsched.bench import tables
from mrsched.bench.paper_facts import PAPER_TABLES


def _summary(planners=("astar",), schedulers=("fcfs", "rm", "mi", "darts"), seeds=range(4)) -> pd.DataFrame:
    rng = np.random.default_rng(0)
    rows = []
    for p in planners:
        for k, s in enumerate(schedulers):
            for seed in seeds:
                w = 15000 + 100 * k + rng.normal(0, 300)
                rows.append({"planner": p, "scheduler": s, "seed": seed, "completion_s": w + 22000,
                             "waiting_s": w, "dapi": 0.3 * w - 40 * k})
    return pd.DataFrame(rows)


def test_paper_figures_match_paper_facts(paper_facts):
    for key, table in PAPER_TABLES.items():
        assert table == paper_facts[key]


def test_markdown_shows_the_paper_beside_run_cells_and_no_column_for_planners_not_run():
    md = tables.markdown(_summary())  # astar only
    for key in ("table_II_completion", "table_III_waiting", "table_IV_dapi"):
        for sched, row in PAPER_TABLES[key].items():
            assert f"{row['astar']:.2f}" in md, (key, sched)
    heads = [line for line in md.splitlines() if line.startswith("| scheduler ↓ planner →")]
    assert heads and all("astar (paper)" in h and "cbs" not in h and "ecbs" not in h for h in heads), heads
    assert "not run" not in md


def test_cells_are_mean_and_t_interval_over_seeds():
    df = _summary()
    cells = tables.cells_frame(df)
    got = cells[(cells.table == "IV") & (cells.scheduler == "darts") & (cells.planner == "astar")].iloc[0]
    x = df[(df.scheduler == "darts")]["dapi"].to_numpy()
    lo, hi = stats.t.interval(0.95, len(x) - 1, loc=x.mean(), scale=stats.sem(x))
    assert (got["mean"], got["ci_low"], got["ci_high"]) == pytest.approx((x.mean(), lo, hi))
    assert got["paper"] == PAPER_TABLES["table_IV_dapi"]["darts"]["astar"]
    md = tables.markdown(df)
    assert f"| DARTS | {x.mean():.2f} ± {(hi - lo) / 2:.2f} | 4657.79 |" in md


def test_comparisons_pair_darts_with_each_other_scheduler_per_planner():
    df = _summary(planners=("astar", "cbs"))
    comp = tables.comparisons_frame(df)
    assert set(comp.other) == {"fcfs", "rm", "mi"}
    assert len(comp) == 2 * 3 * 3  # planners × metrics × others
    row = comp[(comp.planner == "cbs") & (comp.metric == "dapi") & (comp.other == "rm")].iloc[0]
    sub = df[df.planner == "cbs"].pivot(index="seed", columns="scheduler", values="dapi")
    tt = stats.ttest_rel(sub["darts"], sub["rm"])
    assert row["mean_diff"] == pytest.approx((sub["darts"] - sub["rm"]).mean())
    assert row["p_ttest"] == pytest.approx(tt.pvalue)
    assert "### cbs" in tables.markdown(df)


def test_latex_has_every_table():
    tex = tables.latex(_summary())
    assert tex.count(r"\begin{tabular}") == 3
    assert "4657.79" in tex and r"\pm" in tex


def test_other_scenarios_omit_the_paper_columns():
    md = tables.markdown(_summary(), with_paper=False)
    assert "(paper)" not in md and "4657.79" not in md


def test_phase_frame_splits_each_run_at_the_shift():
    tasks = pd.DataFrame({"planner": "astar", "scheduler": ["darts"] * 4 + ["fcfs"] * 4, "seed": 0,
                          "id": [0, 1, 2, 3] * 2, "waiting_s": [10.0, 20.0, 30.0, 40.0, 1.0, 2.0, 3.0, 4.0],
                          "p_pickup": [0.5, 0.5, 0.1, 0.1] * 2})
    ph = tables.phase_frame(tasks, after_tasks=2).set_index(["scheduler", "phase"])
    assert ph.loc[("darts", "before"), "dapi"] == pytest.approx(15.0)
    assert ph.loc[("darts", "after"), "dapi"] == pytest.approx(7.0)
    assert ph.loc[("fcfs", "after"), "waiting_s"] == pytest.approx(7.0)
