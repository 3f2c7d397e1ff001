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
    rows = con.execute("SELECT participant_id, case_no, reward, completion_time - start_time, distance,"
                       " user_arrival_time - start_time FROM trials WHERE case_no > 0").fetchall()
    tot = defaultdict(lambda: [0.0, 0.0, 0.0, 0, 0.0])
    for pid, case, r, dur, dist, own in rows:
        t = tot[(pid, case)]
        t[0] += r
        t[1] += dur
        t[2] += dist
        t[3] += 1
        t[4] += own
    return {k: v for k, v in tot.items() if v[3] == 15}


def test_simulated_study_is_complete_and_counterbalanced(study):
    db, _, st = study
    con = sqlite3.connect(db)
    assert con.execute("SELECT COUNT(*) FROM trials").fetchone()[0] == 6 * (3 * 15 + 3)  # + practice
    assert con.execute("SELECT COUNT(*) FROM trials WHERE practice = 1").fetchone()[0] == 6 * 3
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
    for k, (r, dur, dist, _, own) in ind.items():
        assert got[k]["reward"] == pytest.approx(r)
        assert got[k]["both_time"] == pytest.approx(dur)
        assert got[k]["own_time"] == pytest.approx(own)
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


@pytest.mark.parametrize("measure,idx", [("both_time", 1), ("distance", 2), ("own_time", 4)])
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
    assert f"{st['paired_t_both_time']['t']:.3f}" in md and "own time" in md.lower()


def test_incomplete_sessions_are_left_out_and_small_samples_reported():
    times = dict(start_time=0.0, press_time=0.5, user_arrival_time=1.0, completion_time=1.0)
    rows = [dict(participant_id=1, participant="a", case_no=1, trial=i, reward=1.0, distance=2, **times)
            for i in range(1, 16)]
    rows += [dict(participant_id=1, participant="a", case_no=2, trial=1, reward=9.0, distance=2, **times)]
    rows += [dict(participant_id=1, participant="a", case_no=0, trial=i, reward=9.0, distance=2, **times)
             for i in range(1, 16)]  # practice never counts
    tot = totals(pd.DataFrame(rows), 15)
    assert list(tot["case"]) == [1]
    assert "error" in paired_t(tot, "both_time")


