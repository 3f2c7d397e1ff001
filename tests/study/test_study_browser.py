"""The participant and admin pages in Debian chromium (Playwright): a whole session, and the operator's page."""

from __future__ import annotations

import sqlite3

import pytest

from mrsched.rosbridge.client import RosbridgeClient
from mrsched.study.config import StudyConfig
from servertools import ARTIFACTS, require_tool

pytestmark = pytest.mark.browser

CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def play_session(page, n: int, stations: list[int]) -> list[int]:
    """Press ``n`` station buttons in turn (waiting for each trial to end); returns what was pressed."""
    page.wait_for_selector("#station-0")
    pressed = []
    for i in range(n):
        st = stations[i % len(stations)]
        btn = f"#station-{st}"
        page.wait_for_selector(f"{btn}:not([disabled])", timeout=10_000)
        page.click(btn)
        pressed.append(st)
        page.wait_for_function(f"document.getElementById('status').dataset.trialsDone === '{i + 1}'",
                               timeout=10_000)
    return pressed


def answer_questionnaire(page, rng) -> dict[str, int]:
    """Click one radio button per item (chosen by ``rng``); returns {item id: value clicked}."""
    page.wait_for_selector("#q-form fieldset")
    answers = {}
    for fs in page.query_selector_all("#q-form fieldset"):
        item = fs.get_attribute("id")[2:]
        radios = fs.query_selector_all("input[type=radio]")
        pick = radios[int(rng.integers(len(radios)))]
        pick.click()
        answers[item] = int(pick.get_attribute("value"))
    return answers


def test_a_whole_session_through_the_pages(make_server):
    """Consent, demographics, practice, three cases with their instructions, the questionnaires after each;
    the database holds exactly what was clicked."""
    import numpy as np

    exe = require_tool("/usr/bin/chromium", "Debian chromium (/usr/bin/chromium)")
    from playwright import sync_api
    cfg = StudyConfig(pace=200.0, seed=7, trials=6, practice_trials=2)
    server = make_server(cfg)
    with RosbridgeClient(server.url) as c:
        p = c.call("/study/admin/create_participant", {"token": server.token, "label": "web", "order": [3, 1, 2]})
    ARTIFACTS.mkdir(exist_ok=True)
    console_errors: list[str] = []
    rng = np.random.default_rng(0)
    plans = {0: [4, 0], 3: [0, 1, 2, 3, 4, 2], 1: [0, 4, 4, 2], 2: [2, 1]}
    seen: list[tuple] = []
    pressed: dict[int, list[int]] = {}
    answered: dict[tuple[str, int], dict[str, int]] = {}
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS, headless=True, timeout=30_000)
        try:
            page = browser.new_page(viewport={"width": 1000, "height": 900})
            page.on("console", lambda m: console_errors.append(m.text) if m.type == "error" else None)
            requests: list[tuple[str, str]] = []
            sockets: list[str] = []
            page.on("request", lambda r: requests.append((r.method, r.url)))
            page.on("websocket", lambda ws: sockets.append(ws.url))
            page.set_default_timeout(15_000)
            page.goto(f"{server.http}/study.html?key={p['key']}")
            page.wait_for_selector("#consent:not([hidden])")
            assert page.inner_text("#consent-text") == cfg.consent_text
            page.screenshot(path=str(ARTIFACTS / "study-consent.png"))
            page.click("#agree")
            page.wait_for_selector("#demographics:not([hidden])")
            page.click("#demo-submit")  # nothing chosen: refused on the page, nothing stored
            assert "please answer" in page.inner_text("#error")
            demo = {"age_band": "35-44", "gender": "prefer not to say", "robot_experience": "a little",
                    "vr_experience": "some"}
            for k, v in demo.items():
                page.select_option(f"#demo-{k}", v)
            page.click("#demo-submit")
            last = "1"  # the demographics step
            while True:
                page.wait_for_function(f"document.body.dataset.step && document.body.dataset.step !== {last!r}")
                last = page.evaluate("document.body.dataset.step")
                if last == "done":
                    assert page.is_visible("#finished")
                    break
                info = c_join(server, p["key"])
                assert info["next_step"] == int(last)
                step = info["steps"][info["next_step"]]
                if page.is_visible("#instructions"):
                    title = page.inner_text("#instructions-title")
                    assert page.inner_text("#instructions-text") == cfg.instruction(step["case"])
                    seen.append(("session", step["case"], title))
                    page.click("#start")
                    n = cfg.practice_trials if step["case"] == 0 else cfg.trials
                    pressed[step["session"]] = play_session(page, n, plans[step["case"]])
                    assert "session complete" in page.inner_text("#status")
                    head = page.inner_text("#play-head")
                    assert title in head and f"session {step['session']}" in head
                    prog = page.inner_text("#progress")
                    assert f"{title} · trial {n} of {n}" in prog, prog
                    assert page.is_visible("#agent-legend") == (step["case"] == 2)
                    page.screenshot(path=str(ARTIFACTS / f"study-case{step['case']}.png"))
                    page.click("#next")
                else:
                    seen.append(("questionnaire", step["case"], step["instrument"]))
                    page.click("#q-submit")  # nothing answered: refused on the page
                    assert "please answer every item" in page.inner_text("#error")
                    answered[(step["instrument"], step["session"])] = answer_questionnaire(page, rng)
                    if step["instrument"] == "tlx" and step["case"] == 3:
                        page.screenshot(path=str(ARTIFACTS / "study-tlx.png"), full_page=True)
                    page.click("#q-submit")
            assert "complete" in page.inner_text("#progress")
        finally:
            browser.close()
    assert seen == [("session", 0, "Practice"), ("session", 3, "Case 1 of 3"), ("questionnaire", 3, "tlx"),
                    ("session", 1, "Case 2 of 3"), ("questionnaire", 1, "tlx"),
                    ("session", 2, "Case 3 of 3"), ("questionnaire", 2, "tlx"), ("questionnaire", 2, "trust"),
                    ("questionnaire", 2, "sus")]
    # the page talks to the server only through rosbridge: static GETs, then one WebSocket
    assert sockets == [server.url]
    assert all(m == "GET" and u.split("?")[0].endswith((".html", ".js", ".css")) for m, u in requests), requests
    # the records are what was clicked
    stored = server.store.participant(p["participant"])
    assert stored["consent_time"] is not None and stored["demographics"] == demo
    for sid, stations in pressed.items():
        trials = server.store.session_trials(sid)
        assert [t.station for t in trials] == stations
        assert server.store.session(sid)["status"] == "complete"
    con = sqlite3.connect(server.db)
    got: dict[tuple[str, int], dict[str, int]] = {}
    for inst, sid, item, value in con.execute("SELECT instrument, session_id, item, value FROM answers"):
        got.setdefault((inst, sid), {})[item] = value
    assert got == answered
    case2 = next(s for s in stored["sessions"] if s["case"] == 2)["session"]
    assert all(t.agent_station is not None for t in server.store.session_trials(case2))
    assert (ARTIFACTS / "study-case1.png").stat().st_size > 10_000
    assert not console_errors, console_errors


