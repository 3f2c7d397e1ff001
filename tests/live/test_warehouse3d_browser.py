"""The supervisor's warehouse in the 3-D view (warehouse3d.html) on a live run, in headless chromium with WebGL
through SwiftShader: the map's shelves, drop points and bays are drawn where the page projects them, the robots
move and are drawn in their group's colour, faults the operator injects show, and the page only subscribes (it
sends no command)."""

from __future__ import annotations

import json

import pytest

from mrsched.live.app import LiveRun
from mrsched.rosbridge.auth import TokenGuard
from mrsched.rosbridge.client import RosbridgeClient
from mrsched.rosbridge.hub import Hub
from mrsched.rosbridge.server import ServerThread, create_app
from mrsched.sim import SimConfig
from servertools import ARTIFACTS, require_tool
from webgl_tools import FAKE_WEBXR, GL_ARGS, patch, png_rgb

pytestmark = pytest.mark.browser

TOKEN = "warehouse3d-test-token"
GROUP_COLOURS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf"]


def rgb(hex_: str) -> tuple[int, int, int]:
    return int(hex_[1:3], 16), int(hex_[3:5], 16), int(hex_[5:7], 16)


def near_hue(c, hex_: str) -> bool:
    """The pixel is the colour, lit or shaded: the same channel proportions within a tolerance."""
    want = rgb(hex_)
    s, t = sum(c) or 1, sum(want)
    return all(abs(a / s - b / t) < 0.08 for a, b in zip(c, want, strict=True)) and 0.35 < s / t < 1.4


@pytest.fixture
def live():
    require_tool("/usr/bin/chromium", "Debian chromium")
    hub = Hub()
    run = LiveRun(hub, SimConfig(scheduler="fcfs", tasks=40, seed=2), TokenGuard(TOKEN), speed=20)
    srv = ServerThread(create_app(hub, on_startup=[lambda: run.install().start()]), hub).start()
    yield srv, run
    srv.stop()
    run.stop()


