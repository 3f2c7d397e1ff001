"""benchmarks/paper_tables.py's table computations on tiny fake result sets (no simulation): relative error,
rank order, Kendall τ, the DAPI / Σ waiting ratio, the fit summary and the paired planner gap."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import pandas as pd
import pytest

from mrsched.bench.paper_facts import PAPER_TABLES, paper_ratio

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "paper_tables.py"


@pytest.fixture(scope="module")
def pt():
    spec = importlib.util.spec_from_file_location("paper_tables_bench", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    yield mod
    sys.modules.pop(spec.name, None)


NAMES = {"fcfs": "fcfs", "rm": "rate-monotonic", "mi": "min-interference", "darts": "darts"}
KEYS = {"completion_s": "table_II_completion", "waiting_s": "table_III_waiting", "dapi": "table_IV_dapi"}


def fake_summary(value, seeds=(0, 1), spread=10.0) -> pd.DataFrame:
    """One row per planner × scheduler × seed; each metric is ``value(metric, scheduler, planner)`` ± spread
    (seed 0 below, seed 1 above), so the mean over the two seeds is exactly ``value``."""
    rows = []
    for p in ("astar", "cbs", "ecbs"):
        for s in ("fcfs", "rm", "mi", "darts"):
            for k, seed in enumerate(seeds):
                sign = -1 if k % 2 == 0 else 1
                rows.append({"planner": p, "scheduler": s, "seed": seed,
                             **{m: value(m, s, p) + sign * spread for m in KEYS}})
    return pd.DataFrame(rows)


def paper(m, s, p):
    return PAPER_TABLES[KEYS[m]][NAMES[s]][p]


def test_relative_error_and_intervals(pt):
    cells = pt.cell_frame(fake_summary(lambda m, s, p: 1.1 * paper(m, s, p)))
    assert len(cells) == 36
    assert cells["rel_err"].to_numpy() == pytest.approx([0.1] * 36)
    assert (cells["n"] == 2).all()
    c = cells[(cells["table"] == "IV") & (cells["planner"] == "cbs") & (cells["scheduler"] == "darts")].iloc[0]
    assert c["paper"] == 4869.14 and c["mean"] == pytest.approx(1.1 * 4869.14)
    assert c["ci_low"] < c["mean"] < c["ci_high"]
    fit = pt.fit_of(cells)
    assert fit.mare == pytest.approx(0.1) and fit.max_abs_err == pytest.approx(0.1)


def test_same_order_gives_tau_one_and_reversed_minus_one(pt):
    same = pt.rank_frame(pt.cell_frame(fake_summary(lambda m, s, p: 0.5 * paper(m, s, p))))
    assert len(same) == 9
    assert same["kendall_tau"].tolist() == pytest.approx([1.0] * 9)
    assert (same["paper_order"] == same["our_order"]).all() and same["same_best"].all()
    assert same.set_index(["table", "planner"]).loc[("IV", "astar"), "paper_order"] == "mi < darts < fcfs < rm"
    assert pt.fit_of(pt.cell_frame(fake_summary(lambda m, s, p: 0.5 * paper(m, s, p)))).same_order == 9

    rev = pt.rank_frame(pt.cell_frame(fake_summary(lambda m, s, p: 1e6 - paper(m, s, p))))
    assert rev["kendall_tau"].tolist() == pytest.approx([-1.0] * 9)
    assert not rev["same_best"].any()


def test_one_swapped_pair_gives_tau_two_thirds(pt):
    # DARTS lowest on every metric and planner, the others in the paper's order: on Table IV with astar the
    # paper has mi < darts < fcfs < rm, ours darts < mi < fcfs < rm — one discordant pair of six
    def value(m, s, p):
        return 1.0 if s == "darts" else 10.0 + paper(m, s, p)

    ranks = pt.rank_frame(pt.cell_frame(fake_summary(value, spread=0.0))).set_index(["table", "planner"])
    r = ranks.loc[("IV", "astar")]
    assert r["our_order"] == "darts < mi < fcfs < rm"
    assert r["kendall_tau"] == pytest.approx(2 / 3)
    assert not r["same_best"]
    # Table IV with ecbs: paper mi < fcfs < rm < darts; darts moved from last to first: 3 discordant pairs
    assert ranks.loc[("IV", "ecbs"), "kendall_tau"] == pytest.approx(0.0)


def test_ratio_dapi_over_waiting(pt):
    summary = fake_summary(lambda m, s, p: {"waiting_s": 1000.0, "dapi": 300.0, "completion_s": 5.0}[m], spread=0)
    summary.loc[summary["scheduler"] == "darts", "dapi"] = 250.0
    ratios = pt.ratio_frame(summary).set_index(["planner", "scheduler"])
    assert ratios.loc[("astar", "fcfs"), "mean"] == pytest.approx(0.3)
    assert ratios.loc[("ecbs", "darts"), "mean"] == pytest.approx(0.25)
    assert ratios.loc[("cbs", "mi"), "paper"] == pytest.approx(4318.52 / 14008.22)
    assert paper_ratio("darts", "astar") == pytest.approx(4657.79 / 14884.81)


def test_gap_is_paired_by_seed(pt):
    rows = []
    for seed in range(5):
        base = 40000.0 + 1000.0 * seed  # big differences between seeds, a constant +100 / −50 within one
        rows += [{"planner": "astar", "scheduler": "fcfs", "seed": seed, "completion_s": base},
                 {"planner": "cbs", "scheduler": "fcfs", "seed": seed, "completion_s": base + 100.0 + (seed % 2)},
                 {"planner": "ecbs", "scheduler": "fcfs", "seed": seed, "completion_s": base - 50.0 - (seed % 2)},
                 {"planner": "cbs", "scheduler": "rm", "seed": seed, "completion_s": 0.0}]  # other scheduler: ignored
    gap = pt.gap_frame([("fake", pd.DataFrame(rows))]).iloc[0]
    assert gap["cbs_minus_astar"] == pytest.approx(100.4)
    assert gap["ecbs_minus_astar"] == pytest.approx(-50.4)
    assert gap["cbs_ci_low"] > 99 and gap["cbs_ci_high"] < 102  # paired: the seeds' spread does not enter
    assert gap["cbs_p"] < 1e-6 and gap["cbs_n"] == 5
    assert gap["astar"] == pytest.approx(42000.0)


def test_missing_cells_are_nan_not_zero(pt):
    summary = fake_summary(lambda m, s, p: paper(m, s, p))
    cells = pt.cell_frame(summary[summary["planner"] != "ecbs"])
    ecbs = cells[cells["planner"] == "ecbs"]
    assert (ecbs["n"] == 0).all() and ecbs["rel_err"].isna().all()
    assert not math.isnan(pt.fit_of(cells).mare)  # the mean is over the cells that were run
    assert len(pt.rank_frame(cells)) == 6


def test_sweep_ranks_recorded_points_by_fit(pt, tmp_path, capsys):
    near = fake_summary(lambda m, s, p: 1.05 * paper(m, s, p)).assign(x=1)
    far = fake_summary(lambda m, s, p: 1.5 * paper(m, s, p)).assign(x=2)
    path = tmp_path / "summary.csv"
    pd.concat([far, near]).to_csv(path, index=False)
    assert pt.main(["--out", str(tmp_path), "sweep", str(path), "--axis", "x"]) == 0
    got = pd.read_csv(tmp_path / "fit" / "sweep-x.csv")
    assert got["x"].tolist() == [1, 2]
    assert got["mare"].tolist() == pytest.approx([0.05, 0.5])
    capsys.readouterr()
    assert pt.main(["--out", str(tmp_path), "sweep", str(path), "--axis", "nope"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nope" in err[0]


def test_every_fit_axis_value_is_a_kinematic_point_the_scenario_takes(pt, tmp_path, capsys):
    """Each value of the fit search (cell size and radius included: a cell stays at least two radii) is accepted
    on top of the kinematic model, and ``--axes`` names only known axes (one line, exit 2)."""
    names = [n for n, _ in pt.AXES]
    assert {"cell_m", "radius_m", "v_max", "arrival rate"} <= set(names)
    for _name, values in pt.AXES:
        for _v, ov in values:
            assert pt.accepted({"execution.model": "kinematic", **ov}) is None, ov
    assert pt.main(["--out", str(tmp_path), "--workers", "0", "fit", "--axes", "v_max,warp"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("paper_tables: --axes: unknown axis 'warp'") and len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []
