"""The participant pages at a laptop's 1280×720 and a phone's 390×844 (and 360 px wide), in Debian chromium:
the end of a session and its next action are in view without scrolling, the 2-D arena scales to the window with
touch-sized targets, the 3-D page's status board is inside its view, and axe-core finds no serious or critical
problem on the 2-D, 3-D and admin pages. Screenshots go to test-artifacts/."""

from __future__ import annotations

import pytest

from a11y import axe_violations, describe
from mrsched.rosbridge.client import RosbridgeClient
from mrsched.study.config import StudyConfig
from servertools import ARTIFACTS, require_tool
from webgl_tools import GL_ARGS

pytestmark = pytest.mark.browser

DEMOGRAPHICS = {"age_band": "25-34", "gender": "woman", "robot_experience": "some", "vr_experience": "none"}
SIZES = [(1280, 720), (390, 844)]


@pytest.fixture(scope="module")
def browser():
    exe = require_tool("/usr/bin/chromium", "Debian chromium (/usr/bin/chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=exe, args=GL_ARGS, headless=True, timeout=30_000)
        yield b
        b.close()


def participant(server, label: str) -> str:
    with RosbridgeClient(server.url) as c:
        return c.call("/study/admin/create_participant",
                      {"token": server.token, "label": label, "order": [1, 2, 3]})["key"]


def in_view(page, selector: str) -> dict:
    """Where ``selector`` is, and whether it is wholly inside the viewport as the page stands."""
    return page.evaluate("""(sel) => { const r = document.querySelector(sel).getBoundingClientRect();
        return {top: r.top, bottom: r.bottom, left: r.left, right: r.right, w: r.width, h: r.height,
                inside: r.width > 0 && r.top >= 0 && r.left >= 0 && r.bottom <= innerHeight && r.right <= innerWidth,
                scrollY, vw: innerWidth, docW: document.documentElement.scrollWidth}; }""", selector)


def open_2d(browser, server, size, errors):
    page = browser.new_page(viewport={"width": size[0], "height": size[1]})
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.set_default_timeout(20_000)
    page.goto(f"{server.http}/study.html?key={participant(server, f'p{size[0]}')}")
    page.wait_for_selector("#consent:not([hidden])")
    return page


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
def test_2d_session_end_in_view_and_the_arena_fits(browser, make_server, size):
    server = make_server(StudyConfig(pace=200.0, seed=7, trials=3, practice_trials=2))
    errors: list[str] = []
    page = open_2d(browser, server, size, errors)
    name = f"{size[0]}x{size[1]}"
    bad = axe_violations(page)
    assert not bad, describe(bad)
    page.click("#agree")
    page.wait_for_selector("#demographics:not([hidden])")
    for field, value in DEMOGRAPHICS.items():
        page.select_option(f"#demo-{field}", value)
    page.click("#demo-submit")
    page.wait_for_selector("#instructions:not([hidden])")
    page.click("#start")
    page.wait_for_selector("#station-4")
    # the arena: inside the window's width, every station on it, and the page does not scroll sideways
    scene = in_view(page, "#scene")
    assert scene["left"] >= 0 and scene["right"] <= size[0] and scene["docW"] <= size[0], scene
    if size[0] >= 1000:  # laptop: the arena and the buttons beside it fit the screen
        assert scene["inside"], scene
    cells = page.evaluate("""() => { const c = document.getElementById('scene').getBoundingClientRect();
        return {w: c.width, h: c.height}; }""")
    assert cells["w"] >= min(size[0] - 40, 600) * 0.9, cells  # it uses the width it has
    for i in range(5):  # touch-sized buttons
        b = in_view(page, f"#station-{i}")
        assert b["h"] >= 44 and b["w"] >= 44 and b["right"] <= size[0], b
    bad = axe_violations(page)
    assert not bad, describe(bad)
    # play the practice: one trial by a tap on station A in the canvas itself, one by a button
    a = page.evaluate("""() => { const g = geometry(), st = current.scene.stations[0];
        const r = document.getElementById('scene').getBoundingClientRect();
        return [r.left + g.cx(st.cell[0]), r.top + g.cy(st.cell[1])]; }""")
    page.evaluate("window.scrollTo(0, 0)")
    if size[0] < 1000:
        page.locator("#scene").scroll_into_view_if_needed()
        a = page.evaluate("""() => { const g = geometry(), st = current.scene.stations[0];
            const r = document.getElementById('scene').getBoundingClientRect();
            return [r.left + g.cx(st.cell[0]), r.top + g.cy(st.cell[1])]; }""")
    page.mouse.click(a[0], a[1])
    page.wait_for_function("document.getElementById('status').dataset.trialsDone === '1'")
    page.wait_for_selector("#station-2:not([disabled])")
    page.click("#station-2")
    page.wait_for_function("document.getElementById('status').dataset.trialsDone === '2'")
    page.wait_for_selector("#next:not([hidden])")
    assert "session complete" in page.inner_text("#status")
    if size[0] >= 1000:
        assert page.evaluate("scrollY") == 0  # nothing scrolled ...
    for sel in ("#status", "#done-note", "#next"):  # ... and the end of the session is in view
        where = in_view(page, sel)
        assert where["inside"], (sel, where)
    assert page.evaluate("document.activeElement.id") == "next"
    page.screenshot(path=str(ARTIFACTS / f"study-2d-end-{name}.png"))
    page.click("#next")
    page.wait_for_selector("#instructions:not([hidden])")
    page.close()
    assert errors == []


def test_2d_arena_at_360_px_and_questionnaire_and_admin_accessibility(browser, make_server):
    server = make_server(StudyConfig(pace=200.0, seed=7, trials=1, practice_trials=1))
    errors: list[str] = []
    page = open_2d(browser, server, (360, 740), errors)
    page.click("#agree")
    for field, value in DEMOGRAPHICS.items():
        page.select_option(f"#demo-{field}", value)
    page.click("#demo-submit")
    page.click("#start")
    page.wait_for_selector("#station-4")
    scene = in_view(page, "#scene")
    assert scene["left"] >= 0 and scene["right"] <= 360 and scene["docW"] <= 360, scene
    page.screenshot(path=str(ARTIFACTS / "study-2d-360x740.png"))
    page.click("#station-0")
    page.wait_for_selector("#next:not([hidden])")
    page.click("#next")
    page.click("#start")  # case 1's single trial, then its questionnaire
    page.wait_for_selector("#station-1:not([disabled])")
    page.click("#station-1")
    page.wait_for_selector("#next:not([hidden])")
    page.click("#next")
    page.wait_for_selector("#questionnaire:not([hidden]) #q-form fieldset")
    bad = axe_violations(page)
    assert not bad, describe(bad)
    page.close()
    admin = browser.new_page(viewport={"width": 1280, "height": 720})
    admin.goto(f"{server.http}/admin.html")
    admin.wait_for_selector("#create")
    bad = axe_violations(admin)
    assert not bad, describe(bad)
    admin.close()
    assert errors == []


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
def test_3d_status_board_inside_the_view(browser, make_server, size):
    server = make_server(StudyConfig(pace=50.0, seed=7, trials=2, practice_trials=1))
    errors: list[str] = []
    page = browser.new_page(viewport={"width": size[0], "height": size[1]})
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.set_default_timeout(20_000)
    page.goto(f"{server.http}/study3d.html?key={participant(server, f'g{size[0]}')}")
    page.wait_for_selector("#consent-agree")
    bad = axe_violations(page)
    assert not bad, describe(bad)
    page.click("#consent-agree")
    for field, value in DEMOGRAPHICS.items():
        page.select_option(f"#demo-{field}", value)
    page.click("#demo-submit")
    page.click("#start")
    page.wait_for_function("window.study3d.state && window.study3d.frames > 5")
    # the board's corners, projected with the page's own camera, fall inside the canvas
    board = page.evaluate("window.study3d.boardRect()")
    assert board["inside"], board
    view = in_view(page, "#view")
    assert view["right"] <= size[0] and view["docW"] <= size[0], view
    bad = axe_violations(page)
    assert not bad, describe(bad)
    page.screenshot(path=str(ARTIFACTS / f"study-3d-{size[0]}x{size[1]}.png"))
    # the practice's one trial, by a click on station A's panel in the view; then the end of the session
    page.wait_for_function("window.study3d.state && !window.study3d.state.busy")
    page.locator("#view").scroll_into_view_if_needed()  # (a phone scrolls down to the view)
    x, y = page.evaluate("window.study3d.project(window.study3d.panelInfo().find(p => p.id === 0).centre)")
    page.mouse.click(x, y)
    page.wait_for_function("window.study3d.state && window.study3d.state.done", timeout=30_000)
    page.wait_for_selector("#next:not([hidden])")
    if size[0] >= 1000:
        assert page.evaluate("scrollY") == 0 and in_view(page, "#view")["inside"]  # nothing scrolled, all in view
    for sel in ("#status", "#next"):
        where = in_view(page, sel)
        assert where["inside"], (sel, where)
    assert "session complete" in page.inner_text("#status")
    page.wait_for_function("window.study3d.boardRect() && window.study3d.boardRect().inside")
    page.screenshot(path=str(ARTIFACTS / f"study-3d-end-{size[0]}x{size[1]}.png"))
    page.close()
    assert errors == []
