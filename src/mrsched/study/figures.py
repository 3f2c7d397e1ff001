"""The study's figures (PNG, matplotlib Agg): Figs 7–9 as in the paper, the trade-off, learning, questionnaires."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

CASE_NAMES = {1: "case 1 (independent)", 2: "case 2 (agent assistance)", 3: "case 3 (no robots)"}
COLOURS = {1: "#1f77b4", 2: "#ff7f0e", 3: "#2ca02c"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def bars(tot: pd.DataFrame, measure: str, ylabel: str, cases: tuple[int, ...], title: str, path: Path) -> None:
    """Bars per participant and case (the paper's Figs 7–9)."""
    plt = _plt()
    labels = list(dict.fromkeys(tot.sort_values("participant_id")["participant"]))
    x = np.arange(len(labels))
    width = 0.8 / len(cases)
    fig, ax = plt.subplots(figsize=(max(6.0, 0.8 * len(labels) + 2), 4.0))
    for i, c in enumerate(cases):
        sub = tot[tot["case"] == c].set_index("participant")
        vals = [float(sub.loc[lab, measure]) if lab in sub.index else np.nan for lab in labels]
        ax.bar(x + (i - (len(cases) - 1) / 2) * width, vals, width, label=CASE_NAMES[c], color=COLOURS[c])
    ax.set_xticks(x, labels, rotation=30, ha="right")
    ax.set_ylabel(ylabel)
    ax.set_ylim(bottom=0)
    ax.set_title(title)
    ax.margins(y=0.2)
    ax.legend(fontsize="small", ncol=len(cases), loc="upper center")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def times(tot: pd.DataFrame, path: Path) -> None:
    """Fig. 8 in two panels: the participant's own time and the time until both robots arrived."""
    plt = _plt()
    labels = list(dict.fromkeys(tot.sort_values("participant_id")["participant"]))
    x = np.arange(len(labels))
    fig, axes = plt.subplots(2, 1, figsize=(max(7.0, 0.7 * len(labels) + 2), 7.0), sharey=True, sharex=True)
    for ax, measure, title in ((axes[0], "own_time", "own time (decision + own robot)"),
                               (axes[1], "both_time", "time until both robots arrived")):
        for i, c in enumerate((1, 2, 3)):
            sub = tot[tot["case"] == c].set_index("participant")
            vals = [float(sub.loc[lab, measure]) if lab in sub.index else np.nan for lab in labels]
            ax.bar(x + (i - 1) * 0.27, vals, 0.27, label=CASE_NAMES[c], color=COLOURS[c])
        ax.set_xticks(x, labels, rotation=30, ha="right")
        ax.set_title(title)
        ax.set_ylim(bottom=0)
    for ax in axes:
        ax.set_ylabel("total over the case (s)")
    axes[0].legend(fontsize="small", ncol=3)
    fig.suptitle("Fig. 8: total time per participant")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def tradeoff(tr: pd.DataFrame, path: Path) -> None:
    """Left: mean reward per trial against mean distance per trial, one point per participant and case, a
    participant's cases joined by a line. Right: reward per cell travelled, bars per participant (Figs 7–9)."""
    plt = _plt()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12.0, 4.5), gridspec_kw={"width_ratios": [1, 1.2]})
    for _, g in tr[tr["case_no"].isin([1, 2])].groupby("participant_id"):
        g = g.sort_values("case_no")
        ax.plot(g["mean_distance"], g["mean_reward"], color="#999", lw=0.8, zorder=1)
    labels = list(dict.fromkeys(tr.sort_values("participant_id")["participant"]))
    x = np.arange(len(labels))
    for i, c in enumerate((1, 2)):
        sub = tr[tr["case_no"] == c]
        ax.scatter(sub["mean_distance"], sub["mean_reward"], label=CASE_NAMES[c], color=COLOURS[c], zorder=2)
        for r in sub.itertuples():
            ax.annotate(r.participant, (r.mean_distance, r.mean_reward), fontsize=6, xytext=(3, 3),
                        textcoords="offset points")
        per = sub.set_index("participant")
        vals = [float(per.loc[lab, "mean_reward"] / per.loc[lab, "mean_distance"])
                if lab in per.index and per.loc[lab, "mean_distance"] > 0 else np.nan for lab in labels]
        bx.bar(x + (i - 0.5) * 0.4, vals, 0.4, label=CASE_NAMES[c], color=COLOURS[c])
    ax.set_xlabel("mean distance per trial (cells)")
    ax.set_ylabel("mean reward per trial")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.set_title("reward vs distance (lines join a participant's cases)")
    ax.legend(fontsize="small")
    bx.set_xticks(x, labels, rotation=30, ha="right")
    bx.set_ylabel("reward per cell travelled")
    bx.set_ylim(bottom=0)
    bx.set_title("reward per cell travelled, per participant")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def learning(cum: pd.DataFrame, path: Path) -> None:
    """Cumulative reward and regret per trial, mean ± sd over participants, per case."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10.0, 4.0))
    for c in (1, 2, 3):
        sub = cum[cum["case_no"] == c]
        if sub.empty:
            continue
        for ax, col in ((axes[0], "cum_reward"), (axes[1], "regret")):
            if col not in sub:
                continue
            g = sub.groupby("trial")[col]
            m, s = g.mean(), g.std().fillna(0)
            ax.plot(m.index, m.to_numpy(), label=CASE_NAMES[c], color=COLOURS[c])
            ax.fill_between(m.index, (m - s).clip(lower=0).to_numpy(), (m + s).to_numpy(), alpha=0.15,
                            color=COLOURS[c])
    axes[0].set_title("cumulative reward (mean ± sd)")
    axes[1].set_title("regret per trial (best mean − chosen mean)")
    for ax in axes:
        ax.set_xlabel("trial")
        ax.set_ylim(bottom=0)
    axes[0].legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def questionnaires(scores: pd.DataFrame, path: Path) -> None:
    """Raw TLX per case (box + points), trust after case 2 and SUS at the end (points)."""
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(11.0, 4.0), gridspec_kw={"width_ratios": [3, 1, 1]})
    tlx = scores[scores["score"] == "raw_tlx"]
    data = [tlx.loc[tlx["case"] == c, "value"].to_numpy() for c in (1, 2, 3)]
    axes[0].boxplot(data, showfliers=False)
    axes[0].set_xticks([1, 2, 3], [CASE_NAMES[c] for c in (1, 2, 3)], fontsize=8)
    for i, d in enumerate(data, start=1):
        axes[0].scatter(np.full(len(d), i) + np.linspace(-0.1, 0.1, max(len(d), 1))[:len(d)], d, s=12,
                        color=COLOURS[i], zorder=3)
    axes[0].set_ylim(0, 100)
    axes[0].set_title("NASA-TLX (raw), 0–100, higher = more load")
    for ax, name, lim, title in ((axes[1], "trust", (1, 7), "trust (1–7), case 2"),
                                 (axes[2], "sus", (0, 100), "SUS (0–100)")):
        v = scores.loc[scores["score"] == name, "value"].to_numpy()
        ax.scatter(np.zeros(len(v)) + np.linspace(-0.1, 0.1, max(len(v), 1))[:len(v)], v, s=12, color="#555")
        if len(v):
            ax.hlines(v.mean(), -0.3, 0.3, color="k")
        ax.set_xlim(-0.5, 0.5)
        ax.set_xticks([])
        ax.set_ylim(*lim)
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