def c_join(server, key):
    with RosbridgeClient(server.url) as c:
        return c.call("/study/join", {"key": key})


def test_admin_page_needs_the_token_creates_and_exports(server):
    exe = require_tool("/usr/bin/chromium", "Debian chromium (/usr/bin/chromium)")
    from playwright import sync_api
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS, headless=True, timeout=30_000)
        try:
            page = browser.new_page(accept_downloads=True)
            page.set_default_timeout(15_000)
            page.goto(f"{server.http}/admin.html")
            page.fill("#label", "nope")
            page.click("#create")
            page.wait_for_function("document.getElementById('msg').textContent.includes('token')")
            assert "error" in page.get_attribute("#msg", "class")
            assert server.store.participants() == []
            page.fill("#token", server.token)
            page.fill("#label", "zed")
            page.select_option("#order", "latin")
            page.click("#create")
            page.wait_for_selector("#list tbody tr")
            assert "created zed" in page.inner_text("#msg")
            row = page.inner_text("#list tbody tr")
            assert "zed" in row and "1, 2, 3" in row and "study.html?key=" in row
            with page.expect_download() as dl:
                page.click("#export")
            text = open(dl.value.path()).read()
            assert text.startswith("participant_id,participant,session_id,case_no,practice,trial")
            names = []
            page.on("download", lambda d: names.append(d.suggested_filename))
            page.click("#export-all")
            page.wait_for_function("document.getElementById('msg').textContent.includes('exported 6 files')")
            page.wait_for_timeout(500)
            assert sorted(names) == sorted(f"study-{n}" for n in ("trials.csv", "answers.csv", "scores.csv",
                                                                   "participants.csv", "sessions.csv",
                                                                   "codebook.md")), names
            page.screenshot(path=str(ARTIFACTS / "study-admin.png"))
        finally:
            browser.close()
    (p,) = server.store.participants()
    assert p["label"] == "zed" and p["case_order"] == [1, 2, 3]
