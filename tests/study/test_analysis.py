"""`mrsched study simulate` + `mrsched study analyze` end to end, numbers checked independently."""

from __future__ import annotations

import json
import sqlite3
import subprocess
import sys
from collections import defaultdict

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from mrsched.cli import main
from mrsched.study.analysis import paired_t, totals


def mrsched(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "mrsched", *args], capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    d = tmp_path_factory.mktemp("study")
    db, out = d / "sim.sqlite", d / "out"
    r = mrsched("study", "simulate", "--participants", "6", "--db", str(db), "--seed", "3", "--pace", "500")
    assert r.returncode == 0, r.stderr
    assert "simulated 6 participants" in r.stdout
    r = mrsched("study", "analyze", str(db), "--out", str(out))
    assert r.returncode == 0, r.stderr
    return db, out, json.loads((out / "stats.json").read_text())


def independent_totals(db):
    """Totals straight from SQL, without the package."""
    con = sqlite3.connect(db)
    rows = con.execute("SELECT participant_id, case_no, reward, completion_time - start_time, distance"
                       " FROM trials").fetchall()
    tot = defaultdict(lambda: [0.0, 0.0, 0.0, 0])
    for pid, case, r, dur, dist in rows:
        t = tot[(pid, case)]
        t[0] += r
        t[1] += dur
        t[2] += dist
        t[3] += 1
    return {k: v for k, v in tot.items() if v[3] == 15}


def test_simulated_study_is_complete_and_counterbalanced(study):
    db, _, st = study
    con = sqlite3.connect(db)
    assert con.execute("SELECT COUNT(*) FROM trials").fetchone()[0] == 6 * 3 * 15
    orders = [r[0] for r in con.execute("SELECT case_order FROM participants ORDER BY id")]
    assert sorted(orders) == sorted(["1,2,3", "1,3,2", "2,1,3", "2,3,1", "3,1,2", "3,2,1"])
    agent = con.execute("SELECT COUNT(*) FROM trials WHERE case_no = 2 AND agent_station IS NOT NULL").fetchone()
    assert agent[0] == 6 * 15
    assert con.execute("SELECT COUNT(*) FROM trials WHERE case_no = 3 AND distance != 0").fetchone()[0] == 0
    assert st["participants"] == 6


def test_totals_match_sql(study):
    db, _, st = study
    ind = independent_totals(db)
    got = {(t["participant_id"], t["case"]): t for t in st["totals"]}
    assert set(got) == set(ind)
    for k, (r, dur, dist, _) in ind.items():
        assert got[k]["reward"] == pytest.approx(r)
        assert got[k]["time"] == pytest.approx(dur)
        assert got[k]["distance"] == pytest.approx(dist)


def test_anovas_match_scipy_statsmodels_and_hand_computation(study):
    db, _, st = study
    ind = independent_totals(db)
    pids = sorted({p for p, _ in ind})
    y = np.array([[ind[(p, c)][0] for c in (1, 2, 3)] for p in pids])  # participants × cases
    f = stats.f_oneway(y[:, 0], y[:, 1], y[:, 2])
    ow = st["one_way_anova_reward"]
    assert ow["F"] == pytest.approx(f.statistic) and ow["p"] == pytest.approx(f.pvalue)
    assert (ow["df_between"], ow["df_within"]) == (2, 3 * len(pids) - 3)

    from statsmodels.stats.anova import AnovaRM

    long = pd.DataFrame([{"s": p, "c": str(c), "y": ind[(p, c)][0]} for p in pids for c in (1, 2, 3)])
    tab = AnovaRM(long, "y", "s", within=["c"]).fit().anova_table
    rm = st["rm_anova_reward"]
    assert rm["F"] == pytest.approx(tab.loc["c", "F Value"]) and rm["p"] == pytest.approx(tab.loc["c", "Pr > F"])
    # and by hand: F = (SS_cases / df1) / (SS_error / df2)
    n, k = y.shape
    grand = y.mean()
    ss_c = n * ((y.mean(0) - grand) ** 2).sum()
    ss_s = k * ((y.mean(1) - grand) ** 2).sum()
    ss_e = ((y - grand) ** 2).sum() - ss_c - ss_s
    f_hand = (ss_c / (k - 1)) / (ss_e / ((k - 1) * (n - 1)))
    assert rm["F"] == pytest.approx(f_hand)
    assert stats.f.sf(f_hand, k - 1, (k - 1) * (n - 1)) == pytest.approx(rm["p"])


