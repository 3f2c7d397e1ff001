"""Benchmark plots and tables at small n: axes from 0, whiskers clipped at 0 and said so, the seed count worded
plainly, and titles that say what is plotted."""

from __future__ import annotations

import pandas as pd
import pytest

from mrsched.bench import plots
from mrsched.bench.grid import seeds_text
from mrsched.bench.stats import t_interval
from mrsched.bench.tables import markdown


def _summary(values: dict[str, list[float]]) -> pd.DataFrame:
    rows = []
    for sched, vals in values.items():
        for seed, v in enumerate(vals):
            rows.append({"planner": "astar", "scheduler": sched, "seed": seed, "scenario": "paper",
                         "completion_s": 1000 + v, "waiting_s": v, "dapi": v / 3})
    return pd.DataFrame(rows)


@pytest.fixture
def figures(monkeypatch):
    kept = []
    monkeypatch.setattr(plots.plt, "close", kept.append)
    return kept


def test_seed_counts_are_worded_plainly():
    assert seeds_text(2, 2) == "2 seeds (few: intervals unreliable)"
    assert seeds_text(10, 10) == "10 seeds" and seeds_text(3, 5).startswith("3–5 seeds (few")
    md = markdown(_summary({"fcfs": [10, 400], "darts": [20, 380]}), None, with_paper=False)
    assert "mean over 2 seeds (few: intervals unreliable)" in md and "2–2" not in md and "**Few seeds**" in md
    md = markdown(_summary({"fcfs": list(range(10, 20)), "darts": list(range(12, 22))}), None, with_paper=False)
    assert "mean over 10 seeds of" in md and "Few seeds" not in md


def test_whiskers_are_clipped_at_zero_and_axes_start_at_zero(tmp_path, figures):
    summary = _summary({"fcfs": [10, 400], "darts": [300, 320]})  # fcfs: mean 205, half-width ≫ 205
    assert t_interval([10, 400]).low < 0
    plots.plot_tables(summary, tmp_path, with_paper=False)
    (fig,) = figures
    for ax in fig.axes:
        assert ax.get_ylim()[0] == 0.0
        assert ax.get_title().startswith("Table ")
        assert len(ax.get_ylabel()) < 30  # short enough to fit beside the axis
        for line in ax.lines:  # the whiskers' caps: none below 0
            assert min(line.get_ydata()) >= 0.0
    assert "clipped at 0" in fig.get_suptitle() and "2 seeds (few" in fig.get_suptitle()
    assert "Demand-aware performance index" in fig.axes[2].get_title()


def test_no_clipping_note_when_nothing_is_clipped(tmp_path, figures):
    plots.plot_tables(_summary({"fcfs": [300, 310, 305, 302, 308]}), tmp_path, with_paper=False)
    (fig,) = figures
    assert "clipped" not in fig.get_suptitle() and "5 seeds" in fig.get_suptitle()
