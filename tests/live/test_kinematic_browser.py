"""A kinematic run in the supervisor console (Playwright + Debian chromium): the robots come with their continuous
pose (``continuous``, ``px``, ``py``, ``theta`` on /mrsched/robots) and the page draws a robot that is between two
cells between them — its disc covers the point it stands on, and neither of the two cells' centres."""

from __future__ import annotations

import math
import time

import pytest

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
TOKEN = "kinematic-test-token"
BETWEEN = """() => (window.supervisor.robots || []).filter(r => r.continuous &&
    (Math.abs(r.px - Math.round(r.px)) > 0.2 || Math.abs(r.py - Math.round(r.py)) > 0.2))"""
PIXEL = """([x, y]) => { const c = document.getElementById('map'), m = window.supervisor.map;
    const k = c.width / m.width, d = c.getContext('2d').getImageData(Math.floor(x * k + k / 2),
    Math.floor(y * k + k / 2), 1, 1).data; return [d[0], d[1], d[2]]; }"""


def _rgb(hex_: str) -> list[int]:
    return [int(hex_[i:i + 2], 16) for i in (1, 3, 5)]


def test_a_kinematic_robot_is_drawn_between_cells():
    require_tool(CHROMIUM, "Debian chromium")
    from playwright.sync_api import sync_playwright

    hub = Hub()
    run = LiveRun(hub, SimConfig(scheduler="fcfs", tasks=20, seed=1, executor="kinematic"), TokenGuard(TOKEN),
                  speed=5)
    srv = ServerThread(create_app(hub, on_startup=[lambda: run.install().start()]), hub).start()
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
            try:
                page = browser.new_page(viewport={"width": 1400, "height": 950})
                errors: list[str] = []
                page.on("pageerror", lambda e: errors.append(str(e)))
                page.goto(f"{srv.http_url}/supervisor.html?token={TOKEN}")
                page.wait_for_function("window.supervisor && window.supervisor.map && window.supervisor.messages > 2",
                                       timeout=15_000)
                assert page.evaluate("window.supervisor.robots.every(r => r.continuous)")
                for _ in range(30):  # pause at a moment when some robot is between two cells
                    page.wait_for_function(f"({BETWEEN})().length > 0", timeout=30_000)
                    page.click("#pause")
                    page.wait_for_function("window.supervisor.metrics.status === 'paused'", timeout=5_000)
                    time.sleep(1.5)  # the paused state reaches the page and the last moves ease out
                    between = page.evaluate(f"({BETWEEN})()")
                    if between:
                        break
                    page.click("#resume")
                else:
                    pytest.fail("never paused with a robot between cells")
                r = between[0]
                drawn = page.evaluate(f"window.supervisor.anim.cur.get({r['id']})")
                assert drawn == pytest.approx([r["px"], r["py"]])  # drawn at the pose, not at its cell
                group = _rgb(page.evaluate(f"GROUP_COLOURS[{r['group']} % GROUP_COLOURS.length]"))
                back = (r["px"] - 0.3 * math.cos(r["theta"]), r["py"] - 0.3 * math.sin(r["theta"]))  # off the tick
                assert page.evaluate(PIXEL, list(back)) == group
                ux, uy = round(math.cos(r["theta"])), round(math.sin(r["theta"]))  # it drives along a grid axis
                behind = (math.floor(r["px"] + 1e-9) if ux > 0 else math.ceil(r["px"] - 1e-9) if ux < 0 else r["px"],
                          math.floor(r["py"] + 1e-9) if uy > 0 else math.ceil(r["py"] - 1e-9) if uy < 0 else r["py"])
                for cx, cy in (behind, (behind[0] + ux, behind[1] + uy)):  # the two cells it is between
                    if ux or uy:
                        assert page.evaluate(PIXEL, [cx, cy]) != group, (cx, cy)
                assert errors == []
            finally:
                browser.close()
    finally:
        srv.stop()
        run.stop()


def test_the_3d_view_places_a_kinematic_robot_at_its_pose_with_its_heading():
    require_tool(CHROMIUM, "Debian chromium")
    from playwright.sync_api import sync_playwright

    from webgl_tools import GL_ARGS

    hub = Hub()
    run = LiveRun(hub, SimConfig(scheduler="fcfs", tasks=20, seed=1, executor="kinematic"), TokenGuard(TOKEN),
                  speed=5)
    srv = ServerThread(create_app(hub, on_startup=[lambda: run.install().start()]), hub).start()
    between = """() => { const sc = window.warehouse3d.scene; if (!sc) return null;
        for (const [id, m] of sc.robots) if (m.theta !== null && (Math.abs(m.to[0] - Math.round(m.to[0])) > 0.2 ||
            Math.abs(m.to[1] - Math.round(m.to[1])) > 0.2))
          return [m.to, m.theta, window.warehouse3d.robots.find(r => r.id === id)];
        return null; }"""  # the scene and its last message, at once
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=GL_ARGS, headless=True)
            try:
                page = browser.new_page(viewport={"width": 1100, "height": 950})
                errors: list[str] = []
                page.on("pageerror", lambda e: errors.append(str(e)))
                page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
                page.goto(f"{srv.http_url}/warehouse3d.html")
                # the value the wait saw: evaluating again could find the robot arrived in its cell (a race)
                to, theta, r = page.wait_for_function(f"({between})()", timeout=60_000).json_value()
                assert r["continuous"] and to == pytest.approx([r["px"], r["py"]])
                assert theta == pytest.approx(r["theta"])
                frames = page.evaluate("window.warehouse3d.frames")
                page.wait_for_function(f"window.warehouse3d.frames > {frames + 3}", timeout=15_000)  # and drawn
                assert errors == []
            finally:
                browser.close()
    finally:
        srv.stop()
        run.stop()