@pytest.mark.parametrize("measure,idx", [("time", 1), ("distance", 2)])
def test_paired_t_and_cohens_d(study, measure, idx):
    db, _, st = study
    ind = independent_totals(db)
    pids = sorted({p for p, _ in ind})
    x = np.array([ind[(p, 1)][idx] for p in pids])
    z = np.array([ind[(p, 2)][idx] for p in pids])
    t = stats.ttest_rel(x, z)
    got = st[f"paired_t_{measure}"]
    assert got["t"] == pytest.approx(t.statistic) and got["p"] == pytest.approx(t.pvalue)
    diff = x - z
    assert got["cohens_d_z"] == pytest.approx(diff.mean() / diff.std(ddof=1))
    assert got["cohens_d_av"] == pytest.approx(diff.mean() / ((x.std(ddof=1) + z.std(ddof=1)) / 2))
    assert got["cohens_d_z"] == pytest.approx(t.statistic / np.sqrt(len(pids)))  # d_z = t / √n


def test_outputs_written(study):
    _, out, st = study
    md = (out / "stats.md").read_text()
    assert "One-way ANOVA" in md and "Repeated-measures ANOVA" in md and "d_z" in md and "d_av" in md
    for name in ("fig7_reward.png", "fig8_time.png", "fig9_distance.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    assert f"{st['paired_t_time']['t']:.3f}" in md


def test_incomplete_sessions_are_left_out_and_small_samples_reported():
    rows = [dict(participant_id=1, participant="a", case_no=1, trial=i, reward=1.0, start_time=0.0,
                 completion_time=1.0, distance=2) for i in range(1, 16)]
    rows += [dict(participant_id=1, participant="a", case_no=2, trial=1, reward=9.0, start_time=0.0,
                  completion_time=1.0, distance=2)]
    tot = totals(pd.DataFrame(rows), 15)
    assert list(tot["case"]) == [1]
    assert "error" in paired_t(tot, "time")


def test_cli_bad_input_exit_2(tmp_path, capsys):
    cases = [
        ["study", "analyze", str(tmp_path / "missing.sqlite"), "--out", str(tmp_path / "o")],
        ["study", "export", str(tmp_path / "missing.sqlite")],
        ["study", "simulate", "--db", str(tmp_path / "x.sqlite"), "--order", "1,1,2"],
        ["study", "simulate", "--db", str(tmp_path / "x.sqlite"), "--strategies", "psychic"],
        ["study", "simulate", "--db", str(tmp_path / "x.sqlite"), "--participants", "0"],
        ["study", "admin", "create", "--db", str(tmp_path / "x.sqlite"), "--order", "banana"],
        ["serve", "--study-config", str(tmp_path / "nope.toml")],
        ["serve", "--port", "70000"],
    ]
    (tmp_path / "notdb.sqlite").write_text("this is not sqlite " * 100)
    cases.append(["study", "analyze", str(tmp_path / "notdb.sqlite"), "--out", str(tmp_path / "o")])
    empty = tmp_path / "empty.sqlite"
    from mrsched.study.storage import StudyStore

    StudyStore(empty).close()
    cases.append(["study", "analyze", str(empty), "--out", str(tmp_path / "o")])
    cases.append(["serve", "--db", str(tmp_path / "no" / "such" / "dir.sqlite")])
    import socket

    busy = socket.socket()
    busy.bind(("127.0.0.1", 0))
    busy.listen()
    cases.append(["serve", "--port", str(busy.getsockname()[1]), "--db", str(tmp_path / "s.sqlite")])
    for argv in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("mrsched: error:"), (argv, err)
    busy.close()


def test_cli_admin_and_export(tmp_path, capsys):
    db = tmp_path / "a.sqlite"
    assert main(["study", "admin", "create", "--db", str(db), "--count", "3", "--order", "latin"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 3 and all("/study.html?key=" in x for x in lines)
    assert main(["study", "admin", "list", "--db", str(db)]) == 0
    assert capsys.readouterr().out.count("c1:0") == 3
    out = tmp_path / "t.csv"
    assert main(["study", "export", str(db), "--out", str(out)]) == 0
    assert out.read_text().startswith("participant_id,")


def test_simulation_is_deterministic_given_the_seed(tmp_path):
    from mrsched.study.bots import simulate_study

    def run(name, seed):
        db = tmp_path / name
        simulate_study(db, 3, seed=seed, pace=1000.0)
        con = sqlite3.connect(db)
        return con.execute("SELECT participant_id, case_no, trial, station, reward, distance, agent_station,"
                           " agent_reward FROM trials ORDER BY 1, 2, 3").fetchall()

    a, b, c = run("a.sqlite", 5), run("b.sqlite", 5), run("c.sqlite", 6)
    assert len(a) == 3 * 3 * 15
    assert a == b
    assert a != c
