"""The participant's protocol through the services: consent, demographics, practice, cases, questionnaires;
design controls (station permutations, per-case distributions) and the two trial times."""

from __future__ import annotations

import sqlite3

import pytest
from test_study import admin, play, ready

from mrsched.rosbridge.client import RosbridgeClient, RosbridgeError
from mrsched.study import questionnaires as qn
from mrsched.study.config import Reward, Station, StudyConfig
from mrsched.study.design import session_rewards

DEMO = {"age_band": "25-34", "gender": "woman", "robot_experience": "some", "vr_experience": "none"}


def kinds(info):
    return [(s["kind"], s.get("case"), s.get("instrument")) for s in info["steps"]]


def test_steps_are_walked_in_order_and_questionnaires_stored_per_item(make_server):
    server = make_server(StudyConfig(pace=300.0, seed=3, trials=2, practice_trials=1))
    with RosbridgeClient(server.url) as c:
        p = admin(c, server, order=[2, 3, 1])
        key = p["key"]
        info = c.call("/study/join", {"key": key})
        assert kinds(info) == [("consent", None, None), ("demographics", None, None), ("session", 0, None),
                               ("session", 2, None), ("questionnaire", 2, "tlx"), ("questionnaire", 2, "trust"),
                               ("session", 3, None), ("questionnaire", 3, "tlx"),
                               ("session", 1, None), ("questionnaire", 1, "tlx"), ("questionnaire", 1, "sus")]
        assert info["next_step"] == 0 and info["consent_text"] == server.study.cfg.consent_text
        practice, s2, s3, s1 = (s["session"] for s in info["sessions"])
        assert [s["label"] for s in info["sessions"]] == ["Practice", "Case 1 of 3", "Case 2 of 3", "Case 3 of 3"]
        with pytest.raises(RosbridgeError, match="finish 'Consent' first"):
            c.call("/study/start", {"key": key, "session": practice})
        with pytest.raises(RosbridgeError, match="agree: true"):
            c.call("/study/consent", {"key": key, "agree": "yes"})
        with pytest.raises(RosbridgeError, match="consent first"):
            c.call("/study/demographics", {"key": key, **DEMO})
        c.call("/study/consent", {"key": key, "agree": True})
        with pytest.raises(RosbridgeError, match="age_band must be one of"):
            c.call("/study/demographics", {"key": key, **DEMO, "age_band": "12"})
        c.call("/study/demographics", {"key": key, **DEMO})
        with pytest.raises(RosbridgeError, match="already filled in"):
            c.call("/study/demographics", {"key": key, **DEMO, "gender": "man"})
        with pytest.raises(RosbridgeError, match="finish practice"):
            c.call("/study/start", {"key": key, "session": s2})
        play(c, key, practice, [0])
        play(c, key, s2, [1, 2])
        with pytest.raises(RosbridgeError, match="finish 'Workload"):
            c.call("/study/start", {"key": key, "session": s3})
        with pytest.raises(RosbridgeError, match="no questionnaire 'sus'"):
            c.call("/study/answer", {"key": key, "instrument": "sus", "session": s2, "answers": {}})
        tlx = c.call("/study/questionnaire", {"key": key, "instrument": "tlx"})
        assert [i["id"] for i in tlx["items"]] == ["mental", "physical", "temporal", "performance", "effort",
                                                    "frustration"] and tlx["scale"] == {"min": 0, "max": 100,
                                                                                         "step": 5}
        bad = [({"mental": 50}, "not answered"), ({**dict.fromkeys(qn.TLX_IDS, 50), "mental": 52}, "steps of 5"),
               ({**dict.fromkeys(qn.TLX_IDS, 50), "x": 1}, "unknown item")]
        for answers, msg in bad:
            with pytest.raises(RosbridgeError, match=msg):
                c.call("/study/answer", {"key": key, "instrument": "tlx", "session": s2, "answers": answers})
        vals = dict(zip(qn.TLX_IDS, [10, 20, 30, 40, 50, 60], strict=True))
        res = c.call("/study/answer", {"key": key, "instrument": "tlx", "session": s2, "answers": vals})
        assert res["scores"]["raw_tlx"] == 35.0 and res["scores"]["tlx_frustration"] == 60.0
        with pytest.raises(RosbridgeError, match="already answered"):
            c.call("/study/answer", {"key": key, "instrument": "tlx", "session": s2, "answers": vals})
        trust = {f"t{i}": (1 if i <= 5 else 7) for i in range(1, 13)}  # full trust
        assert c.call("/study/answer", {"key": key, "instrument": "trust", "session": s2,
                                        "answers": trust})["scores"] == {"trust": 7.0}
        play(c, key, s3, [0, 4])
        c.call("/study/answer", {"key": key, "instrument": "tlx", "session": s3, "answers": vals})
        play(c, key, s1, [3, 3])
        c.call("/study/answer", {"key": key, "instrument": "tlx", "session": s1, "answers": vals})
        sus = {f"s{i}": (5 if i % 2 else 1) for i in range(1, 11)}  # best usability
        assert c.call("/study/answer", {"key": key, "instrument": "sus", "session": s1,
                                        "answers": sus})["scores"] == {"sus": 100.0}
        done = c.call("/study/join", {"key": key})
        assert done["next_step"] is None and all(s["done"] for s in done["steps"])
    con = sqlite3.connect(server.db)
    rows = con.execute("SELECT instrument, session_id, item, value FROM answers ORDER BY rowid").fetchall()
    assert len(rows) == 3 * 6 + 12 + 10
    assert rows[:6] == [("tlx", s2, k, v) for k, v in vals.items()]
    demo = con.execute("SELECT demographics, consent_time FROM participants").fetchone()
    assert demo[0] and '"age_band": "25-34"' in demo[0] and demo[1] > 0
    practice_rows = con.execute("SELECT case_no, practice, station FROM trials WHERE session_id = ?",
                                (practice,)).fetchall()
    assert practice_rows == [(0, 1, 0)]


