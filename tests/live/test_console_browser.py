"""The supervisor console under a running simulation, as an operator uses it (Playwright + Debian chromium):
the page updates in place, so a normal click, the keyboard focus and a hover survive ten updates a second; its
panels keep their size and place while the run changes; the map and the tools used on it fit one 1280×720 screen;
every control works from the keyboard; axe-core finds no serious or critical problem; there is a favicon.

Waits are on conditions with generous limits (the CI machine has two loaded cores); the one fixed wait is the
~90 ms a person holds the mouse button, which is what is being tested."""

from __future__ import annotations

import time
import urllib.request
from contextlib import contextmanager
from pathlib import Path

import pytest

from a11y import axe_violations, describe
from mrsched.live.app import LiveRun
from mrsched.rosbridge.auth import TokenGuard
from mrsched.rosbridge.hub import Hub
from mrsched.rosbridge.server import ServerThread, create_app
from mrsched.sim import SimConfig
from servertools import require_tool

pytestmark = pytest.mark.browser

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
TOKEN = "console-test-token"
ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts"
READY = "window.supervisor && window.supervisor.map && window.supervisor.drops && window.supervisor.metrics"


@pytest.fixture(scope="module")
def browser():
    require_tool(CHROMIUM, "Debian chromium")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


@contextmanager
def console(browser, *, speed: float, paused: bool = False, tasks: int = 200, scheduler: str = "fcfs",
            width: int = 1280, height: int = 720):
    """A live paper-scenario run and the console open on it: (page, run, server, page errors, 4xx/5xx answers)."""
    hub = Hub()
    run = LiveRun(hub, SimConfig(scheduler=scheduler, tasks=tasks, seed=0), TokenGuard(TOKEN), speed=speed,
                  paused=paused)
    srv = ServerThread(create_app(hub, on_startup=[lambda: run.install().start()]), hub).start()
    page = browser.new_page(viewport={"width": width, "height": height})
    errors: list[str] = []
    failed: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("response", lambda r: r.status >= 400 and failed.append(f"{r.status} {r.url}"))
    try:
        page.goto(f"{srv.http_url}/supervisor.html#token={TOKEN}")
        page.wait_for_function(READY, timeout=20_000)
        yield page, run, srv, errors, failed
    finally:
        page.close()
        srv.stop()
        run.stop()


def messages(page) -> int:
    return page.evaluate("window.supervisor.messages")


def wait_messages(page, n: int, timeout: float = 30_000) -> None:
    """Until the page has taken ``n`` more robot states from the server."""
    page.wait_for_function(f"window.supervisor.messages >= {messages(page) + n}", timeout=timeout)


def test_a_normal_click_on_a_held_task_lands_while_the_run_streams(browser):
    with console(browser, speed=20) as (page, run, _srv, errors, _failed):
        run.hold_arrivals(3600)  # every arriving task waits for the operator: the "held" links grow
        page.wait_for_function("document.querySelectorAll('#held-tasks a[data-task]').length >= 3", timeout=60_000)
        landed, start = 0, messages(page)
        for i in range(10):
            page.fill("#assign-task", "")
            link = page.locator("#held-tasks a[data-task]").nth(i % 3)
            task = link.get_attribute("data-task")
            box = link.bounding_box()
            page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
            page.mouse.down()
            page.wait_for_timeout(90)  # a person's press, not a wait for the page
            page.mouse.up()
            if page.input_value("#assign-task") == task:
                landed += 1
        assert landed == 10, f"{landed} of 10 presses landed"
        assert messages(page) - start >= 10  # the run streamed meanwhile
        assert page.evaluate("window.supervisor.metrics.status") == "running"
        assert errors == []


def _serve_next_target(page):
    """(drop, robot) of the robot at the back of the longest queue at a drop point, or None."""
    return page.evaluate("""() => { let best = null;
        for (const d of window.supervisor.drops.drops)
            if (d.queue.length >= 2 && (!best || d.queue.length > best.n))
                best = {drop: d.id, robot: d.queue[d.queue.length - 1].robot, n: d.queue.length};
        return best && [best.drop, best.robot]; }""")


