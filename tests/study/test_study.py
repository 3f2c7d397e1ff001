"""The study app through the protocol: participants, sessions, trials, the agent, admin, durability."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import threading
import time

import pytest

from mrsched.errors import InputError
from mrsched.rosbridge.client import RosbridgeClient, RosbridgeError
from mrsched.study.config import Reward, StudyConfig, config_from_dict, load_config
from mrsched.study.design import ORDERS_FULL, ORDERS_LATIN, draw_reward, parse_order
from mrsched.study.storage import StudyStore

PLAIN = StudyConfig(pace=200.0, seed=7, practice_trials=0, questionnaires=())  # sessions only


def ready(c: RosbridgeClient, key: str) -> None:
    """Consent and demographics, the steps before any session."""
    c.call("/study/consent", {"key": key, "agree": True})
    c.call("/study/demographics", {"key": key, "age_band": "25-34", "gender": "woman",
                                   "robot_experience": "some", "vr_experience": "none"})


def rewards_of(server, sid: int) -> list[Reward]:
    return [Reward(**r) for r in server.store.session(sid)["rewards"]]


def play(c: RosbridgeClient, key: str, sid: int, stations: list[int], timeout: float = 20.0) -> list[dict]:
    """Press each station in turn, waiting for each trial to end; returns the states after each trial."""
    start = c.call("/study/start", {"key": key, "session": sid})
    cond = threading.Condition()
    latest: dict = {}

    def on_state(m):
        with cond:
            latest.clear()
            latest.update(m)
            cond.notify_all()

    c.subscribe(start["topic"], on_state)
    out = []
    for i, st in enumerate(stations, start=start["trials_done"] + 1):
        c.call("/study/press", {"key": key, "session": sid, "station": st})
        with cond:
            assert cond.wait_for(lambda i=i: latest.get("trials_done", 0) >= i and not latest["busy"], timeout)
            out.append(dict(latest))
    c.unsubscribe(start["topic"])
    return out


def admin(c, server, **args):
    return c.call("/study/admin/create_participant", {"token": server.token, **args})


def test_case1_trials_are_stored_with_distance_and_times(make_server):
    server = make_server(PLAIN)
    with RosbridgeClient(server.url) as c:
        p = admin(c, server, label="alice", order=[1, 2, 3])
        assert p["case_order"] == [1, 2, 3]
        ready(c, p["key"])
        info = c.call("/study/join", {"key": p["key"]})
        s1 = info["sessions"][0]
        assert s1["case"] == 1 and info["next_session"] == s1["session"]
        t0 = time.time()
        states = play(c, p["key"], s1["session"], [0, 0, 2])
    trials = server.store.session_trials(s1["session"])
    assert [t.trial for t in trials] == [1, 2, 3] and [t.station for t in trials] == [0, 0, 2]
    cfg = server.study.cfg
    g = cfg.grid()
    base = cfg.base_cell()
    cells = cfg.station_cells()
    d = [g.distance(base, c) for c in cells]
    assert [t.distance for t in trials] == [d[0], 2 * d[0], d[0] + d[2]]
    for prev_end, t in zip([None, *[x.completion_time for x in trials]], trials, strict=False):
        assert t0 - 1 <= t.start_time <= t.press_time <= t.user_arrival_time == t.completion_time
        assert t.agent_arrival_time is None
        if prev_end is not None:
            assert t.start_time == prev_end
        # the robot drove at the configured pace (200 cells/s): completion − press ≈ distance / pace
        assert t.completion_time - t.press_time >= 0.8 * t.distance / 200.0
        seed = server.store.session(s1["session"])["seed"]
        assert t.reward == draw_reward(rewards_of(server, s1["session"]), 0, 10, seed, t.trial, t.station)
        assert t.agent_station is None and t.agent_reward is None
    last = states[-1]
    assert last["robots"][0]["id"] == "user" and last["robots"][0]["cell"] == {"x": cfg.stations[2].x,
                                                                                "y": cfg.stations[2].y}
    assert last["shown"][2]["user"] == [trials[-1].reward] and last["last_trial"][0]["station"] == 2
    assert abs(last["total_reward"] - sum(t.reward for t in trials)) < 1e-9
    assert "mean" not in str(last) and "sd" not in str(last)  # the distributions stay hidden


def test_case2_has_the_darts_agent_and_case3_is_instant(make_server):
    server = make_server(PLAIN.replace(trials=6))
    with RosbridgeClient(server.url) as c:
        p = admin(c, server, order="2,3,1")
        ready(c, p["key"])
        s2, s3 = p["sessions"][0], p["sessions"][1]
        assert (s2["case"], s3["case"]) == (2, 3)
        start = c.call("/study/start", {"key": p["key"], "session": s2["session"]})
        assert start["robots"] == ["user", "agent"]
        states = play(c, p["key"], s2["session"], [1] * 6)
        play(c, p["key"], s3["session"], [4, 3])
    t2 = server.store.session_trials(s2["session"])
    assert all(t.agent_station in range(5) and t.agent_reward is not None and t.agent_distance > 0 for t in t2)
    assert states[-1]["agent_total_reward"] == [pytest.approx(sum(t.agent_reward for t in t2))]
    assert {r["id"] for r in states[-1]["robots"]} == {"user", "agent"}
    t3 = server.store.session_trials(s3["session"])
    assert [t.distance for t in t3] == [0, 0]
    assert all(t.completion_time == t.press_time == t.user_arrival_time for t in t3)
    for t in t2:  # the trial ends with the later robot; each arrival is stored
        assert t.completion_time == max(t.user_arrival_time, t.agent_arrival_time)
        assert t.press_time < t.user_arrival_time and t.press_time < t.agent_arrival_time


def test_press_rules_and_isolation(make_server):
    srv = make_server(PLAIN.replace(pace=5.0, seed=1))  # slow enough to press while busy
    with RosbridgeClient(srv.url) as c:
        a = admin(c, srv, order=[1, 2, 3])
        b = admin(c, srv, order=[1, 2, 3])
        ready(c, a["key"])
        ready(c, b["key"])
        sa, sb = a["sessions"][0]["session"], b["sessions"][0]["session"]
        with pytest.raises(RosbridgeError, match="unknown participant key"):
            c.call("/study/join", {"key": "guess"})
        with pytest.raises(RosbridgeError, match="not one of this participant"):
            c.call("/study/start", {"key": a["key"], "session": sb})
        with pytest.raises(RosbridgeError, match="not started"):
            c.call("/study/press", {"key": a["key"], "session": sa, "station": 0})
        with pytest.raises(RosbridgeError, match=r"finish case 1 of 3 \(case 1\) first"):
            c.call("/study/start", {"key": a["key"], "session": a["sessions"][1]["session"]})
        c.call("/study/start", {"key": a["key"], "session": sa})
        for bad in (5, -1, "0", True, None):
            with pytest.raises(RosbridgeError, match="station must be"):
                c.call("/study/press", {"key": a["key"], "session": sa, "station": bad})
        c.call("/study/press", {"key": a["key"], "session": sa, "station": 0})
        with pytest.raises(RosbridgeError, match="busy"):
            c.call("/study/press", {"key": a["key"], "session": sa, "station": 1})
        joined = c.call("/study/join", {"key": b["key"]})
        assert all(s["session"] != sa for s in joined["sessions"]), "participants see only their own sessions"
        assert "key" not in str(joined["sessions"])
        # the session state topics (their names hold the session's secret) are not listed by rosapi
        topic = c.call("/study/start", {"key": b["key"], "session": sb})["topic"]
        assert not [t for t in c.call("/rosapi/topics")["topics"] if t.startswith("/study/")]
        # and clients cannot inject fake state into them
        seen = []
        c.subscribe(topic, seen.append)
        c.publish(topic, {"trials_done": 99})
        c.call("/rosapi/get_time")
        time.sleep(0.2)
        assert all(m.get("trials_done") != 99 for m in seen) and seen


def test_admin_needs_the_token_and_counterbalances(make_server, hub_log):
    server = make_server(PLAIN)
    with RosbridgeClient(server.url) as c:
        for args in ({}, {"token": "wrong"}, {"token": ""}):
            for svc in ("create_participant", "list", "export", "config"):
                with pytest.raises(RosbridgeError, match="token"):
                    c.call(f"/study/admin/{svc}", args)
        assert server.store.participants() == []
        refused = [r for r in hub_log.records if "refused /study/admin/" in r.getMessage()]
        assert len(refused) == 12, "every refused write is logged"
        orders = [tuple(admin(c, server, order="full")["case_order"]) for _ in range(6)]
        assert orders == ORDERS_FULL
        latin = [tuple(admin(c, server, order="latin")["case_order"]) for _ in range(3)]
        assert sorted(latin) == sorted(ORDERS_LATIN)
        with pytest.raises(RosbridgeError, match="permutation"):
            admin(c, server, order=[1, 1, 2])
        listed = c.call("/study/admin/list", {"token": server.token})["participants"]
        assert len(listed) == 9
        assert c.call("/study/admin/config", {"token": server.token})["config"]["stations"][0]["mean"] == 3.0
        csv = c.call("/study/admin/export", {"token": server.token})["csv"]
        assert csv.splitlines()[0].startswith("participant_id,participant,session_id,case_no,practice,trial")
        files = c.call("/study/admin/export", {"token": server.token, "all": True})["files"]
        assert sorted(files) == ["answers.csv", "codebook.md", "participants.csv", "scores.csv", "sessions.csv",
                                 "trials.csv"]
        assert files["participants.csv"].count("\n") == 1 + 9 and "## trials.csv" in files["codebook.md"]


def test_config_files_and_validation(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('pace = 3.5\ntrials = 4\nseed = 9\n[[stations]]\ncell = [0, 0]\nmean = 1\n'
                 + "".join(f"[[stations]]\ncell = [{i}, 0]\nmean = {i}\nsd = 0.5\n" for i in range(1, 5)))
    cfg = load_config(p)
    assert cfg.pace == 3.5 and cfg.trials == 4 and [s.mean for s in cfg.stations] == [1, 1, 2, 3, 4]
    assert [(s.x, s.y) for s in cfg.stations] == [(0, 0), (1, 0), (2, 0), (3, 0), (4, 0)]  # cells are [x, y]
    j = tmp_path / "s.json"
    j.write_text('{"trials": 3}')
    assert load_config(j).trials == 3
    for raw, msg in [({"stations": []}, "exactly 5"), ({"pace": 0}, "pace"), ({"base": [6, 5]}, "blocked"),
                     ({"base": [6, 10]}, "distinct"), ({"colour": 1}, "unknown field"), ({"trials": 2.5}, "trials"),
                     ({"pratice_trials": 2}, "did you mean practice_trials"), ({"practice_trials": -1}, "practice"),
                     ({"questionnaires": ["tlx", "nasa"]}, "unknown questionnaire"),
                     ({"case_rewards": {"4": []}}, "unknown case"), ({"permute_stations": 1}, "true or false"),
                     ({"reward_min": 5, "reward_max": 1}, "reward_max")]:
        with pytest.raises(InputError, match=msg):
            config_from_dict(raw)
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(InputError, match="not valid JSON"):
        load_config(tmp_path / "bad.json")
    with pytest.raises(InputError):
        parse_order("1,2", 0)


def test_robots_drive_along_grid_paths():
    cfg = StudyConfig()
    g = cfg.grid()
    a, b = cfg.base_cell(), cfg.station_cells()[2]
    path = g.path(a, b)
    assert path[0] == a and path[-1] == b and len(path) - 1 == g.distance(a, b)
    assert all(g.adjacent(x, y) for x, y in zip(path, path[1:], strict=False))
    assert all(g.is_free(x) for x in path)


def test_killed_server_keeps_committed_trials_and_resumes(tmp_path):
    db = tmp_path / "durable.sqlite"
    store = StudyStore(db)
    p = store.create_participant("crash", [1, 2, 3], pace=100.0, config=StudyConfig(practice_trials=0))
    store.set_consent(p["participant"], time.time())
    store.set_demographics(p["participant"], {"age_band": "65+"}, time.time())
    store.close()
    env = {**os.environ, "MRSCHED_TOKEN": "tok"}

    def start_server():
        import socket

        s = socket.socket()
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        s.close()
        proc = subprocess.Popen([sys.executable, "-m", "mrsched", "serve", "--port", str(port), "--db", str(db),
                                 "--log-level", "warning"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                env=env, text=True)
        banner = [proc.stdout.readline() for _ in range(4)]
        assert any("operator token tok" in line for line in banner), banner
        deadline = time.monotonic() + 10
        while True:
            try:
                return proc, RosbridgeClient(f"ws://127.0.0.1:{port}/")
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.1)

    proc, c = start_server()
    sid = p["sessions"][0]["session"]
    try:
        play(c, p["key"], sid, [0, 1, 4])
        c.call("/study/press", {"key": p["key"], "session": sid, "station": 2})  # in flight when killed
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
        c.close()
    rows = sqlite3.connect(db).execute("SELECT trial, station FROM trials ORDER BY trial").fetchall()
    assert rows[:3] == [(1, 0), (2, 1), (3, 4)] and len(rows) in (3, 4)
    proc, c = start_server()
    try:
        info = c.call("/study/join", {"key": p["key"]})
        assert info["sessions"][0]["trials_done"] == len(rows)
        states = play(c, p["key"], sid, [3])
        assert states[-1]["trials_done"] == len(rows) + 1
    finally:
        c.close()
        proc.terminate()
        proc.wait(10)
