"""The 3-D participant page (study3d.html) in headless chromium, WebGL through SwiftShader: it renders the
arena (stations, base, robots, panels) where the page's own projection says they are, and a panel clicked with
the mouse starts a trial that the server records."""

from __future__ import annotations

import pytest

from mrsched.rosbridge.client import RosbridgeClient
from mrsched.study.config import StudyConfig
from servertools import ARTIFACTS, require_tool
from webgl_tools import GL_ARGS, blue, green, patch, png_rgb, purple

pytestmark = pytest.mark.browser

DEMOGRAPHICS = {"age_band": "25-34", "gender": "woman", "robot_experience": "some", "vr_experience": "none"}


def open_page(browser, server, key: str, errors: list[str], init_script: str | None = None):
    page = browser.new_page(viewport={"width": 1000, "height": 900})
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.set_default_timeout(15_000)
    if init_script:
        page.add_init_script(path=init_script)
    page.goto(f"{server.http}/study3d.html?key={key}")
    return page


def consent_and_demographics(page) -> None:
    """The protocol's first two steps, through the 3-D page's own forms."""
    page.click("#consent-agree")
    for field, value in DEMOGRAPHICS.items():
        page.select_option(f"#demo-{field}", value)
    page.click("#demo-submit")
    page.wait_for_selector("#start")


