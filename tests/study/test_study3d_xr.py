"""The 3-D page's WebXR flow against a test double of navigator.xr (tests/study/fake_webxr.js): "Enter AR"
starts an immersive-ar session (immersive-vr where AR is not offered), both eyes are drawn into their viewports,
select events whose target ray hits a panel press that station, and the trials they make are stored exactly as
the 2-D page's: the same participant (seed, case order) on two identical servers, one played by clicking the
2-D page's buttons and one by XR select events, gives the same rows apart from ids and times."""

from __future__ import annotations

import sqlite3

import pytest

from mrsched.rosbridge.client import RosbridgeClient
from mrsched.study.config import StudyConfig
from servertools import ARTIFACTS, require_tool
from webgl_tools import FAKE_WEBXR, GL_ARGS, patch, png_rgb, purple

pytestmark = pytest.mark.browser

CONFIG = StudyConfig(pace=60.0, seed=11, trials=3, practice_trials=2)
DEMO = {"age_band": "35-44", "gender": "man", "robot_experience": "a little", "vr_experience": "some"}
PRACTICE, CASE2 = [1, 3], [4, 0, 2]  # stations pressed in the practice session and in case 2
HAND = [0.15, -0.25, -0.25]  # where the fake right controller is held (metres, XR local space)


@pytest.fixture
def browser():
    exe = require_tool("/usr/bin/chromium", "Debian chromium (/usr/bin/chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=exe, args=GL_ARGS, headless=True, timeout=30_000)
        yield b
        b.close()


def participant(server) -> dict:
    """The same participant on each server: first created, same seed and order; consent and form given."""
    with RosbridgeClient(server.url) as c:
        p = c.call("/study/admin/create_participant", {"token": server.token, "label": "xr", "order": [2, 1, 3],
                                                       "seed": 5})
        c.call("/study/consent", {"key": p["key"], "agree": True})
        c.call("/study/demographics", {"key": p["key"], **DEMO})
    return p


def rows(db, table: str, skip: set[str]) -> list[dict]:
    con = sqlite3.connect(db)
    con.row_factory = sqlite3.Row
    try:
        out = [dict(r) for r in con.execute(f"SELECT * FROM {table} ORDER BY 1, 2, 3, 4")]
    finally:
        con.close()
    return [{k: v for k, v in r.items() if k not in skip and "time" not in k} for r in out]


def new_page(browser, url: str, errors: list[str], fake: bool):
    page = browser.new_page(viewport={"width": 1000, "height": 900})
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.set_default_timeout(15_000)
    if fake:
        page.add_init_script(path=str(FAKE_WEBXR))
    page.goto(url)
    return page


def play_2d(page, stations: list[int]) -> None:
    page.click("#start")
    for i, st in enumerate(stations):
        page.wait_for_selector(f"#station-{st}:not([disabled])")
        page.click(f"#station-{st}")
        page.wait_for_function(f"document.getElementById('status').dataset.trialsDone === '{i + 1}'")


def aim_at(page, panel) -> None:
    centre = page.evaluate(f"window.study3d.panelInfo().find(p => p.id === {panel!r}).centre")
    page.evaluate(f"window.__xrTest.select({HAND}, {centre})")


def play_xr(page, label: str, stations: list[int]) -> None:
    page.wait_for_function(f"window.study3d.state && window.study3d.state.label === {label!r} && "
                           "!window.study3d.state.busy")
    for i, st in enumerate(stations):
        page.wait_for_function("!window.study3d.state.busy && !window.study3d.pressing")
        aim_at(page, st)
        page.wait_for_function(f"window.study3d.state.trials_done === {i + 1} && !window.study3d.state.busy")


def test_xr_select_events_make_the_same_records_as_the_2d_page(browser, make_server):
    two_d, xr = make_server(CONFIG), make_server(CONFIG)
    p2, p3 = participant(two_d), participant(xr)
    errors: list[str] = []

    # ---- the 2-D page, clicked
    page = new_page(browser, f"{two_d.http}/study.html?key={p2['key']}", errors, fake=False)
    play_2d(page, PRACTICE)
    page.click("#next")
    play_2d(page, CASE2)
    page.close()

    # ---- the 3-D page in a (fake) immersive-ar session, pressed by select events
    page = new_page(browser, f"{xr.http}/study3d.html?key={p3['key']}", errors, fake=True)
    page.wait_for_function("document.getElementById('xr').textContent === 'Enter AR'")
    page.click("#start")
    page.wait_for_function("window.study3d.state")
    page.click("#xr")  # a user gesture, as requestSession needs
    page.wait_for_function("window.__xrTest.frames > 3 && window.study3d.xr.session")
    assert page.evaluate("window.__xrTest.requested[0].mode") == "immersive-ar"
    assert page.inner_text("#xr") == "Exit AR"
    # both eyes are drawn, each into its half of the layer: the panels are violet where each eye sees them
    png = page.screenshot()
    ARTIFACTS.mkdir(exist_ok=True)
    (ARTIFACTS / "study3d-xr.png").write_bytes(png)
    img = png_rgb(png)
    for eye in (0, 1):
        for i in range(5):
            x, y = page.evaluate(f"window.__xrTest.project(M3.point(window.study3d.arena.panels[{i}].model,"
                                 f" [-0.4, -0.33, 0.5]), {eye})")
            assert purple(patch(img, x, y, 1)), (eye, i, patch(img, x, y, 1))
    # a ray beside the panels presses nothing
    page.evaluate(f"window.__xrTest.select({HAND}, [0.9, -0.4, -0.7])")
    assert page.evaluate("window.study3d.lastSelect") is None and page.evaluate("window.study3d.xr.selects") == 1
    play_xr(page, "Practice", PRACTICE)
    # the session is complete: the "Next session" panel appears in XR and goes straight on to case 2
    page.wait_for_function("window.study3d.state.done")
    aim_at(page, "next")
    play_xr(page, "Case 1 of 3", CASE2[:1])
    # the left hand (hand tracking: a pinch is a select too) presses the next two
    page.wait_for_function("!window.study3d.state.busy && !window.study3d.pressing")
    centre = page.evaluate(f"window.study3d.panelInfo()[{CASE2[1]}].centre")
    page.evaluate(f"window.__xrTest.select([-0.2, -0.3, -0.3], {centre}, {{handedness: 'left', hand: true}})")
    page.wait_for_function("window.study3d.state.trials_done === 2 && !window.study3d.state.busy")
    aim_at(page, CASE2[2])
    page.wait_for_function("window.study3d.state.trials_done === 3 && window.study3d.state.done")
    page.screenshot(path=str(ARTIFACTS / "study3d-xr-case2.png"))
    # next is a questionnaire: the Next panel leaves the immersive session for the (HTML) form
    aim_at(page, "next")
    page.wait_for_selector("#q-tlx")
    assert page.evaluate("window.study3d.xr.session") is None and page.inner_text("#xr") == "Enter AR"
    for form in ("#q-tlx", "#q-trust"):  # the page's questionnaire forms, answered with each scale's 2nd option
        page.wait_for_selector(form)
        for sel in page.query_selector_all(f"{form} select"):
            sel.select_option(index=2)
        page.click("#q-submit")
    page.wait_for_selector("#start")  # then case 1 is next
    with RosbridgeClient(xr.url) as c:
        steps = c.call("/study/join", {"key": p3["key"]})["steps"]
    assert [(s["kind"], s.get("instrument"), s["done"]) for s in steps[:6]] == [
        ("consent", None, True), ("demographics", None, True), ("session", None, True), ("session", None, True),
        ("questionnaire", "tlx", True), ("questionnaire", "trust", True)]
    con = sqlite3.connect(xr.db)
    try:
        answers = con.execute("SELECT instrument, item, value FROM answers ORDER BY instrument, item").fetchall()
    finally:
        con.close()
    assert [(i, v) for i, _, v in answers] == [("tlx", 5)] * 6 + [("trust", 2)] * 12  # 0, 5, … and 1, 2, …
    page.close()
    assert errors == []

    # ---- the records: identical apart from ids and times
    skip = {"token", "started", "finished", "created", "key", "consent_time", "duration"}
    t2, t3 = rows(two_d.db, "trials", skip), rows(xr.db, "trials", skip)
    assert len(t2) == len(PRACTICE) + len(CASE2) and [r["station"] for r in t2] == PRACTICE + CASE2
    assert t3 == t2
    assert any(r.get("agent_station") is not None for r in t3)
    assert rows(two_d.db, "sessions", skip) == rows(xr.db, "sessions", skip)


def test_vr_where_ar_is_not_offered_and_nothing_without_webxr(browser, make_server):
    server = make_server(CONFIG)
    p = participant(server)
    errors: list[str] = []
    page = browser.new_page()
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.add_init_script(path=str(FAKE_WEBXR))
    page.add_init_script(script="window.__xrTest.supported = ['immersive-vr'];")
    page.goto(f"{server.http}/study3d.html?key={p['key']}")
    page.wait_for_function("document.getElementById('xr').textContent === 'Enter VR'")
    page.click("#start")
    page.wait_for_function("window.study3d.state")
    page.click("#xr")
    page.wait_for_function("window.study3d.xr.session && window.__xrTest.frames > 2")
    assert [r["mode"] for r in page.evaluate("window.__xrTest.requested")] == ["immersive-vr"]
    page.evaluate("window.__xrTest.end()")
    page.wait_for_function("document.getElementById('xr').textContent === 'Enter VR'")
    frames = page.evaluate("window.study3d.frames")
    page.wait_for_function(f"window.study3d.frames > {frames + 3}")  # the desktop view draws again
    page.close()
    page = browser.new_page()  # no WebXR at all (this chromium offers no immersive session)
    page.goto(f"{server.http}/study3d.html?key={p['key']}")
    page.wait_for_function("document.getElementById('xr').textContent === 'AR/VR not available'")
    assert page.is_disabled("#xr")
    assert errors == []
