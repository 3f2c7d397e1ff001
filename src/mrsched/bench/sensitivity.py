"""Sensitivity of the paper's claim: paired Δ DAPI (DARTS − each baseline) per sweep point against the busiest
drop point's utilisation ρ (docs/design.md §7).

ρ of a run is measured, not nominal: the busiest fixed-base robot's transfer time over the makespan. Nominally
ρ(D1) = λ · Σ_i p_i q_i1 · 55 s, but the fleet throttles how fast loads arrive, and a smaller bay or fewer robots
change the measured load without changing λ, so the measured one puts every sweep on one axis.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from mrsched.bench.stats import holm, paired, t_interval  # noqa: E402

RUN_KEYS = ("planner", "scheduler", "seed")


def utilisation(tasks: pd.DataFrame, summary: pd.DataFrame, key: str | None) -> pd.DataFrame:
    """Per run: the busiest drop point's transfer time / makespan (``rho``) and which drop point it is."""
    keys = [*RUN_KEYS, *([key] if key else [])]
    t = tasks.assign(busy=tasks["transfer_end_s"] - tasks["transfer_start_s"])
    busy = t.groupby([*keys, "drop"], sort=False)["busy"].sum().reset_index()
    top = busy.sort_values("busy", ascending=False).drop_duplicates(keys)
    out = top.merge(summary[[*keys, "makespan_s"]], on=keys)
    out["rho"] = out["busy"] / out["makespan_s"]
    return out[[*keys, "drop", "rho"]].rename(columns={"drop": "busiest_drop"})


def sweep_deltas(summary: pd.DataFrame, tasks: pd.DataFrame, key: str, reference: str = "darts",
                 metric: str = "dapi") -> pd.DataFrame:
    """One row per (sweep value, baseline): mean ρ, the paired Δ (reference − baseline) with its 95 % CI.

    ``p_holm``: the paired t-test's p adjusted by Holm over the family of this sweep — every (value, baseline)
    test of the one metric, so a point is significant at 5 % over the whole sweep if ``p_holm`` < 0.05.
    """
    rho = utilisation(tasks, summary, key)
    s = summary.merge(rho, on=[*RUN_KEYS, key])
    rows = []
    for value, sub in s.groupby(key, sort=False):
        wide = sub.pivot_table(index="seed", columns="scheduler", values=metric, aggfunc="first")
        if reference not in wide:
            continue
        rho_iv = t_interval(sub["rho"].to_numpy())
        for other in [c for c in wide.columns if c != reference]:
            both = wide[[reference, other]].dropna()
            r = paired(both[reference], both[other])
            ref_mean, other_mean = float(both[reference].mean()), float(both[other].mean())
            rows.append({
                "sweep": key, "value": value, "rho": rho_iv.mean, "busiest_drop": sub["busiest_drop"].mode().iat[0],
                "baseline": other, "reference_mean": ref_mean, "baseline_mean": other_mean,
                "delta": r.diff.mean, "ci_low": r.diff.low, "ci_high": r.diff.high,
                "delta_pct": 100.0 * r.diff.mean / other_mean if other_mean else float("nan"),
                "p_ttest": r.p_t, "wins": r.wins, "n": r.diff.n, "mde_80": r.mde,
            })
    out = pd.DataFrame(rows)
    if not out.empty:
        out.insert(out.columns.get_loc("p_ttest") + 1, "p_holm", holm(out["p_ttest"].tolist()))
    return out


def family_text(df: pd.DataFrame) -> str:
    """The Holm family of one sweep's table, in words."""
    return (f"the {len(df)} paired t-tests of this sweep ({df['value'].nunique()} values × "
            f"{df['baseline'].nunique()} baselines, one metric)")


def plot_deltas(points: Mapping[str, pd.DataFrame], out: Path, reference: str = "darts") -> Path:
    """delta_dapi_vs_rho.png: one panel per baseline, paired Δ DAPI with 95 % CI against ρ, one marker per sweep."""
    frames = [df.assign(label=label) for label, df in points.items() if not df.empty]
    allp = pd.concat(frames, ignore_index=True)
    baselines = list(dict.fromkeys(allp["baseline"]))
    markers = dict(zip(points, "osD^v", strict=False))
    fig, axes = plt.subplots(1, len(baselines), figsize=(4.2 * len(baselines), 3.8), sharey=True, squeeze=False)
    for ax, base in zip(axes[0], baselines, strict=True):
        for label, df in allp[allp["baseline"] == base].groupby("label", sort=False):
            df = df.sort_values("rho")
            err = [df["delta"] - df["ci_low"], df["ci_high"] - df["delta"]]
            ax.errorbar(df["rho"], df["delta"], yerr=err, marker=markers.get(label, "o"), capsize=3, lw=1.2,
                        ms=5, label=label)
        ax.axhline(0.0, color="black", lw=0.8)
        ax.set_title(f"{reference} − {base}", fontsize=10)
        ax.set_xlabel("utilisation ρ of the busiest drop point (measured)")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("paired Δ DAPI (s), 95 % CI")
    axes[0][-1].legend(fontsize=8, loc="best")
    fig.suptitle("DARTS − baseline on DAPI (negative: DARTS lower); each point: one sweep value, mean over seeds",
                 fontsize=9)
    fig.tight_layout()
    path = Path(out)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _show(value, key: str = "") -> str:
    """A sweep value for a table: a list of cells as its length (``4 cells``, ``3 robots`` for parking cells)."""
    text = str(value)
    if not text.startswith("[["):
        return text
    return f"{text.count('[') - 1} {'robots' if key.endswith('parking') else 'cells'}"


def markdown(points: Mapping[str, pd.DataFrame]) -> str:
    """The points as Markdown tables, one per sweep; p (Holm) is adjusted over that sweep's tests (named)."""
    lines = []
    for label, df in points.items():
        if "p_holm" not in df:  # points.csv written before the Holm column
            df = df.assign(p_holm=holm(df["p_ttest"].tolist()))
        lines += [f"## {label}", "",
                  f"p (Holm): the paired t-test's p adjusted by Holm–Bonferroni over {family_text(df)}; a point "
                  "holds at 5 % over the sweep if it is below 0.05.", "",
                  "| value | ρ (busiest) | baseline | DARTS | baseline | Δ [95 % CI] | Δ % | p | p (Holm) | wins "
                  "| MDE |",
                  "|---|---:|---|---:|---:|---|---:|---:|---:|---:|---:|"]
        for r in df.itertuples():
            lines.append(f"| {_show(r.value, r.sweep)} | {r.rho:.3f} | {r.baseline} | {r.reference_mean:.1f} | "
                         f"{r.baseline_mean:.1f} | {r.delta:.1f} [{r.ci_low:.1f}, {r.ci_high:.1f}] | "
                         f"{r.delta_pct:.1f} % | "
                         f"{r.p_ttest:.2g} | {r.p_holm:.2g} | {r.wins}/{r.n} | {r.mde_80:.1f} |")
        lines.append("")
    return "\n".join(lines)