@pytest.fixture
def browser():
    exe = require_tool("/usr/bin/chromium", "Debian chromium (/usr/bin/chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=exe, args=GL_ARGS, headless=True, timeout=30_000)
        yield b
        b.close()


def test_3d_page_renders_arena_and_a_clicked_panel_is_a_trial(browser, make_server):
    server = make_server(StudyConfig(pace=20.0, seed=7))
    with RosbridgeClient(server.url) as c:
        p = c.call("/study/admin/create_participant", {"token": server.token, "label": "gl", "order": [1, 2, 3]})
    errors: list[str] = []
    page = open_page(browser, server, p["key"], errors)
    gl = page.evaluate("window.study3d.gl")
    assert gl["webgl2"] and gl["renderer"], gl  # SwiftShader here; a GPU on a desktop or headset
    consent_and_demographics(page)
    page.click("#start")
    page.wait_for_function("window.study3d.state && window.study3d.frames > 5")
    ARTIFACTS.mkdir(exist_ok=True)
    png = page.screenshot(path=str(ARTIFACTS / "study3d.png"))
    img = png_rgb(png)
    box = page.evaluate("(() => { const r = document.getElementById('view').getBoundingClientRect();"
                        " return [r.left, r.top, r.width, r.height]; })()")
    x0, y0, w, h = (int(v) for v in box)
    canvas = img[y0:y0 + h, x0:x0 + w]
    # not blank: many colours, and a good part of the canvas differs from the background (about a quarter since
    # the view backs off to show the whole status board with the practice's instructions)
    colours = {tuple(c) for c in canvas[::4, ::4].reshape(-1, 3)}
    assert len(colours) > 200, f"only {len(colours)} colours: is the canvas blank?"
    bg = patch(img, x0 + 5, y0 + 5)
    assert (abs(canvas - bg).sum(axis=2) > 30).mean() > 0.18
    # every station's pedestal is violet where the page projects it; the base is blue; the floor is neither
    stations = page.evaluate("window.study3d.stationInfo()")
    assert [s["name"] for s in stations] == ["A", "B", "C", "D", "E"]
    for s in stations:
        x, y = page.evaluate(f"window.study3d.project({s['centre']})")
        assert x0 < x < x0 + w and y0 < y < y0 + h
        assert purple(patch(img, x, y)), (s["name"], patch(img, x, y))
    bx, by = page.evaluate("window.study3d.project(window.study3d.baseInfo())")
    assert blue(patch(img, bx, by)), patch(img, bx, by)
    panels = page.evaluate("window.study3d.panelInfo()")
    for i in range(5):  # the panel's face near a corner, clear of its white label
        x, y = page.evaluate(f"window.study3d.project(M3.point(window.study3d.arena.panels[{i}].model,"
                             " [-0.4, -0.33, 0.5]))")
        assert purple(patch(img, x, y, 1)), (i, patch(img, x, y, 1))
    # a floor cell between stations (cell [12, 12]: no station, base or wall there) is not violet
    fx, fy = page.evaluate("window.study3d.project(window.study3d.arena.world(12, 12))")
    assert not purple(patch(img, fx, fy)) and not blue(patch(img, fx, fy))
    (user,) = page.evaluate("window.study3d.robotInfo()")
    ux, uy = page.evaluate(f"window.study3d.project({user['pos']})")
    assert green(patch(img, ux, uy, 1)), patch(img, ux, uy, 1)

    # a mouse click on station C's panel is a trial of station C; a click on the floor is none
    page.mouse.click(fx, fy)
    x, y = page.evaluate(f"window.study3d.project({panels[2]['centre']})")
    page.mouse.click(x, y)
    page.wait_for_function("document.getElementById('status').dataset.trialsDone === '1'")
    page.wait_for_function("window.study3d.state.shown[2].user !== null")
    page.screenshot(path=str(ARTIFACTS / "study3d-trial.png"))
    practice = p["sessions"][0]["session"]
    (t,) = server.store.session_trials(practice)
    assert t.station == 2 and t.distance > 0
    assert page.evaluate("window.study3d.state.shown[2].user") == t.reward
    assert errors == []


def test_declining_consent_stores_nothing(browser, make_server):
    server = make_server(StudyConfig(pace=20.0, seed=7))
    with RosbridgeClient(server.url) as c:
        p = c.call("/study/admin/create_participant", {"token": server.token, "label": "no"})
        errors: list[str] = []
        page = open_page(browser, server, p["key"], errors)
        page.click("#consent-decline")
        page.wait_for_selector("#declined")
        assert not page.is_visible("#start")
        info = c.call("/study/join", {"key": p["key"]})
    assert not info["consented"] and info["next_step"] == 0
    assert errors == []


def click_panel(page, i: int, done: int) -> None:
    page.wait_for_function("window.study3d.state && !window.study3d.state.busy && !window.study3d.pressing")
    x, y = page.evaluate(f"window.study3d.project(window.study3d.panelInfo()[{i}].centre)")
    page.mouse.click(x, y)
    page.wait_for_function(f"window.study3d.state.trials_done === {done} && !window.study3d.state.busy")


def test_resume_on_the_3d_page_after_the_2d_page_then_case_3(browser, make_server):
    """A participant starts the practice on the 2-D page and resumes it on the 3-D page; case 3 has no robots."""
    server = make_server(StudyConfig(pace=60.0, seed=7, trials=2, practice_trials=2))
    with RosbridgeClient(server.url) as c:
        p = c.call("/study/admin/create_participant", {"token": server.token, "label": "both", "order": [3, 1, 2]})
        c.call("/study/consent", {"key": p["key"], "agree": True})
        c.call("/study/demographics", {"key": p["key"], **DEMOGRAPHICS})
    errors: list[str] = []
    page = browser.new_page()
    page.set_default_timeout(15_000)
    page.goto(f"{server.http}/study.html?key={p['key']}")
    page.click("#start")
    page.click("#station-0")
    page.wait_for_function("document.getElementById('status').dataset.trialsDone === '1'")
    page.close()
    page = open_page(browser, server, p["key"], errors)
    page.wait_for_selector("#start")
    assert page.inner_text("#start") == "Resume"
    page.click("#start")
    page.wait_for_function("window.study3d.state && window.study3d.state.trials_done === 1")
    assert page.evaluate("window.study3d.state.shown[0].user") is not None  # the 2-D page's trial is shown
    click_panel(page, 4, 2)
    page.click("#next")
    page.wait_for_selector("#start")
    page.click("#start")
    page.wait_for_function("window.study3d.state && window.study3d.current.case === 3")
    assert page.evaluate("window.study3d.robotInfo()") == []
    click_panel(page, 1, 1)
    assert page.evaluate("window.study3d.state.shown[1].user") is not None
    practice, case3 = p["sessions"][0]["session"], p["sessions"][1]["session"]
    assert [t.station for t in server.store.session_trials(practice)] == [0, 4]
    (t,) = server.store.session_trials(case3)
    assert t.station == 1 and t.distance == 0
    assert errors == []