def test_focus_and_hover_stay_on_serve_next_while_the_queue_updates(browser):
    with console(browser, speed=50) as (page, run, _srv, errors, _failed):
        for _attempt in range(6):
            run.set_speed(50)  # fast until queues form, then slowly: the robot at the back stays a few seconds
            page.wait_for_function("window.supervisor.drops.drops.some(d => d.queue.length >= 2)", timeout=120_000)
            run.set_speed(2)
            page.wait_for_function("window.supervisor.metrics.speed === 2", timeout=10_000)
            target = _serve_next_target(page)
            if target is None:
                continue
            drop, robot = target
            sel = f"#drop-{drop} button.pin[data-robot='{robot}']"
            page.focus(sel)
            page.hover(sel)
            start, t0 = messages(page), time.monotonic()
            lost = None
            while time.monotonic() - t0 < 3.5:
                state = page.evaluate(f"""() => {{ const b = document.querySelector("{sel}");
                    const waiting = window.supervisor.drops.drops[{drop}].queue.some(w => w.robot === {robot});
                    return {{focused: !!b && document.activeElement === b, hover: !!b && b.matches(':hover'),
                             waiting}}; }}""")
                if not state["waiting"]:
                    lost = "served"  # the robot left the queue: its button went with it; try another
                    break
                assert state["focused"], "the focused 'serve next' button lost the focus to an update"
                assert state["hover"], "the hovered 'serve next' button lost the hover to an update"
                page.wait_for_timeout(100)
            if lost is None:
                assert messages(page) - start >= 10, "fewer than 10 updates in 3.5 s: the test proved nothing"
                break
        else:
            pytest.fail("no robot stayed 3.5 s at the back of a queue in six tries")
        # and the focused button still works: Enter pins its robot
        page.keyboard.press("Enter")
        page.wait_for_function(f"document.querySelector(\"[data-testid='drop-{drop}-pending']\")"
                               f".textContent.includes('pin M{robot + 1}') || window.supervisor.overrides"
                               f".applied.some(e => e.drop === {drop} && e.robot === {robot})", timeout=10_000)
        assert errors == []


PANELS = """() => [...document.querySelectorAll('.panel, #map, button:not(.pin), select, input')]
    .map(e => { const r = e.getBoundingClientRect();
        return (e.id || e.dataset.testid || e.textContent.trim().slice(0, 12) || e.tagName) + ':' +
            [r.x, r.y, r.width, r.height].map(Math.round).join(','); })"""


def test_panels_keep_their_size_and_place_at_50x(browser):
    with console(browser, speed=50) as (page, _run, _srv, errors, _failed):
        wait_messages(page, 20)  # queues have formed
        first = page.evaluate(PANELS)
        assert len(first) > 40
        t0, samples = time.monotonic(), 0
        start = messages(page)
        while time.monotonic() - t0 < 4:
            now = page.evaluate(PANELS)
            moved = [f"{a} -> {b}" for a, b in zip(first, now, strict=True) if a != b]
            assert not moved, f"moved while the run went on: {moved[:6]}"
            samples += 1
            page.wait_for_timeout(150)
        assert samples >= 10 and messages(page) - start >= 10
        # the buttons one aims at are "stable" for Playwright's own check (a normal click, no force)
        page.click("#close-drop")
        page.wait_for_function("window.supervisor.faults.closed_drops.length === 1", timeout=10_000)
        page.click("#open-drop")
        page.wait_for_function("window.supervisor.faults.closed_drops.length === 0", timeout=10_000)
        assert errors == []


def _tab_until(page, target: str, limit: int = 120) -> list[str]:
    """Press Tab until the element matching ``target`` has the focus; the ids/tags focused on the way."""
    seen = []
    for _ in range(limit):
        page.keyboard.press("Tab")
        now = page.evaluate("""() => { const a = document.activeElement; if (a === document.body || !a) return 'BODY';
            return a.id || a.dataset.testid || a.tagName + ':' + a.textContent; }""")
        seen.append(now)
        assert now != "BODY", f"Tab landed on the page body after {seen[-4:]}"
        if page.evaluate(f"document.activeElement.matches({target!r})"):
            style = page.evaluate("getComputedStyle(document.activeElement).outlineStyle")
            assert style not in ("none", ""), f"no visible focus on {now}"
            return seen
    raise AssertionError(f"{target} never got the focus by Tab: {seen[-8:]}")


def test_drop_point_overrides_from_the_keyboard_alone(browser):
    with console(browser, speed=5) as (page, _run, _srv, errors, _failed):
        wait_messages(page, 5)
        page.focus("#who")  # start in the header, as after loading the page and pressing Tab
        seen = _tab_until(page, "[data-testid='drop-1-pin-robot']")
        assert "speed" in seen  # the way passed the speed slider without falling to the body
        page.keyboard.type("M7")
        page.keyboard.press("Enter")
        pending = "document.querySelector(\"[data-testid='drop-1-pending']\").textContent"
        page.wait_for_function(f"{pending}.includes('pin M7') || window.supervisor.overrides.applied"
                               ".some(e => e.drop === 1 && e.robot === 6)", timeout=10_000)
        _tab_until(page, "[data-testid='drop-1-order']")
        page.keyboard.type("5,1")
        page.keyboard.press("Tab")
        assert page.evaluate("document.activeElement.dataset.testid") == "drop-1-order-k"
        page.keyboard.type("3")
        page.keyboard.press("Enter")
        page.wait_for_function(f"{pending}.includes('order Ψ5 ≻ Ψ1')", timeout=10_000)
        _tab_until(page, "#drop-1 form button[type=button]")  # "clear"
        page.keyboard.press("Enter")
        page.wait_for_function(f"!{pending}.includes('order')", timeout=10_000)
        assert errors == []


