"""Issue 23's statistics: Holm over the bench's family, TOST, fairness per group and Jain, single-run rankings."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from mrsched.bench import fairness, ranks, tables
from mrsched.bench.stats import holm, jain, tost


def _holm_by_hand(p):
    order = sorted(range(len(p)), key=lambda i: p[i])
    out, running = [0.0] * len(p), 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (len(p) - rank) * p[i]))
        out[i] = running
    return out


def test_holm_matches_the_step_down_definition_and_skips_nan():
    p = [0.0034, 0.0035, 0.036, 0.2, 1e-9, 0.04]
    assert holm(p) == pytest.approx(_holm_by_hand(p))
    got = holm([0.01, math.nan, 0.02])
    assert got[0] == pytest.approx(0.02) and math.isnan(got[1]) and got[2] == pytest.approx(0.02)


def test_tost_is_equivalent_exactly_when_the_90_ci_is_inside_the_margin():
    rng = np.random.default_rng(1)
    d = rng.normal(3.0, 10.0, 30)
    ci90 = stats.t.interval(0.90, len(d) - 1, loc=d.mean(), scale=stats.sem(d))
    inside = max(abs(ci90[0]), abs(ci90[1]))
    assert tost(d, inside * 1.01).equivalent
    assert not tost(d, inside * 0.99).equivalent
    e = tost(d, 20.0)
    assert (e.low90, e.high90) == pytest.approx(ci90)
    assert math.isnan(tost([1.0], 5.0).p) and not tost([1.0], 5.0).equivalent


def test_jain_index():
    assert jain([5, 5, 5, 5]) == pytest.approx(1.0)
    assert jain([9, 0, 0]) == pytest.approx(1 / 3)
    assert jain([1, 3]) == pytest.approx(16 / 20)
    assert math.isnan(jain([0, 0]))


def test_fairness_columns_from_task_rows():
    rows = [{"group": 1, "waiting_s": float(w)} for w in range(1, 101)] + [
        {"group": 2, "waiting_s": 10.0}, {"group": 2, "waiting_s": 30.0}, {"group": 2, "waiting_s": None}]
    cols = fairness.run_columns(rows)
    assert cols["wait_mean_psi1"] == pytest.approx(50.5)
    assert cols["wait_p95_psi1"] == pytest.approx(np.percentile(np.arange(1, 101), 95))
    assert cols["wait_max_psi1"] == 100.0
    assert (cols["wait_mean_psi2"], cols["wait_max_psi2"]) == (20.0, 30.0)
    assert cols["jain_waiting"] == pytest.approx(jain([50.5, 20.0]), abs=1e-4)


def _summary(schedulers=("fcfs", "rm", "mi", "darts"), seeds=range(8), planners=("astar",)):
    rng = np.random.default_rng(0)
    rows = []
    for p in planners:
        for seed in seeds:
            base = rng.normal(15000, 500)
            for k, s in enumerate(schedulers):
                w = base + 50 * k + rng.normal(0, 100)
                rows.append({"planner": p, "scheduler": s, "seed": seed, "completion_s": w + 22000,
                             "waiting_s": w, "dapi": 0.3 * w - 200 * k,
                             **fairness.run_columns([{"group": g, "waiting_s": w / 100 * g} for g in (1, 2)])})
    return pd.DataFrame(rows)


def test_comparisons_carry_holm_over_the_whole_family_and_tost_when_asked():
    df = _summary(planners=("astar", "cbs"))
    comps = tables.build_comparisons(df, margin_pct=5.0, pairs=(("mi", "fcfs"),))
    assert len(comps) == 2 * 3 * 4  # planners × metrics × (3 others + 1 pair)
    assert [c.p_holm for c in comps] == pytest.approx(holm([c.result.p_t for c in comps]))
    assert all(c.p_holm >= c.result.p_t for c in comps)
    assert all(c.equivalence is not None and c.equivalence.margin > 0 for c in comps)
    frame = tables.comparisons_frame(df, margin_pct=5.0)
    assert {"p_holm", "tost_p", "equivalent", "ci90_low"} <= set(frame.columns)
    assert "p_holm" in tables.comparisons_frame(df) and "tost_p" not in tables.comparisons_frame(df)
    md = tables.markdown(df, margin_pct=5.0, pairs=(("mi", "fcfs"),))
    assert "p (Holm)" in md and "all 24 paired t-tests of this benchmark" in md and "TOST p (± 5 %)" in md
    assert "Min-Interference − FCFS" in md


def test_tables_show_fairness_per_group_and_jain():
    md = tables.markdown(_summary(), with_paper=False)
    assert "## Fairness: waiting per robot group" in md and "| Jain |" in md and "| Ψ1 | Ψ2 |" in md


def test_rankings_count_every_seed_and_find_the_papers_order():
    df = _summary()  # dapi falls with the scheduler's index: darts < mi < rm < fcfs in every seed
    s = ranks.rank_summary(df)
    row = s[(s["metric"] == "dapi")].iloc[0]
    assert row["commonest"] == "darts < mi < rm < fcfs" and row["commonest_seeds"] == 8 and row["distinct"] == 1
    assert row["paper_ranking"] == "mi < darts < fcfs < rm" and row["paper_ranking_seeds"] == 0
    assert row["darts_first_seeds"] == 8
    # make seed 0 show the paper's astar DAPI order exactly
    vals = {"mi": 1.0, "darts": 2.0, "fcfs": 3.0, "rm": 4.0}
    for sched, v in vals.items():
        df.loc[(df.seed == 0) & (df.scheduler == sched), "dapi"] = v
    counts = ranks.rank_counts(df)
    hit = counts[(counts.metric == "dapi") & counts.is_paper]
    assert len(hit) == 1 and int(hit.iloc[0]["seeds"]) == 1
    assert ranks.paper_ranking("table_IV_dapi", "ecbs") == ("mi", "fcfs", "rm", "darts")  # DARTS above RM


def test_bad_equivalence_options_are_one_line_and_exit_2(tmp_path, capsys):
    from mrsched.cli import main

    assert main(["bench", "--planners", "astar", "--seeds", "0", "--tasks", "2", "--equivalence-margin", "0",
                 "--out", str(tmp_path / "a")]) == 2
    assert main(["bench", "--planners", "astar", "--schedulers", "fcfs", "--seeds", "0", "--tasks", "2",
                 "--pair", "fcfs,cmu", "--out", str(tmp_path / "b")]) == 2
    assert main(["bench", "--planners", "astar", "--seeds", "0", "--tasks", "2", "--pair", "fcfs",
                 "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert "--equivalence-margin" in err and "--pair" in err and "Traceback" not in err
    assert not any((tmp_path / n).exists() for n in "abc")


def test_holm_is_monotone_in_raw_p_and_never_below_it():
    rng = np.random.default_rng(7)
    p = list(rng.uniform(0.0, 0.2, 25)) + [1e-8, 0.05, 0.05, 0.9]
    q = holm(p)
    assert all(qi >= pi - 1e-15 and qi <= 1.0 for pi, qi in zip(p, q, strict=True))
    order = np.argsort(p, kind="stable")
    assert all(q[a] <= q[b] + 1e-15 for a, b in zip(order, order[1:], strict=False))
    assert q[p.index(1e-8)] == pytest.approx(len(p) * 1e-8)  # the smallest p pays the whole family's size


def _sweep_frames():
    key = "task.arrival_rate_per_s"
    rows, tasks = [], []
    rng = np.random.default_rng(3)
    for value in (0.02, 0.03):
        for seed in range(6):
            for sched, base in (("darts", 100.0), ("fcfs", 108.0), ("mi", 101.0)):
                rows.append({"planner": "astar", "scheduler": sched, "seed": seed, key: value,
                             "dapi": base + rng.normal(0.0, 4.0), "makespan_s": 1000.0})
                tasks.append({"planner": "astar", "scheduler": sched, "seed": seed, key: value, "drop": "D1",
                              "transfer_start_s": 0.0, "transfer_end_s": 55.0})
    return pd.DataFrame(rows), pd.DataFrame(tasks), key


def test_sensitivity_points_carry_holm_over_their_sweep_and_name_the_family():
    from mrsched.bench.sensitivity import markdown, sweep_deltas

    summary, tasks, key = _sweep_frames()
    pts = sweep_deltas(summary, tasks, key)
    assert len(pts) == 4 and pts["p_holm"].tolist() == pytest.approx(holm(pts["p_ttest"].tolist()))
    assert (pts["p_holm"] >= pts["p_ttest"]).all()
    md = markdown({"λ": pts})
    assert "| p | p (Holm) |" in md and "over the 4 paired t-tests of this sweep (2 values × 2 baselines" in md
    first = pts.iloc[0]
    assert f"| {first.p_ttest:.2g} | {first.p_holm:.2g} |" in md
    old = markdown({"λ": pts.drop(columns="p_holm")})  # a points.csv from before the Holm column
    assert old == md


def test_phase_table_carries_holm_over_every_phase_and_scheduler_test():
    rng = np.random.default_rng(5)
    rows = []
    for planner in ("astar", "cbs"):
        for seed in range(8):
            for sched, shift in (("darts", 0.0), ("fcfs", 30.0), ("mi", 5.0)):
                for ph in ("before", "after"):
                    rows.append({"planner": planner, "scheduler": sched, "seed": seed, "phase": ph,
                                 "waiting_s": 0.0, "dapi": 500.0 + shift + rng.normal(0.0, 20.0)})
    phases = pd.DataFrame(rows)
    tests = tables.phase_tests(phases)
    assert len(tests) == 2 * 2 * 2  # planners × phases × schedulers other than darts
    assert tests["p_holm"].tolist() == pytest.approx(holm(tests["p_ttest"].tolist()))
    md = "\n".join(tables._phase_lines(phases, after_tasks=100))
    assert "| p | p (Holm) | after | Δ after | p | p (Holm) |" in md
    assert "over the 8 paired t-tests of this table (2 planners × 2 phases × 2 schedulers vs darts, DAPI)" in md
    t = tests[(tests.planner == "cbs") & (tests.phase == "after") & (tests.scheduler == "fcfs")].iloc[0]
    assert f"| {tables._fmt_p(t.p_ttest)} | {tables._fmt_p(t.p_holm)} |" in md


def test_recorded_sweep_and_shift_tables_show_holm():
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "docs" / "results"
    points = (root / "sensitivity" / "points.md").read_text()
    assert points.count("p (Holm)") >= 4  # the header, and each sweep's family line and column
    assert "p_holm" in pd.read_csv(root / "sensitivity" / "points.csv").columns
    shift = (root / "shift" / "tables.md").read_text()
    assert "| p | p (Holm) | after | Δ after | p | p (Holm) |" in shift
