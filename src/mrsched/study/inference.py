"""The study's tests: ANOVAs, paired t-tests, Friedman with Holm-corrected post-hoc tests, effect sizes, power.

Every test takes a long table with one row per (participant, case) and returns a plain dict (JSON-ready;
NaN/inf become None). Diffs are case a − case b, so a negative d means case a is lower (the paper's sign).
Achieved power is computed at the observed effect size (a post-hoc quantity: it restates the p-value, it
does not tell how likely a real effect was to be found) — reported because reviewers ask for it.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
import pandas as pd

from mrsched.errors import InputError


def _f(x: Any) -> float | None:
    if x is None:
        return None
    x = float(x)
    return None if math.isnan(x) or math.isinf(x) else x


def _wide(tot: pd.DataFrame, measure: str, cases: tuple[int, ...]) -> pd.DataFrame:
    """Participants × cases, only participants with every case."""
    w = tot.pivot_table(index="participant_id", columns="case", values=measure, aggfunc="first")
    if not all(c in w for c in cases):
        return pd.DataFrame(columns=list(cases))
    return w[list(cases)].dropna()


# -- power -------------------------------------------------------------------------------------
def paired_power(d: float, n: int, alpha: float = 0.05) -> float | None:
    """Power of a two-sided paired t-test with ``n`` pairs at effect size d_z (statsmodels ``TTestPower``)."""
    from statsmodels.stats.power import TTestPower

    if n < 2 or d is None:
        return None
    return _f(TTestPower().power(effect_size=abs(d), nobs=n, alpha=alpha, alternative="two-sided"))


def participants_needed(d: float, alpha: float = 0.05, power: float = 0.8) -> dict[str, Any]:
    """Participants a two-sided paired t-test needs to detect d_z = ``d`` (statsmodels ``solve_power``)."""
    from statsmodels.stats.power import TTestPower

    if isinstance(d, bool) or not isinstance(d, int | float) or not (0 < abs(d) <= 10):
        raise InputError(f"must be a non-zero effect size with |d| <= 10, got {d!r}", where="--d")
    if not 0 < alpha < 1:
        raise InputError(f"must be in (0, 1), got {alpha!r}", where="--alpha")
    if not 0 < power < 1:
        raise InputError(f"must be in (0, 1), got {power!r}", where="--power")
    n = float(TTestPower().solve_power(effect_size=abs(d), alpha=alpha, power=power, alternative="two-sided"))
    need = max(2, math.ceil(n - 1e-9))
    return {"test": "paired t-test (two-sided)", "d": float(d), "alpha": alpha, "power": power,
            "n_exact": n, "participants": need, "participants_balanced": 6 * math.ceil(need / 6),
            "achieved_power": paired_power(d, need, alpha)}


def rm_anova_power(partial_eta2: float | None, df1: float, df2: float, alpha: float = 0.05) -> float | None:
    """Power of the repeated-measures F test at the observed partial η² (noncentral F, λ = f²·(df1 + df2 + 1),
    Cohen's f² = η²p / (1 − η²p); G*Power's "as in SPSS" convention)."""
    from scipy import stats

    if partial_eta2 is None or not 0 <= partial_eta2 < 1:
        return None
    f2 = partial_eta2 / (1 - partial_eta2)
    lam = f2 * (df1 + df2 + 1)
    crit = stats.f.ppf(1 - alpha, df1, df2)
    return _f(stats.ncf.sf(crit, df1, df2, lam))


# -- tests -------------------------------------------------------------------------------------
def one_way_anova(tot: pd.DataFrame, measure: str = "reward") -> dict[str, Any]:
    from scipy import stats

    groups = [tot.loc[tot["case"] == c, measure].to_numpy(float) for c in (1, 2, 3)]
    if any(len(g) < 2 for g in groups):
        return {"test": "one-way ANOVA", "measure": measure, "error": "needs >= 2 complete sessions per case"}
    res = stats.f_oneway(*groups)
    k, n = 3, sum(len(g) for g in groups)
    allv = np.concatenate(groups)
    ss_b = sum(len(g) * (g.mean() - allv.mean()) ** 2 for g in groups)
    ss_t = ((allv - allv.mean()) ** 2).sum()
    eta2 = ss_b / ss_t if ss_t > 0 else None
    return {"test": "one-way ANOVA", "measure": measure, "F": _f(res.statistic), "p": _f(res.pvalue),
            "df_between": k - 1, "df_within": n - k, "n_per_case": [len(g) for g in groups],
            "eta2": _f(eta2), "achieved_power": rm_anova_power(eta2, k - 1, n - k)}


def rm_anova(tot: pd.DataFrame, measure: str = "reward") -> dict[str, Any]:
    """Repeated-measures ANOVA over cases 1–3 (statsmodels ``AnovaRM``) with partial η² and achieved power."""
    from statsmodels.stats.anova import AnovaRM

    head = {"test": "repeated-measures ANOVA", "measure": measure}
    wide = _wide(tot, measure, (1, 2, 3))
    n = len(wide)
    if n < 2:
        return head | {"error": "needs >= 2 participants with all three cases"}
    data = wide.reset_index().melt(id_vars="participant_id", var_name="case", value_name="y")
    data["case"] = data["case"].astype(str)
    try:
        table = AnovaRM(data, "y", "participant_id", within=["case"]).fit().anova_table
    except ValueError as e:
        return head | {"error": str(e)}
    row = table.loc["case"]
    F, df1, df2 = float(row["F Value"]), float(row["Num DF"]), float(row["Den DF"])
    peta = F * df1 / (F * df1 + df2) if math.isfinite(F) else None
    return head | {"F": _f(F), "p": _f(row["Pr > F"]), "df_num": _f(df1), "df_den": _f(df2),
                   "n_participants": int(n), "partial_eta2": _f(peta),
                   "achieved_power": rm_anova_power(peta, df1, df2)}


def _paired(x: np.ndarray, y: np.ndarray) -> dict[str, Any]:
    from scipy import stats

    diff = x - y
    res = stats.ttest_rel(x, y)
    sd_diff = float(np.std(diff, ddof=1))
    sd_av = (float(np.std(x, ddof=1)) + float(np.std(y, ddof=1))) / 2
    m = float(diff.mean())
    dz = m / sd_diff if sd_diff > 0 else None
    return {"t": _f(res.statistic), "p": _f(res.pvalue), "df": len(x) - 1, "mean_diff": m,
            "cohens_d_z": _f(dz), "cohens_d_av": _f(m / sd_av) if sd_av > 0 else None,
            "achieved_power": paired_power(dz, len(x)) if dz is not None else None}


def paired_t(tot: pd.DataFrame, measure: str, a: int = 1, b: int = 2) -> dict[str, Any]:
    """Paired t-test of case ``a`` vs ``b`` with Cohen's d_z and d_av (diff = a − b) and achieved power."""
    wide = _wide(tot, measure, (a, b))
    n = len(wide)
    head = {"test": f"paired t-test, case {a} vs case {b}", "measure": measure, "n": n}
    if n < 2:
        return head | {"error": "needs >= 2 participants with both cases"}
    x, y = wide[a].to_numpy(float), wide[b].to_numpy(float)
    return head | {f"mean_case{a}": float(x.mean()), f"mean_case{b}": float(y.mean())} | _paired(x, y)