def test_scoring_follows_the_instruments():
    assert qn.score(qn.TRUST, {f"t{i}": 4 for i in range(1, 13)}) == {"trust": 4.0}
    assert qn.score(qn.TRUST, {f"t{i}": 7 for i in range(1, 13)}) == {"trust": (5 * 1 + 7 * 7) / 12}
    assert qn.score(qn.SUS, {f"s{i}": 3 for i in range(1, 11)}) == {"sus": 50.0}
    assert qn.score(qn.SUS, {f"s{i}": (1 if i % 2 else 5) for i in range(1, 11)}) == {"sus": 0.0}


def test_each_session_has_its_own_stored_permutation(make_server):
    server = make_server(StudyConfig(pace=300.0, seed=5, case_rewards=((3, tuple(Reward(m, 0.0) for m in
                                                                                  (1, 2, 3, 4, 9))),)))
    with RosbridgeClient(server.url) as c:
        p = admin(c, server, order=[1, 2, 3])
    sessions = [server.store.session(s["session"]) for s in p["sessions"]]
    perms = [tuple(s["permutation"]) for s in sessions]
    assert len(set(perms)) > 1, "the distributions move between sessions"
    for s in sessions:
        assert sorted(s["permutation"]) == list(range(5))
        assert (s["permutation"], [Reward(**r) for r in s["rewards"]]) == tuple(
            session_rewards(server.study.cfg, s["case"], s["seed"]))
    case3 = next(s for s in sessions if s["case"] == 3)
    assert sorted(r["mean"] for r in case3["rewards"]) == [1, 2, 3, 4, 9] and all(
        r["sd"] == 0 for r in case3["rewards"])
    # a fixed seed fixes every permutation: the same config and seed give the same sessions
    again = make_server(server.study.cfg)
    with RosbridgeClient(again.url) as c:
        q = admin(c, again, order=[1, 2, 3])
    assert [again.store.session(s["session"])["permutation"] for s in q["sessions"]] == [list(x) for x in perms]


def test_case2_stores_both_arrivals_when_the_agent_is_slower(make_server):
    """Station A is next to the base and the participant always picks it; whenever the agent picks another
    station it arrives later. The participant's own time must not include that wait."""
    near = (Station("A", 9, 11, 1.0, 0.5), Station("B", 2, 7, 5.0, 0.5), Station("C", 9, 1, 6.0, 0.5),
            Station("D", 16, 3, 7.0, 0.5), Station("E", 14, 9, 8.0, 0.5))
    server = make_server(StudyConfig(pace=40.0, seed=11, trials=6, practice_trials=0, questionnaires=(),
                                     stations=near, permute_stations=False))
    with RosbridgeClient(server.url) as c:
        p = admin(c, server, order=[2, 1, 3])
        ready(c, p["key"])
        play(c, p["key"], p["sessions"][0]["session"], [0] * 6)
    trials = server.store.session_trials(p["sessions"][0]["session"])
    slower = [t for t in trials if t.agent_distance > t.distance]
    assert slower, "the seed must give at least one trial with a farther agent"
    for t in slower:
        assert t.user_arrival_time < t.agent_arrival_time == t.completion_time
        # the agent's extra cells at 40 cells/s show in the gap (1 tick of slack for the clock)
        assert t.agent_arrival_time - t.user_arrival_time >= (t.agent_distance - t.distance) / 40.0 - 0.05
    from mrsched.study.data import load_trials

    tt = load_trials(server.db)
    case2 = tt[tt["case_no"] == 2]
    assert (case2["own_time"] <= case2["both_time"]).all()
    assert (case2.loc[case2["agent_distance"] > case2["distance"], "own_time"]
            < case2.loc[case2["agent_distance"] > case2["distance"], "both_time"]).all()


def test_a_resumed_case2_session_continues_as_if_uninterrupted(make_server, tmp_path):
    """The agent's posterior and its generator are rebuilt from the stored trials: a session played 3 + 3
    trials across two servers gives the same agent choices and rewards as one played 6 in a row."""
    cfg = StudyConfig(pace=400.0, seed=21, trials=6, practice_trials=0, questionnaires=())
    rows = []
    for split in (False, True):
        db = tmp_path / f"resume{split}.sqlite"
        server = make_server(cfg, db=db)
        with RosbridgeClient(server.url) as c:
            p = admin(c, server, order=[2, 1, 3])
            ready(c, p["key"])
            sid = p["sessions"][0]["session"]
            play(c, p["key"], sid, [1, 2, 3] if split else [1, 2, 3, 4, 0, 1])
        if split:  # a second server on the same database knows nothing of the run in memory
            again = make_server(cfg, db=db)
            with RosbridgeClient(again.url) as c:
                assert c.call("/study/start", {"key": p["key"], "session": sid})["trials_done"] == 3
                play(c, p["key"], sid, [4, 0, 1])
            server = again
        rows.append([(t.station, t.reward, t.agent_station, t.agent_reward, t.distance, t.agent_distance)
                     for t in server.store.session_trials(sid)])
    assert len(rows[0]) == 6 and rows[0] == rows[1]
