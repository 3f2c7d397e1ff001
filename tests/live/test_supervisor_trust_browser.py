"""Supervisor console details a new user trips over (issue 14), in a real browser: ``serve robot M99`` says
``no robot M99 (M1–M20)`` and the layout holds; the map has a legend for its colours and rings; a transfer's
progress bar never covers the drop point's name."""

from __future__ import annotations

import pytest

from mrsched.live.app import LiveRun
from mrsched.rosbridge.auth import TokenGuard
from mrsched.rosbridge.hub import Hub
from mrsched.rosbridge.server import ServerThread, create_app
from mrsched.sim import SimConfig
from servertools import require_tool

pytestmark = pytest.mark.browser

CHROMIUM = "/usr/bin/chromium"
TOKEN = "trust-test-token"


@pytest.fixture
def page():
    require_tool(CHROMIUM, "Debian chromium")
    from playwright.sync_api import sync_playwright

    hub = Hub()
    run = LiveRun(hub, SimConfig(scheduler="fcfs", tasks=20, seed=1), TokenGuard(TOKEN), speed=1, paused=True)
    srv = ServerThread(create_app(hub, on_startup=[lambda: run.install().start()]), hub).start()
    try:
        with sync_playwright() as pw:
            b = pw.chromium.launch(executable_path=CHROMIUM, args=["--headless", "--no-sandbox", "--disable-gpu"])
            pg = b.new_page(viewport={"width": 1400, "height": 950})
            pg.goto(f"{srv.http_url}/supervisor.html#token={TOKEN}")
            pg.wait_for_function("window.supervisor && window.supervisor.map && window.supervisor.drops",
                                 timeout=15_000)
            yield pg
            b.close()
    finally:
        srv.stop()
        run.stop()


def _layout_holds(pg) -> None:
    box = pg.evaluate("""() => { const r = (id) => document.getElementById(id).getBoundingClientRect();
        return {left: r('left').width, map: r('map').width, right: r('right').right, vw: innerWidth,
                scroll: document.documentElement.scrollWidth}; }""")
    assert box["right"] <= box["vw"] and box["scroll"] <= box["vw"], box  # the right column stays in view
    assert box["left"] <= box["map"] + 4, box  # the map column is as wide as the map, not as the message


def test_serve_an_unknown_robot_names_it_and_the_layout_holds(page):
    page.fill("[data-testid=drop-0-pin-robot]", "M99")
    page.locator("#drop-0 .row button", has_text="next").click()
    assert page.text_content("#cmd-msg") == "no robot M99 (M1–M20)"
    _layout_holds(page)
    page.evaluate("say('override/pin: ' + 'a long reason from the server '.repeat(12), false)")
    _layout_holds(page)


def test_the_map_has_a_legend_for_cells_and_rings(page):
    text = page.text_content("#legend")
    for item in ("wall or shelf", "floor", "loading cells", "parking", "waiting bay", "fixed-base robot",
                 "drop point down", "blocked cell", "waiting in a bay", "being served", "broken"):
        assert item in text, item
    assert "Ψ1: M1 M2 M3 M4" in text  # the groups stay in it


def test_the_transfer_bar_leaves_the_drop_name_clear(page):
    # Draw D1 as if its transfer were nearly done, with the run paused, and look at the pixels of D1's name cell.
    found = page.evaluate("""() => {
        const S = window.supervisor, d0 = S.drops.drops[0];
        const saved = S.drops;
        S.drops = {...saved, drops: [{...d0, down: false, serving: {robot: 0, group: 0, task: 0, progress: 0.99}},
                                     ...saved.drops.slice(1)]};
        S.robots = [];
        drawMap();
        const ctx = document.getElementById('map').getContext('2d');
        const [bx, by] = d0.base[0], n = d0.base.length;
        const count = (x, y, w, h) => { const px = ctx.getImageData(x, y, w, h).data; let k = 0;
            for (let i = 0; i < px.length; i += 4) if (px[i] === 0x1f && px[i + 1] === 0x77 && px[i + 2] === 0xb4) k++;
            return k; };
        const c = cell;
        const out = {name: count(bx * c, by * c, c - 1, c - 1), bar: count(bx * c, by * c, c - 1, n * c - 1)};
        S.drops = saved;
        return out;
    }""")
    assert found["bar"] > 0, found  # the bar is drawn (group Ψ1's colour) ...
    assert found["name"] == 0, found  # ... but not over the cell that carries "D1"