def test_map_and_fault_tools_share_one_1280x720_screen(browser):
    with console(browser, speed=1, paused=True) as (page, run, _srv, errors, failed):
        fit = page.evaluate("""() => { const inside = (id) => { const r = document.getElementById(id)
                .getBoundingClientRect(); return r.top >= 0 && r.left >= 0 && r.bottom <= innerHeight &&
                r.right <= innerWidth && r.width > 0; };
            return {scroll: [document.documentElement.scrollWidth, document.documentElement.scrollHeight],
                    ids: Object.fromEntries(['map', 'drag-tool', 'cells-text', 'fault-robot', 'break-robot',
                        'repair-robot', 'fault-drop', 'close-drop', 'open-drop', 'move-task-btn', 'pause',
                        'resume', 'speed', 'cmd-msg'].map(id => [id, inside(id)]))}; }""")
        assert fit["scroll"] == [1280, 720], fit  # the page itself does not scroll
        assert all(fit["ids"].values()), fit["ids"]
        # block two cells by dragging on the map, with no scrolling between picking the tool and the drag
        page.check("input[name=drag][value=block]")
        cell = page.evaluate("document.getElementById('map').width") / run.sim.grid.width
        box = page.locator("#map").bounding_box()
        page.mouse.move(box["x"] + 12.5 * cell, box["y"] + 8.5 * cell)
        page.mouse.down()
        page.mouse.move(box["x"] + 12.5 * cell, box["y"] + 9.5 * cell, steps=4)
        page.mouse.up()
        page.wait_for_function("window.supervisor.faults.blocked_cells.length === 2", timeout=10_000)
        assert sorted(page.evaluate("window.supervisor.faults.blocked_cells")) == [[12, 8], [12, 9]]
        # and unblock one of them from the keyboard (typed cells)
        page.fill("#cells-text", "12,9")
        page.focus("#unblock-cells")
        page.keyboard.press("Enter")
        page.wait_for_function("window.supervisor.faults.blocked_cells.length === 1", timeout=10_000)
        # the fault record follows: the freed cell's record ends, the still-blocked cell has an open one
        page.wait_for_function("window.supervisor.faults.log.length === 2", timeout=10_000)
        log = page.evaluate("window.supervisor.faults.log")
        assert [(e["cells"], e["end_s"] is None) for e in log] == [([[12, 9]], False), ([[12, 8]], True)], log
        assert page.locator("#fault-log li.open").count() == 1
        assert "1 cell)" in page.text_content("#fault-log li.open")
        # a command that changes nothing says so, and is not logged as a command
        commands = page.evaluate("window.supervisor.overrides.commands_total")
        assert commands >= 2  # the block and the unblock were logged
        page.keyboard.press("Enter")  # unblock 12,9 again
        page.wait_for_function("document.getElementById('cmd-msg').textContent.includes('no change')",
                               timeout=10_000)
        assert page.get_attribute("#cmd-msg", "class") == "msg same"  # not shown as done
        page.wait_for_timeout(300)  # (a logged command would reach the page with the next tick)
        assert page.evaluate("window.supervisor.overrides.commands_total") == commands
        ARTIFACTS.mkdir(exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "console-1280x720.png"))
        assert errors == [] and failed == []


def test_console_has_no_serious_accessibility_problem_and_a_favicon(browser):
    with console(browser, speed=20) as (page, run, srv, errors, failed):
        page.wait_for_function("document.querySelectorAll('button.pin').length >= 1", timeout=120_000)
        bad = axe_violations(page)  # with robots waiting at the drop points
        assert not bad, describe(bad)
        run.hold_arrivals(3600)
        page.wait_for_function("document.querySelectorAll('#held-tasks a').length >= 1", timeout=120_000)
        bad = axe_violations(page)  # and with tasks held for the operator
        assert not bad, describe(bad)
        assert page.evaluate("document.querySelectorAll('input:not([type=radio]), select').length") >= 9
        unlabelled = page.evaluate("""() => [...document.querySelectorAll('input, select')]
            .filter(e => !(e.labels && e.labels.length) && !e.getAttribute('aria-label')).map(e => e.id)""")
        assert unlabelled == []
        with urllib.request.urlopen(f"{srv.http_url}/favicon.ico", timeout=10) as r:
            assert r.status == 200 and r.read(4) == b"\x00\x00\x01\x00"  # an .ico file
        icon = page.evaluate("document.querySelector('link[rel=icon]').href")
        with urllib.request.urlopen(icon, timeout=10) as r:
            assert r.status == 200 and b"<svg" in r.read()
        assert errors == [] and failed == []
        # the read-only 3-D view of the same run, and the index page
        for name in ("warehouse3d.html", "index.html"):
            page.goto(f"{srv.http_url}/{name}")
            page.wait_for_load_state("load")
            bad = axe_violations(page)
            assert not bad, f"{name}: {describe(bad)}"
        assert failed == []