def test_cli_bad_input_exit_2(tmp_path, capsys):
    cases = [
        ["study", "analyze", str(tmp_path / "missing.sqlite"), "--out", str(tmp_path / "o")],
        ["study", "export", str(tmp_path / "missing.sqlite"), "--out", str(tmp_path / "e")],
        ["study", "power", "--d", "0"],
        ["study", "power", "--d", "0.5", "--alpha", "1.5"],
        ["study", "power", "--d", "0.5", "--power", "0"],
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
    (tmp_path / "afile").write_text("x")
    cases.append(["study", "export", str(empty), "--out", str(tmp_path / "afile")])
    cases.append(["study", "simulate", "--db", str(tmp_path / "x.sqlite"), "--think", "2,1"])
    cases.append(["study", "simulate", "--db", str(tmp_path / "x.sqlite"), "--think", "fast"])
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
    out = tmp_path / "export"
    assert main(["study", "export", str(db), "--out", str(out)]) == 0
    assert (out / "trials.csv").read_text().startswith("participant_id,")
    assert (out / "participants.csv").read_text().count("\n") == 4


def test_simulation_is_deterministic_given_the_seed(tmp_path):
    from mrsched.study.bots import simulate_study

    def run(name, seed):
        db = tmp_path / name
        simulate_study(db, 3, seed=seed, pace=1000.0)
        con = sqlite3.connect(db)
        return (con.execute("SELECT participant_id, case_no, trial, station, reward, distance, agent_station,"
                            " agent_reward FROM trials ORDER BY 1, 2, 3").fetchall()
                + con.execute("SELECT participant_id, session_id, instrument, item, value FROM answers"
                              " ORDER BY 1, 2, 3, 4").fetchall()
                + con.execute("SELECT participant_id, case_no, seed, permutation, rewards FROM sessions"
                              " ORDER BY 1, 2").fetchall()
                + con.execute("SELECT id, case_order, demographics FROM participants ORDER BY 1").fetchall())

    a, b, c = run("a.sqlite", 5), run("b.sqlite", 5), run("c.sqlite", 6)
    assert len(a) == 3 * (3 * 15 + 3) + 3 * (3 * 6 + 12 + 10) + 3 * 4 + 3
    assert a == b
    assert a != c


def test_not_a_database_is_named_in_one_line(tmp_path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("hello, not sqlite\n")
    assert main(["study", "analyze", str(afile), "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err.strip() == f"mrsched: error: {afile}: not a study database"
    assert main(["study", "export", str(afile), "--out", str(tmp_path / "e")]) == 2
    assert capsys.readouterr().err.strip() == f"mrsched: error: {afile}: not a study database"
    foreign = tmp_path / "foreign.sqlite"  # a valid SQLite file of someone else
    sqlite3.connect(foreign).execute("CREATE TABLE t (x)").connection.commit()
    assert main(["study", "analyze", str(foreign), "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err.strip() == f"mrsched: error: {foreign}: not a study database"
    assert not (tmp_path / "o").exists() and not (tmp_path / "e").exists()


def test_simulate_refuses_a_bad_database_before_the_progress_bar(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("hello, not sqlite\n")
    for db, msg in ((afile, f"{afile}: not a study database"),
                    (tmp_path / "no" / "dir.sqlite", f"{tmp_path / 'no'}: directory does not exist")):
        r = mrsched("study", "simulate", "--db", str(db), "--participants", "1")
        assert r.returncode == 2
        assert r.stderr.strip() == f"mrsched: error: {msg}", r.stderr  # one line: no bar drawn before it
        assert "scripted participants" not in r.stderr and r.stdout == ""
    assert afile.read_text() == "hello, not sqlite\n"


def test_power_matches_statsmodels_and_the_cli(capsys):
    from statsmodels.stats.power import TTestPower

    from mrsched.study.inference import participants_needed

    r = participants_needed(0.8)
    exact = TTestPower().solve_power(effect_size=0.8, alpha=0.05, power=0.8, alternative="two-sided")
    assert r["n_exact"] == pytest.approx(exact) and r["participants"] == int(np.ceil(exact)) == 15
    assert r["achieved_power"] >= 0.8 > TTestPower().power(0.8, r["participants"] - 1, 0.05)
    assert r["participants_balanced"] == 18
    assert main(["study", "power", "--d", "0.8"]) == 0
    assert "15 participants" in capsys.readouterr().out
    assert main(["study", "power", "--d", "-1.369", "--alpha", "0.01", "--power", "0.9", "--format", "json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["participants"] == int(np.ceil(TTestPower().solve_power(1.369, alpha=0.01, power=0.9)))


def test_export_columns_match_the_codebook(study, tmp_path):
    import re

    db, _, _ = study
    out = tmp_path / "export"
    r = mrsched("study", "export", str(db), "--out", str(out))
    assert r.returncode == 0, r.stderr
    book = (out / "codebook.md").read_text()
    sections = re.split(r"^## ", book, flags=re.M)[1:]
    documented = {}
    for sec in sections:
        name, *rows = sec.splitlines()
        cols = [re.match(r"\| `([^`]+)` \| ([^|]+) \| ([^|]+) \|", x) for x in rows]
        documented[name.strip()] = [(m.group(1), m.group(2).strip(), m.group(3).strip()) for m in cols if m]
    assert set(documented) == {"trials.csv", "answers.csv", "scores.csv", "participants.csv", "sessions.csv"}
    for name, cols in documented.items():
        header = pd.read_csv(out / name, nrows=0).columns.tolist()
        assert header == [c for c, _, _ in cols], name
        assert all(meaning and unit for _, meaning, unit in cols), name
    trials = pd.read_csv(out / "trials.csv")
    con = sqlite3.connect(db)
    assert len(trials) == con.execute("SELECT COUNT(*) FROM trials").fetchone()[0]
    assert trials["practice"].sum() == con.execute("SELECT COUNT(*) FROM trials WHERE case_no = 0").fetchone()[0]
    answers = pd.read_csv(out / "answers.csv")
    assert len(answers) == con.execute("SELECT COUNT(*) FROM answers").fetchone()[0] == 6 * (3 * 6 + 12 + 10)
    # one row per item, the value as given; the scores recomputed from them by hand
    scores = pd.read_csv(out / "scores.csv")
    tlx = answers[answers["instrument"] == "tlx"].groupby(["participant_id", "session_id"])["value"].mean()
    got = scores[scores["score"] == "raw_tlx"].set_index(["participant_id", "session_id"])["value"]
    assert np.allclose(got.sort_index().to_numpy(), tlx.sort_index().to_numpy())
    sus = answers[answers["instrument"] == "sus"].copy()
    odd = sus["item"].str[1:].astype(int) % 2 == 1
    sus["pts"] = np.where(odd, sus["value"] - 1, 5 - sus["value"])
    by_hand = sus.groupby("participant_id")["pts"].sum() * 2.5
    assert np.allclose(scores[scores["score"] == "sus"].set_index("participant_id")["value"].sort_index(),
                       by_hand.sort_index())
    # a trial's own time never exceeds its duration; regret is never negative
    assert (trials["own_time"] <= trials["both_time"] + 1e-9).all() and (trials["regret"] >= 0).all()


def test_questionnaire_tests_match_scipy_and_a_hand_holm(study):
    db, _, st = study
    con = sqlite3.connect(db)
    rows = con.execute("SELECT a.participant_id, s.case_no, AVG(a.value) FROM answers a JOIN sessions s"
                       " ON s.id = a.session_id WHERE a.instrument = 'tlx' GROUP BY 1, 2").fetchall()
    by = defaultdict(dict)
    for pid, case, v in rows:
        by[pid][case] = v
    y = np.array([[by[p][c] for c in (1, 2, 3)] for p in sorted(by)])
    fr = stats.friedmanchisquare(y[:, 0], y[:, 1], y[:, 2])
    got = st["questionnaires"]["raw_tlx"]["friedman"]
    assert got["chi2"] == pytest.approx(fr.statistic) and got["p"] == pytest.approx(fr.pvalue)
    assert got["kendalls_w"] == pytest.approx(fr.statistic / (len(y) * 2))
    raw = [stats.wilcoxon(y[:, i], y[:, j]).pvalue for i, j in ((0, 1), (0, 2), (1, 2))]
    order = np.argsort(raw)
    holm, running = [0.0] * 3, 0.0
    for rank, idx in enumerate(order):  # Holm step-down: (m − rank) · p, made monotone, capped at 1
        running = max(running, min(1.0, (3 - rank) * raw[idx]))
        holm[idx] = running
    assert [pr["wilcoxon_p_holm"] for pr in got["pairs"]] == pytest.approx(holm)
    assert [pr["wilcoxon_p"] for pr in got["pairs"]] == pytest.approx(raw)
    rm = st["questionnaires"]["raw_tlx"]["rm_anova"]
    assert rm["partial_eta2"] == pytest.approx(rm["F"] * 2 / (rm["F"] * 2 + rm["df_den"]))
    # the trust and SUS descriptions are the per-participant scores' mean
    sus = st["questionnaires"]["sus"]
    assert sus["n"] == 6 and 0 <= sus["mean"] <= 100


def test_measures_follow_their_definitions(study):
    db, _, st = study
    con = sqlite3.connect(db)
    # following: case-2 trials from 2 on whose station is the agent's station of the trial before
    follow = defaultdict(lambda: [0, 0])
    for pid, sid in con.execute("SELECT participant_id, id FROM sessions WHERE case_no = 2"):
        tr = con.execute("SELECT station, agent_station FROM trials WHERE session_id = ? ORDER BY trial",
                         (sid,)).fetchall()
        for (st_now, _), (_, agent_before) in zip(tr[1:], tr[:-1], strict=True):
            follow[pid][0] += st_now == agent_before
            follow[pid][1] += 1
    got = {r["participant_id"]: r for r in st["follow_agent"]["per_participant"]}
    for pid, (k, n) in follow.items():
        assert (got[pid]["followed"], got[pid]["trials"]) == (k, n) and n == 14
    # regret: the session's best mean minus the chosen station's mean, from the stored distributions
    regrets = defaultdict(list)
    for case, station, rewards in con.execute(
            "SELECT t.case_no, t.station, s.rewards FROM trials t JOIN sessions s ON s.id = t.session_id"
            " WHERE t.case_no > 0"):
        means = [r["mean"] for r in json.loads(rewards)]
        regrets[case].append(max(means) - means[station])
    for case in (1, 2, 3):
        assert st["regret_by_case"][str(case)]["mean"] == pytest.approx(np.mean(regrets[case]))


def test_order_effect_and_demographics(study):
    db, _, st = study
    con = sqlite3.connect(db)
    by_pos = defaultdict(list)
    for pos, total in con.execute("SELECT s.position, SUM(t.reward) FROM trials t JOIN sessions s"
                                  " ON s.id = t.session_id WHERE t.case_no > 0 GROUP BY t.session_id"):
        by_pos[pos].append(total)
    oe = st["order_effect_reward"]
    assert {int(k): v for k, v in oe["means_by_position"].items()} == pytest.approx(
        {k: np.mean(v) for k, v in by_pos.items()})
    assert oe["n_participants"] == 6 and 0 <= oe["p"] <= 1
    demo = [json.loads(r[0]) for r in con.execute("SELECT demographics FROM participants")]
    for field, counts in st["demographics"].items():
        assert sum(counts.values()) == 6
        assert all(counts[d[field]] >= 1 for d in demo)


def test_thinking_bots_make_the_same_choices_and_show_decision_time(tmp_path):
    """--think adds a decision time to every trial (own time grows by it) and changes no choice or reward."""
    from mrsched.study.data import load_trials

    dbs = []
    for name, think in (("fast", "0,0"), ("slow", "0.02,0.05")):
        db = tmp_path / f"{name}.sqlite"
        r = mrsched("study", "simulate", "--participants", "2", "--db", str(db), "--seed", "4", "--pace", "1000",
                    "--think", think)
        assert r.returncode == 0, r.stderr
        dbs.append(load_trials(db))
    fast, slow = dbs
    cols = ["participant_id", "case_no", "trial", "station", "reward", "agent_station"]
    pd.testing.assert_frame_equal(fast[cols], slow[cols])
    assert (slow["decision_time"] >= 0.02 - 0.005).all() and fast["decision_time"].median() < 0.02
    assert (slow["own_time"] >= slow["decision_time"]).all()


def test_a_database_of_the_old_layout_is_refused_in_one_line(tmp_path, capsys):
    old = tmp_path / "old.sqlite"
    con = sqlite3.connect(old)  # the first layout: no schema_version, no answers table
    con.executescript("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);"
                      "CREATE TABLE participants (id INTEGER PRIMARY KEY);"
                      "CREATE TABLE sessions (id INTEGER PRIMARY KEY);"
                      "CREATE TABLE trials (session_id INTEGER, trial INTEGER);")
    con.close()
    for argv in (["study", "analyze", str(old), "--out", str(tmp_path / "o")],
                 ["study", "simulate", "--db", str(old), "--participants", "1"],
                 ["study", "admin", "create", "--db", str(old)]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and str(old) in err[0] and ("older layout" in err[0] or "not a study" in err[0]), err
    assert not (tmp_path / "o").exists()
