"""The supervisor console in a real browser (Playwright + Debian chromium): robots move, "serve robot X next"
takes effect at that drop point's next service, and the override lands in the saved run."""

from __future__ import annotations

import json
import time
from pathlib import Path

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
TOKEN = "supervisor-test-token"
ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts"


def wait_for(pred, timeout: float, what: str, step: float = 0.05):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = pred()
        if v:
            return v
        time.sleep(step)
    raise AssertionError(f"timed out waiting for {what}")


@pytest.fixture
def browser():
    require_tool(CHROMIUM, "Debian chromium")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


def test_page_shows_moving_robots_and_pin_takes_effect_and_is_saved(browser, tmp_path):
    hub = Hub()
    out = tmp_path / "run"
    run = LiveRun(hub, SimConfig(scheduler="fcfs", tasks=20, seed=1), TokenGuard(TOKEN), speed=100, run_out=out)
    srv = ServerThread(create_app(hub, on_startup=[lambda: run.install().start()]), hub).start()
    try:
        page = browser.new_page(viewport={"width": 1400, "height": 950})
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(f"{srv.http_url}/supervisor.html?token={TOKEN}")
        page.wait_for_function("window.supervisor && window.supervisor.map && window.supervisor.messages > 2",
                               timeout=10_000)
        pos = "JSON.stringify(window.supervisor.robots.map(r => [r.x, r.y]))"
        first = page.evaluate(pos)
        page.wait_for_function(f"{pos} !== {json.dumps(first)}", timeout=10_000)  # robots move
        frames = page.evaluate("window.supervisor.frames")
        page.wait_for_function(f"window.supervisor.frames > {frames + 5}", timeout=5_000)  # and are drawn

        # Find a drop point that is serving with at least two robots waiting; pause there (page button).
        find = """() => { const d = window.supervisor.drops; if (!d) return null;
            for (const x of d.drops) if (x.serving && x.queue.length >= 2) return x.id; return null; }"""
        for _ in range(40):
            wait_for(lambda: page.evaluate(find) is not None, 20, "a drop point with a queue of two")
            page.click("#pause")
            page.wait_for_function("window.supervisor.metrics.status === 'paused'", timeout=5_000)
            time.sleep(0.3)  # let the paused state reach the page
            j = page.evaluate(find)
            if j is not None:
                break
            page.click("#resume")
        else:
            pytest.fail("never paused with a queue of two at a busy drop point")
        drop = page.evaluate(f"window.supervisor.drops.drops[{j}]")
        served_before = drop["serving"]["robot"]
        fcfs_choice = drop["queue"][0]["robot"]
        pinned = drop["queue"][-1]["robot"]  # the latest arrival: FCFS would serve it last
        assert pinned != fcfs_choice
        page.click(f"#drop-{j} button.pin[data-robot='{pinned}']")
        page.wait_for_function(
            f"document.querySelector(\"[data-testid='drop-{j}-pending']\").textContent.includes('pin M{pinned + 1}')",
            timeout=5_000)
        # the reply line can reach the page after the state that shows the pin ("override/pin: ok" holds "pin: ok")
        page.wait_for_function("document.getElementById('cmd-msg').textContent.includes('pin: ok')", timeout=5_000)
        other = (j + 1) % 3  # and a priority order at another drop point, typed into the page
        page.fill(f"[data-testid='drop-{other}-order']", "5,1")
        page.fill(f"[data-testid='drop-{other}-order-k']", "2")
        page.click(f"#drop-{other} button:has-text('set')")
        pending = f"document.querySelector(\"[data-testid='drop-{other}-pending']\").textContent"
        page.wait_for_function(f"{pending}.includes('order Ψ5 ≻ Ψ1 (2)')", timeout=5_000)
        page.click("#resume")
        next_served = wait_for(
            lambda: (lambda s: s is not None and s["robot"] != served_before and s["robot"])(
                page.evaluate(f"window.supervisor.drops.drops[{j}].serving")) or None,
            30, "the next service at the drop point", step=0.02)
        assert next_served == pinned  # the pin decided the very next service, not FCFS
        page.wait_for_function("document.querySelector('#override-log li.overrode') !== null", timeout=5_000)
        ARTIFACTS.mkdir(exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "supervisor.png"), full_page=True)

        run.set_speed(1000)
        assert run.join(30), "the run did not finish"
        page.wait_for_function("window.supervisor.metrics.status === 'finished'", timeout=5_000)
        assert errors == []
    finally:
        srv.stop()
        run.stop()
    applied = json.loads((out / "overrides.json").read_text())
    pins = [e for e in applied if e["what"] == "pin"]
    assert [(e["drop"], e["robot"], e["overrode"]) for e in pins] == [(j, pinned, True)]
    assert pins[0]["base_robot"] == fcfs_choice and pins[0]["who"].startswith("operator@")
    orders = [e for e in applied if e["what"] == "order"]
    assert len(orders) <= 2 and all(e["drop"] == other and e["group"] in (4, 0) for e in orders)
    commands = json.loads((out / "commands.json").read_text())
    assert [c["what"] for c in commands][-5:] == ["pause", "pin", "order", "resume", "speed"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["overrides"] == len(applied) and summary["tasks_done"] == 20
    rows = (out / "tasks.csv").read_text().splitlines()
    task = pins[0]["task"]
    row = dict(zip(rows[0].split(","), rows[1 + task].split(","), strict=True))
    assert row["robot"] == str(pinned) and float(row["transfer_start_s"]) == pins[0]["t"]
