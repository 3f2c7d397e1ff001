"""PNG plots of a benchmark (matplotlib, Agg): Tables II–IV as grouped bars, waiting per group, bandit estimates."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from mrsched.bench.stats import t_interval  # noqa: E402
from mrsched.bench.tables import PAPER_ROWS, TABLES, paper_value  # noqa: E402


def _order(names: Sequence[str]) -> list[str]:
    names = list(dict.fromkeys(names))
    return [s for s in PAPER_ROWS if s in names] + [s for s in names if s not in PAPER_ROWS]


def plot_tables(summary: pd.DataFrame, out: Path, *, with_paper: bool = True) -> Path:
    """tables.png: one panel per table, bars per planner grouped by scheduler, 95 % CI whiskers, paper as dots."""
    schedulers = _order(summary["scheduler"])
    planners = list(dict.fromkeys(summary["planner"]))
    fig, axes = plt.subplots(1, len(TABLES), figsize=(5.2 * len(TABLES), 4.2), constrained_layout=True)
    width = 0.8 / max(1, len(planners))
    x = np.arange(len(schedulers))
    for ax, (num, col, title, key) in zip(axes, TABLES, strict=True):
        for k, p in enumerate(planners):
            ivs = [t_interval(summary.loc[(summary.scheduler == s) & (summary.planner == p), col]) for s in schedulers]
            means = np.array([iv.mean for iv in ivs])
            err = np.array([0.0 if np.isnan(iv.low) else iv.half_width for iv in ivs])
            pos = x - 0.4 + width * (k + 0.5)
            ax.bar(pos, means, width, yerr=err, capsize=3, label=p)
            if with_paper:
                pv = [paper_value(key, s, p) for s in schedulers]
                ax.plot(pos, [np.nan if v is None else v for v in pv], "D", color="crimson", markersize=5,
                        label="paper (one run)" if k == 0 else None, zorder=3)
        ax.set_xticks(x, [PAPER_ROWS.get(s, s) for s in schedulers], rotation=20, ha="right")
        ax.set_title(f"Table {num}", fontsize=10)
        ax.set_ylabel(title, fontsize=8)
        lo = np.nanmin(summary[col]) if len(summary) else 0
        ax.set_ylim(bottom=max(0.0, 0.8 * lo))
    axes[0].legend(fontsize=8)
    path = out / "tables.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _values(per_seed: pd.Series, scheduler: str, group: int) -> np.ndarray:
    try:
        return per_seed.loc[(scheduler, group)].to_numpy(dtype=float)
    except KeyError:
        return np.array([])


def plot_waiting_by_group(tasks: pd.DataFrame, out: Path) -> Path:
    """waiting_by_group.png: mean waiting per task for each robot group, per scheduler, one panel per planner."""
    planners = list(dict.fromkeys(tasks["planner"]))
    schedulers = _order(tasks["scheduler"])
    groups = sorted(tasks["group"].unique())
    fig, axes = plt.subplots(1, len(planners), figsize=(5.5 * len(planners), 4), squeeze=False,
                             constrained_layout=True)
    width = 0.8 / max(1, len(schedulers))
    for ax, p in zip(axes[0], planners, strict=True):
        sub = tasks[tasks.planner == p]
        # Mean over the tasks of a run, then mean ± CI over seeds.
        per_seed = sub.groupby(["scheduler", "group", "seed"])["waiting_s"].mean()
        for k, s in enumerate(schedulers):
            ivs = [t_interval(_values(per_seed, s, g)) for g in groups]
            means = [iv.mean for iv in ivs]
            err = [0.0 if np.isnan(iv.low) else iv.half_width for iv in ivs]
            ax.bar(np.arange(len(groups)) - 0.4 + width * (k + 0.5), means, width, yerr=err, capsize=2,
                   label=PAPER_ROWS.get(s, s))
        ax.set_xticks(np.arange(len(groups)), [f"Ψ{g} (P{g})" for g in groups])
        ax.set_ylabel("mean waiting per task (s)")
        ax.set_title(f"waiting by robot group · {p}", fontsize=10)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=min(len(labels), 5), fontsize=8)
    path = out / "waiting_by_group.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_estimates(estimates: pd.DataFrame, truth: pd.DataFrame, out: Path) -> Path | None:
    """estimates.png: each DARTS-family scheduler's demand estimate per group over tasks (mean over seeds) vs truth.

    ``truth`` has columns task, group, p (the generator's probability for that task index).
    """
    if estimates.empty:
        return None
    planner = next(iter(dict.fromkeys(estimates["planner"])))
    est = estimates[estimates.planner == planner]
    schedulers = _order(est["scheduler"])
    ncols = min(3, len(schedulers))
    nrows = -(-len(schedulers) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(5 * ncols, 3.6 * nrows), squeeze=False, sharey=True,
                             constrained_layout=True)
    for ax in axes.flat[len(schedulers):]:
        ax.set_visible(False)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, s in zip(axes.flat, schedulers, strict=False):
        mean = est[est.scheduler == s].groupby(["group", "task"])["estimate"].mean()
        for g in sorted(mean.index.get_level_values(0).unique()):
            c = colors[(g - 1) % len(colors)]
            m = mean.loc[g]
            ax.plot(m.index, m.to_numpy(), color=c, label=f"Ψ{g}")
            tr = truth[truth.group == g].sort_values("task")
            ax.plot(tr["task"], tr["p"], color=c, linestyle="--", linewidth=1)
        ax.set_title(f"{s} · {planner} (dashed: true p)", fontsize=9)
        ax.set_xlabel("task")
    axes[0][0].set_ylabel("estimated pickup probability")
    axes[0][0].legend(fontsize=8)
    path = out / "estimates.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