def test_warehouse3d_renders_a_live_run(live):
    srv, run = live
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path="/usr/bin/chromium", args=GL_ARGS, headless=True)
        try:
            page = browser.new_page(viewport={"width": 1100, "height": 950})
            errors: list[str] = []
            sent: list[dict] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("websocket", lambda ws: ws.on("framesent", lambda f: sent.append(json.loads(f))))
            page.set_default_timeout(15_000)
            page.goto(f"{srv.http_url}/warehouse3d.html")
            page.wait_for_function("window.warehouse3d.scene && window.warehouse3d.messages > 2 && "
                                   "window.warehouse3d.frames > 3")
            pos = "JSON.stringify(window.warehouse3d.robots.map(r => [r.x, r.y]))"
            first = page.evaluate(pos)
            page.wait_for_function(f"{pos} !== {json.dumps(first)}")  # robots move
            frames = page.evaluate("window.warehouse3d.frames")
            page.wait_for_function(f"window.warehouse3d.frames > {frames + 5}")  # and are drawn
            # pause the run (as the operator would, from the console) so the screenshot holds still
            with RosbridgeClient(srv.url) as c:
                c.call("/mrsched/pause", {"token": TOKEN})
            page.wait_for_function("window.warehouse3d.metrics && window.warehouse3d.metrics.status === 'paused'")
            page.wait_for_timeout(1500)  # the last robot moves ease out
            ARTIFACTS.mkdir(exist_ok=True)
            png = page.screenshot(path=str(ARTIFACTS / "warehouse3d.png"))
            img = png_rgb(png)
            m = page.evaluate("window.warehouse3d.map")
            def proj(x, y, h):
                return page.evaluate(f"window.warehouse3d.projectCell({x}, {y}, {h})")

            # shelves: their group's colour, on top (0.7 cells high); drop bases dark (1 cell); bays yellow
            checked = 0
            for p in m["pickups"]:
                for x, y in p["shelf"][1:-1]:  # inner shelf cells: not behind a label
                    c = patch(img, *proj(x, y, 0.7), 1)
                    assert near_hue(c, GROUP_COLOURS[p["id"] % 8]), (p["name"], x, y, c)
                    checked += 1
            assert checked >= len(m["pickups"])
            for d in m["drops"]:
                c = patch(img, *proj(*d["base"][-1], 1.0), 1)
                assert max(c) < 90, (d["name"], c)
                bays = [patch(img, *proj(x, y, 0.0), 1) for x, y in d["bay"]]
                assert sum(b[0] > 180 and b[1] > 160 and b[2] < 170 for b in bays) >= len(bays) // 2, (d["name"], bays)
            # robots: most are their group's colour where the page draws them (a few may hide behind a shelf)
            robots = page.evaluate("window.warehouse3d.robots")
            seen = 0
            for r in robots:
                x, y = page.evaluate(f"window.warehouse3d.projectRobot({r['id']})")
                seen += near_hue(patch(img, x, y, 1), GROUP_COLOURS[r["group"] % 8])
            assert seen >= 0.7 * len(robots), (seen, len(robots))

            # faults, injected by the operator: the page shows a broken robot, a blocked cell, a closed drop point
            free = next((x, y) for y, row in enumerate(m["rows"]) for x, ch in enumerate(row)
                        if ch == "." and y == m["height"] // 2 and x > m["width"] // 2
                        and all([x, y] not in d["bay"] for d in m["drops"]))
            victim = robots[0]["id"]
            with RosbridgeClient(srv.url) as c:
                c.call("/mrsched/fault/break_robot", {"token": TOKEN, "robot": victim})
                c.call("/mrsched/fault/block_cells", {"token": TOKEN, "cells": [list(free)]})
                c.call("/mrsched/fault/close_drop", {"token": TOKEN, "drop": 1})
            page.wait_for_function(f"(f => f && f.broken.includes({victim}) && f.blocked_cells.length === 1 && "
                                   "f.closed_drops.includes(1))(window.warehouse3d.faults)")
            page.wait_for_timeout(300)
            img = png_rgb(page.screenshot(path=str(ARTIFACTS / "warehouse3d-faults.png")))
            red = lambda c: c[0] > 150 and c[0] > c[1] + 70 and c[0] > c[2] + 70  # noqa: E731
            assert red(patch(img, *proj(*free, 0.3), 1)), patch(img, *proj(*free, 0.3), 1)
            x, y = page.evaluate(f"window.warehouse3d.projectRobot({victim})")
            assert not near_hue(patch(img, x, y, 1), GROUP_COLOURS[robots[0]["group"] % 8])  # greyed
            texts = page.evaluate("window.warehouse3d.scene.items(0).filter(i => i.billboard).length")
            assert texts > 0 and page.evaluate(
                "[...window.warehouse3d.scene.labels.cache.keys()].some(k => k.includes('closed'))")
            assert errors == []
        finally:
            browser.close()
    ops = {f["op"] for f in sent}
    assert ops == {"subscribe"}, ops  # read-only
    assert {f["topic"] for f in sent} == {"/mrsched/map", "/mrsched/robots", "/mrsched/drops", "/mrsched/faults",
                                          "/mrsched/metrics"}


def test_warehouse3d_in_a_fake_vr_session(live):
    """Enter VR (the test double of navigator.xr offers only immersive-vr here): both eyes show the shelves."""
    srv, _ = live
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path="/usr/bin/chromium", args=GL_ARGS, headless=True)
        try:
            page = browser.new_page(viewport={"width": 1000, "height": 800})
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.set_default_timeout(15_000)
            page.add_init_script(path=str(FAKE_WEBXR))
            page.add_init_script(script="window.__xrTest.supported = ['immersive-vr'];")
            page.goto(f"{srv.http_url}/warehouse3d.html")
            page.wait_for_function("window.warehouse3d.scene && "
                                   "document.getElementById('xr').textContent === 'Enter VR'")
            page.click("#xr")
            page.wait_for_function("window.warehouse3d.xr.session && window.__xrTest.frames > 3")
            ARTIFACTS.mkdir(exist_ok=True)
            img = png_rgb(page.screenshot(path=str(ARTIFACTS / "warehouse3d-vr.png")))
            m = page.evaluate("window.warehouse3d.map")
            p = m["pickups"][0]
            x, y = p["shelf"][len(p["shelf"]) // 2]
            for eye in (0, 1):
                px, py = page.evaluate(f"window.__xrTest.project(window.warehouse3d.scene.world({x}, {y}, "
                                       f"0.7 * window.warehouse3d.scene.cell), {eye})")
                assert near_hue(patch(img, px, py, 1), GROUP_COLOURS[p["id"] % 8]), (eye, patch(img, px, py, 1))
            assert errors == []
        finally:
            browser.close()