def friedman_posthoc(tot: pd.DataFrame, measure: str, cases: tuple[int, ...] = (1, 2, 3)) -> dict[str, Any]:
    """Friedman test across ``cases`` with Kendall's W, then every pair by Wilcoxon signed-rank (rank-biserial
    r) and by paired t (d_z, d_av), p-values Holm-corrected within each family."""
    from scipy import stats
    from statsmodels.stats.multitest import multipletests

    head = {"test": "Friedman + Holm-corrected post-hoc", "measure": measure}
    wide = _wide(tot, measure, cases)
    n, k = len(wide), len(cases)
    if n < 3:
        return head | {"error": "needs >= 3 participants with every case"}
    y = wide.to_numpy(float)
    if np.allclose(y, y[:, :1]):
        return head | {"n": n, "error": "no variation between cases"}
    fr = stats.friedmanchisquare(*[y[:, i] for i in range(k)])
    w = float(fr.statistic) / (n * (k - 1))
    pairs, p_w, p_t = [], [], []
    for i, j in itertools.combinations(range(k), 2):
        x, z = y[:, i], y[:, j]
        d = x - z
        nz = d[d != 0]
        if nz.size:
            wil = stats.wilcoxon(x, z)
            ranks = stats.rankdata(np.abs(nz))
            r_rb = (ranks[nz > 0].sum() - ranks[nz < 0].sum()) / ranks.sum()
            pw = float(wil.pvalue)
        else:
            wil, r_rb, pw = None, 0.0, 1.0
        pt = _paired(x, z) if np.std(d) > 0 else {"t": None, "p": 1.0, "cohens_d_z": None, "cohens_d_av": None,
                                                  "mean_diff": 0.0, "df": n - 1, "achieved_power": None}
        pairs.append({"a": cases[i], "b": cases[j], "mean_diff": float(d.mean()),
                      "wilcoxon_W": _f(wil.statistic) if wil is not None else None, "wilcoxon_p": _f(pw),
                      "rank_biserial_r": _f(r_rb), "t": pt["t"], "t_p": _f(pt["p"]),
                      "cohens_d_z": pt["cohens_d_z"], "cohens_d_av": pt["cohens_d_av"],
                      "achieved_power": pt["achieved_power"]})
        p_w.append(pw)
        p_t.append(float(pt["p"]) if pt["p"] is not None else 1.0)
    for key, ps in (("wilcoxon_p_holm", p_w), ("t_p_holm", p_t)):
        adj = multipletests(ps, method="holm")[1]
        for pr, v in zip(pairs, adj, strict=True):
            pr[key] = _f(v)
    return head | {"n": n, "chi2": _f(fr.statistic), "df": k - 1, "p": _f(fr.pvalue), "kendalls_w": _f(w),
                   "pairs": pairs}


def describe(values: pd.Series) -> dict[str, Any]:
    v = values.to_numpy(float)
    if v.size == 0:
        return {"n": 0}
    return {"n": int(v.size), "mean": _f(v.mean()), "sd": _f(v.std(ddof=1)) if v.size > 1 else None,
            "median": _f(np.median(v)), "min": _f(v.min()), "max": _f(v.max())}
