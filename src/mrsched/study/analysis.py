"""Analysis of a study database: the paper's §IV-C tests and the measures its discussion rests on.

* Totals per participant and case (complete case sessions only; practice never counts): total reward, own
  time (Σ own robot's arrival − trial start: decision + own drive), time until both arrived (Σ last
  arrival − trial start, the trial's duration) and total distance (cells).
* Reward across cases 1–3: one-way ANOVA (the paper's test, ``scipy.stats.f_oneway``) and a repeated-
  measures ANOVA (``statsmodels`` ``AnovaRM``; the design is within-subject), with Friedman + Holm post-hoc.
* Case 1 vs case 2: paired t-tests on both times and on distance, Cohen's d_z and d_av, achieved power.
* Questionnaires: raw NASA-TLX and its subscales across cases (RM ANOVA, Friedman, Holm post-hoc); trust
  and SUS described.
* Measures: regret per trial, the fraction of case-2 trials following the agent's last station, cumulative
  reward per case, the reward-vs-distance trade-off per participant.
Statistics live in ``inference``, tables in ``data``, figures in ``figures``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pandas as pd

from mrsched.errors import InputError
from mrsched.study import figures
from mrsched.study.data import MEASURES, cumulative, demographics, follow_rate, load, load_trials, totals, tradeoff
from mrsched.study.inference import _f, describe, friedman_posthoc, one_way_anova, paired_t, rm_anova

__all__ = ["MEASURES", "analyze", "load_trials", "paired_t", "render_markdown", "totals"]

TLX_SCORES = ("raw_tlx", "tlx_mental", "tlx_physical", "tlx_temporal", "tlx_performance", "tlx_effort",
              "tlx_frustration")


def _questionnaire_stats(scores: pd.DataFrame) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name in TLX_SCORES:
        sub = scores[scores["score"] == name].rename(columns={"value": name})
        if sub.empty:
            continue
        out[name] = {
            "by_case": {str(c): describe(sub.loc[sub["case"] == c, name]) for c in (1, 2, 3)},
            "rm_anova": rm_anova(sub, name),
            "friedman": friedman_posthoc(sub, name),
        }
    for name in ("trust", "sus"):
        sub = scores[scores["score"] == name]
        if not sub.empty:
            out[name] = describe(sub["value"])
    return out


def _order_effect(tot: pd.DataFrame) -> dict[str, Any]:
    """Total reward by the session's place in the participant's order (1st, 2nd, 3rd case played), whatever
    the case: a learning carry-over shows as a position effect, which counterbalancing spreads over cases."""
    if "position" not in tot:
        return {"error": "no positions"}
    by_pos = tot.drop(columns=["case"]).rename(columns={"position": "case"})
    res = rm_anova(by_pos, "reward") | {"factor": "position in the case order"}
    res["means_by_position"] = {str(k): _f(v) for k, v in by_pos.groupby("case")["reward"].mean().items()}
    return res


def analyze(db: str | Path, out: str | Path) -> dict[str, Any]:
    """Write ``stats.json``, ``stats.md``, tables and figures to ``out``; return the stats."""
    data = load(db)
    trials = data.trials
    tot = totals(trials)
    if tot.empty:
        raise InputError("no complete session in the database: nothing to analyse", where=str(db))
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError("exists and is not a directory", where=str(out))
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"cannot create output directory: {e.strerror}", where=str(out)) from None
    fol, cum, tr = follow_rate(trials), cumulative(trials), tradeoff(trials)
    analysed = trials[trials["case_no"] > 0]
    stats: dict[str, Any] = {
        "database": Path(db).name,
        "trials_per_case": int(trials.attrs.get("trials_per_case", 15)),
        "participants": int(tot["participant_id"].nunique()),
        "practice_trials_excluded": int((trials["case_no"] == 0).sum()),
        "totals": [
            {"participant": r.participant, "participant_id": int(r.participant_id), "case": int(r.case),
             **{m: float(getattr(r, m)) for m in MEASURES}} for r in tot.itertuples()],
        "means_by_case": {
            str(c): {m: _f(tot.loc[tot["case"] == c, m].mean()) for m in MEASURES} for c in (1, 2, 3)},
        "one_way_anova_reward": one_way_anova(tot, "reward"),
        "rm_anova_reward": rm_anova(tot, "reward"),
        "friedman_reward": friedman_posthoc(tot, "reward"),
        "paired_t_own_time": paired_t(tot, "own_time"),
        "paired_t_both_time": paired_t(tot, "both_time"),
        "paired_t_distance": paired_t(tot, "distance"),
        "regret_by_case": {str(c): describe(analysed.loc[analysed["case_no"] == c, "regret"]) for c in (1, 2, 3)},
        "follow_agent": {"per_participant": fol.to_dict("records"), "overall": describe(fol["fraction"].dropna())},
        "questionnaires": _questionnaire_stats(data.scores),
        "order_effect_reward": _order_effect(tot),
        "demographics": demographics(data.participants),
    }
    tot.to_csv(out / "totals.csv", index=False)
    tr.to_csv(out / "tradeoff.csv", index=False)
    fol.to_csv(out / "follow_agent.csv", index=False)
    data.scores.to_csv(out / "scores.csv", index=False)
    (out / "stats.json").write_text(json.dumps(stats, indent=2, default=_json) + "\n")
    (out / "stats.md").write_text(render_markdown(stats, tot))
    figures.bars(tot, "reward", MEASURES["reward"], (1, 2, 3), "Fig. 7: total reward per participant",
                 out / "fig7_reward.png")
    figures.times(tot, out / "fig8_time.png")
    figures.bars(tot, "distance", MEASURES["distance"], (1, 2), "Fig. 9: robot travel distance per participant",
                 out / "fig9_distance.png")
    figures.tradeoff(tr, out / "tradeoff.png")
    figures.learning(cum, out / "learning.png")
    if not data.scores.empty:
        figures.questionnaires(data.scores, out / "questionnaires.png")
    return stats


def _json(v: Any) -> Any:
    if hasattr(v, "item"):
        return v.item()
    raise TypeError(type(v))


def _fmt(v: Any, nd: int = 3) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return f"{v:.{nd}g}" if abs(v) < 1e-3 and v != 0 else f"{v:.{nd}f}"
    return str(v)


def _ttable(stats: dict[str, Any], keys: list[str]) -> list[str]:
    lines = ["| measure | n | mean case 1 | mean case 2 | t | df | p | d_z | d_av | achieved power |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for key in keys:
        t = stats[key]
        name = MEASURES.get(t["measure"], t["measure"])
        if "error" in t:
            lines.append(f"| {name} | {t['n']} | {t['error']} | | | | | | | |")
        else:
            lines.append(f"| {name} | {t['n']} | {_fmt(t['mean_case1'], 2)} | {_fmt(t['mean_case2'], 2)} | "
                         f"{_fmt(t['t'])} | {t['df']} | {_fmt(t['p'])} | {_fmt(t['cohens_d_z'])} | "
                         f"{_fmt(t['cohens_d_av'])} | {_fmt(t['achieved_power'], 2)} |")
    return lines


def _friedman_lines(fr: dict[str, Any]) -> list[str]:
    if "error" in fr:
        return [f"- Friedman: {fr['error']}"]
    lines = [f"- Friedman: χ²({fr['df']}) = {_fmt(fr['chi2'])}, p = {_fmt(fr['p'])}, Kendall's W = "
             f"{_fmt(fr['kendalls_w'])} (n = {fr['n']}). Post-hoc, Holm-corrected:", "",
             "  | pair | mean diff | Wilcoxon p (Holm) | rank-biserial r | t p (Holm) | d_z | d_av |",
             "  |---|---|---|---|---|---|---|"]
    for p in fr["pairs"]:
        lines.append(f"  | {p['a']} vs {p['b']} | {_fmt(p['mean_diff'], 2)} | {_fmt(p['wilcoxon_p_holm'])} | "
                     f"{_fmt(p['rank_biserial_r'])} | {_fmt(p['t_p_holm'])} | {_fmt(p['cohens_d_z'])} | "
                     f"{_fmt(p['cohens_d_av'])} |")
    return lines


def _rm_line(rm: dict[str, Any]) -> str:
    if "error" in rm:
        return f"- Repeated-measures ANOVA: {rm['error']}"
    return (f"- Repeated-measures ANOVA (statsmodels `AnovaRM`, {rm['n_participants']} participants): "
            f"F({_fmt(rm['df_num'], 0)}, {_fmt(rm['df_den'], 0)}) = {_fmt(rm['F'])}, p = {_fmt(rm['p'])}, "
            f"partial η² = {_fmt(rm['partial_eta2'])}, achieved power {_fmt(rm['achieved_power'], 2)}")


def render_markdown(stats: dict[str, Any], tot: pd.DataFrame) -> str:
    lines = [
        "# User study: statistics",
        "",
        f"Database `{Path(stats['database']).name}`: {stats['participants']} participants, "
        f"{stats['trials_per_case']} trials per case; only complete case sessions are counted "
        f"({stats['practice_trials_excluded']} practice trials stored and left out).",
        "Times in seconds, summed over a case's trials. **Own time**: from the trial's start (the previous "
        "trial's end) to the arrival of the participant's own robot — decision plus own drive. **Time until "
        "both arrived**: to the last robot's arrival, what a trial lasts (case 2 waits for the agent). "
        "Distance: the tele-operated robot's path in grid cells.",
        "",
        "## Totals per participant and case",
        "",
        "| participant | case | total reward | own time (s) | time until both arrived (s) | distance |",
        "|---|---|---|---|---|---|",
    ]
    for r in tot.itertuples():
        lines.append(f"| {r.participant} | {r.case} | {r.reward:.1f} | {r.own_time:.2f} | {r.both_time:.2f} | "
                     f"{r.distance:.0f} |")
    lines += ["", "## Means by case", "",
              "| case | reward | own time (s) | time until both arrived (s) | distance | regret per trial |",
              "|---|---|---|---|---|---|"]
    for c, m in stats["means_by_case"].items():
        rg = stats["regret_by_case"][c].get("mean")
        lines.append(f"| {c} | {_fmt(m['reward'], 2)} | {_fmt(m['own_time'], 2)} | {_fmt(m['both_time'], 2)} | "
                     f"{_fmt(m['distance'], 1)} | {_fmt(rg, 2)} |")
    ow = stats["one_way_anova_reward"]
    lines += ["", "## Total reward across cases 1, 2, 3", ""]
    if "error" in ow:
        lines.append(f"- One-way ANOVA: {ow['error']}")
    else:
        lines.append(f"- One-way ANOVA (scipy `f_oneway`, the paper's test): F({ow['df_between']}, "
                     f"{ow['df_within']}) = {_fmt(ow['F'])}, p = {_fmt(ow['p'])}, η² = {_fmt(ow['eta2'])}, "
                     f"achieved power {_fmt(ow['achieved_power'], 2)}")
    lines.append(_rm_line(stats["rm_anova_reward"]))
    lines += _friedman_lines(stats["friedman_reward"])
    lines += ["", "## Case 1 vs case 2 (paired t-tests; diff = case 1 − case 2)", ""]
    lines += _ttable(stats, ["paired_t_own_time", "paired_t_both_time", "paired_t_distance"])
    lines += ["", "d_z = mean(diff) / sd(diff) = t/√n; d_av = mean(diff) / mean(sd₁, sd₂). Achieved power: "
              "statsmodels `TTestPower` at the observed d_z (post hoc).", ""]
    fo = stats["follow_agent"]["overall"]
    lines += ["## Following the agent (case 2)", "",
              f"Fraction of case-2 trials (from trial 2) in which the participant pressed the station the agent "
              f"chose in the trial before: mean {_fmt(fo.get('mean'))}, sd {_fmt(fo.get('sd'))} over "
              f"{fo.get('n', 0)} participants (chance: 0.2).", ""]
    oe = stats["order_effect_reward"]
    if "error" not in oe:
        means = ", ".join(f"{k}: {_fmt(v, 1)}" for k, v in oe["means_by_position"].items())
        lines += ["## Order (carry-over) check", "",
                  f"Total reward by the place of the case in the participant's order (means {means}). "
                  + _rm_line(oe)[2:] + ". With permuted stations per session, a position effect means general "
                  "practice with the task, not knowledge of the stations.", ""]
    q = stats["questionnaires"]
    if q:
        lines += ["## Questionnaires", ""]
        if "raw_tlx" in q:
            lines += ["| NASA-TLX | case 1 mean (sd) | case 2 mean (sd) | case 3 mean (sd) | RM ANOVA p | "
                      "partial η² | Friedman p | Kendall's W |", "|---|---|---|---|---|---|---|---|"]
            for name in TLX_SCORES:
                if name not in q:
                    continue
                s = q[name]
                cells = [f"{_fmt(s['by_case'][c].get('mean'), 1)} ({_fmt(s['by_case'][c].get('sd'), 1)})"
                         for c in ("1", "2", "3")]
                rm, fr = s["rm_anova"], s["friedman"]
                lines.append(f"| {name} | {' | '.join(cells)} | {_fmt(rm.get('p'))} | "
                             f"{_fmt(rm.get('partial_eta2'))} | {_fmt(fr.get('p'))} | {_fmt(fr.get('kendalls_w'))} |")
            lines += ["", "Raw TLX, post-hoc:", ""] + _friedman_lines(q["raw_tlx"]["friedman"]) + [""]
        for name, title in (("trust", "Trust in automation (Jian et al. 2000, 1–7), after case 2"),
                            ("sus", "SUS (0–100), at the end")):
            if name in q:
                d = q[name]
                lines.append(f"- {title}: mean {_fmt(d.get('mean'), 2)}, sd {_fmt(d.get('sd'), 2)}, "
                             f"median {_fmt(d.get('median'), 2)}, n = {d['n']}")
        lines.append("")
    demo = stats["demographics"]
    if any(sum(v.values()) for v in demo.values()):
        lines += ["## Participants", ""]
        for k, counts in demo.items():
            lines.append(f"- {k.replace('_', ' ')}: " + ", ".join(f"{o} {n}" for o, n in counts.items() if n))
        lines.append("")
    lines += ["Figures: `fig7_reward.png`, `fig8_time.png` (own time and time until both arrived), "
              "`fig9_distance.png`, `tradeoff.png` (reward vs distance per participant), `learning.png` "
              "(cumulative reward and regret per trial), `questionnaires.png`.", ""]
    return "\n".join(lines)
