"""PNG plots of a benchmark (matplotlib, Agg): Tables II–IV as grouped bars, waiting per group, fairness, estimates."""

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


#: Short axis labels of Tables II–IV (the titles say the rest).
_YLABELS = {"II": "Σ completion time (s)", "III": "Σ waiting time (s)", "IV": "DAPI = Σ waiting × p (s)"}


def _whiskers(ivs) -> tuple[np.ndarray, np.ndarray, bool]:
    """Lower and upper whisker lengths of 95 % intervals, the lower ones clipped at 0 (no time is negative)."""
    half = np.array([0.0 if np.isnan(iv.low) else iv.half_width for iv in ivs])
    means = np.array([0.0 if np.isnan(iv.mean) else iv.mean for iv in ivs])
    low = np.minimum(half, np.maximum(means, 0.0))
    return low, half, bool(np.any(low < half - 1e-9))


def _seeds_note(n: pd.Series) -> str:
    from mrsched.bench.grid import seeds_text

    return seeds_text(int(n.min()), int(n.max())) if len(n) else "no runs"


def plot_tables(summary: pd.DataFrame, out: Path, *, with_paper: bool = True) -> Path:
    """tables.png: one panel per table, bars per planner grouped by scheduler, 95 % CI whiskers, paper as dots.

    Axes start at 0; whiskers that would go below 0 are clipped there, and the figure says so.
    """
    schedulers = _order(summary["scheduler"])
    planners = list(dict.fromkeys(summary["planner"]))
    fig, axes = plt.subplots(1, len(TABLES), figsize=(5.2 * len(TABLES), 4.6), constrained_layout=True)
    width = 0.8 / max(1, len(planners))
    x = np.arange(len(schedulers))
    clipped = False
    for ax, (num, col, title, key) in zip(axes, TABLES, strict=True):
        for k, p in enumerate(planners):
            ivs = [t_interval(summary.loc[(summary.scheduler == s) & (summary.planner == p), col]) for s in schedulers]
            means = np.array([iv.mean for iv in ivs])
            low, high, cut = _whiskers(ivs)
            clipped |= cut
            pos = x - 0.4 + width * (k + 0.5)
            ax.bar(pos, means, width, yerr=[low, high], capsize=3, label=p)
            if with_paper:
                pv = [paper_value(key, s, p) for s in schedulers]
                ax.plot(pos, [np.nan if v is None else v for v in pv], "D", color="crimson", markersize=5,
                        label="paper (one run)" if k == 0 else None, zorder=3)
        ax.set_xticks(x, [PAPER_ROWS.get(s, s) for s in schedulers], rotation=20, ha="right")
        ax.set_title(f"Table {num}: {title.split(' (s)')[0]}", fontsize=9, wrap=True)
        ax.set_ylabel(_YLABELS.get(num, col), fontsize=9)
        ax.set_ylim(bottom=0.0)
    axes[0].legend(fontsize=8)
    n = summary.groupby(["planner", "scheduler"])["seed"].nunique()
    note = f"bars: mean over {_seeds_note(n)} of the sum over a run's tasks; whiskers: 95 % t-interval"
    fig.suptitle(note + ("; whiskers clipped at 0" if clipped else ""), fontsize=9)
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
    clipped = False
    for ax, p in zip(axes[0], planners, strict=True):
        sub = tasks[tasks.planner == p]
        # Mean over the tasks of a run, then mean ± CI over seeds.
        per_seed = sub.groupby(["scheduler", "group", "seed"])["waiting_s"].mean()
        for k, s in enumerate(schedulers):
            ivs = [t_interval(_values(per_seed, s, g)) for g in groups]
            means = [iv.mean for iv in ivs]
            low, high, cut = _whiskers(ivs)
            clipped |= cut
            ax.bar(np.arange(len(groups)) - 0.4 + width * (k + 0.5), means, width, yerr=[low, high], capsize=2,
                   label=PAPER_ROWS.get(s, s))
        ax.set_xticks(np.arange(len(groups)), [f"Ψ{g} (P{g})" for g in groups])
        ax.set_ylabel("mean waiting per task (s)")
        ax.set_ylim(bottom=0.0)
        ax.set_title(f"Mean waiting per task by robot group · {p}", fontsize=10)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=min(len(labels), 5), fontsize=8)
    n = tasks.groupby(["planner", "scheduler"])["seed"].nunique()
    fig.suptitle(f"bars: mean over {_seeds_note(n)}\nwhiskers: 95 % t-interval"
                 + (", clipped at 0" if clipped else ""), fontsize=9)
    path = out / "waiting_by_group.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_estimates(estimates: pd.DataFrame, truth: pd.DataFrame, out: Path) -> Path | None:
    """estimates.png: each DARTS-family scheduler's posterior mean per group over tasks (mean over seeds) vs truth.

    The posterior means are separate per-group estimates, not a distribution: they need not sum to 1, and the
    plot shows them as they are (not normalised) and says what they sum to.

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
        last = mean.groupby(level=0).last()
        ax.set_title(f"Posterior mean per group · {s} · {planner} (dashed: true p)\n"
                     f"not normalised: they sum to {float(last.sum()):.2f} at the last task", fontsize=9)
        ax.set_xlabel("task")
    axes[0][0].set_ylabel("posterior mean α/(α+β) per group")
    axes[0][0].legend(fontsize=8)
    path = out / "estimates.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_fairness(summary: pd.DataFrame, out: Path) -> Path:
    """fairness.png: each group's p95 waiting (bars) and max waiting (dots), mean over seeds, per scheduler, one
    panel per planner; the legend gives each scheduler's Jain index over the groups' mean waiting."""
    from mrsched.bench import fairness

    planners = list(dict.fromkeys(summary["planner"]))
    schedulers = _order(summary["scheduler"])
    groups = fairness.groups_in(summary)
    fr = fairness.fairness_frame(summary)
    fig, axes = plt.subplots(1, len(planners), figsize=(5.5 * len(planners), 4.2), squeeze=False,
                             constrained_layout=True)
    width = 0.8 / max(1, len(schedulers))
    for ax, p in zip(axes[0], planners, strict=True):
        sub = fr[fr["planner"] == p]
        for k, s in enumerate(schedulers):
            rs = sub[sub["scheduler"] == s].set_index("group").reindex(groups)
            x = np.arange(len(groups)) - 0.4 + width * (k + 0.5)
            jain = float(rs["jain"].iloc[0]) if len(rs) else float("nan")
            bars = ax.bar(x, rs["p95"].to_numpy(), width, label=f"{PAPER_ROWS.get(s, s)} (Jain {jain:.2f})")
            ax.plot(x, rs["max"].to_numpy(), "o", ms=3, color=bars.patches[0].get_facecolor() if bars.patches
                    else None, markeredgecolor="black", markeredgewidth=0.4)
        ax.set_xticks(np.arange(len(groups)), [f"Ψ{g} (P{g})" for g in groups])
        ax.set_ylabel("waiting per task (s)")
        ax.set_ylim(bottom=0.0)
        ax.set_title(f"95th percentile (bars) and maximum (dots) waiting by group · {p}", fontsize=9)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=min(len(labels), 4), fontsize=8)
    n = summary.groupby(["planner", "scheduler"])["seed"].nunique()
    fig.suptitle(f"per run statistics, mean over {_seeds_note(n)}; Jain: index over the groups' mean waiting "
                 "(1 = equal)", fontsize=9)
    path = out / "fairness.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
