"""The operator's fault commands from the supervisor page (Playwright + Debian chromium): breaking a robot that has
a queued task re-auctions the task to another robot of its group; a queued task moved to another robot of its
group; cells blocked by dragging over the map; the fault, the reallocation and the move land in the saved run."""

from __future__ import annotations

import csv
import io
import json

import pytest
from test_live_browser import ARGS, CHROMIUM, TOKEN, wait_for

from mrsched.live.app import LiveRun
from mrsched.rosbridge.auth import TokenGuard
from mrsched.rosbridge.hub import Hub
from mrsched.rosbridge.server import ServerThread, create_app
from mrsched.sim import SimConfig
from servertools import require_tool

pytestmark = pytest.mark.browser


@pytest.fixture
def browser():
    require_tool(CHROMIUM, "Debian chromium")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


def test_operator_breaks_a_robot_with_a_queued_task_from_the_page(browser, tmp_path):
    hub = Hub()
    out = tmp_path / "run"
    run = LiveRun(hub, SimConfig(scheduler="fcfs", tasks=30, seed=1), TokenGuard(TOKEN), speed=40, run_out=out)
    srv = ServerThread(create_app(hub, on_startup=[lambda: run.install().start()]), hub).start()
    try:
        page = browser.new_page(viewport={"width": 1400, "height": 1100})
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(f"{srv.http_url}/supervisor.html#token={TOKEN}")
        page.wait_for_function("window.supervisor && window.supervisor.map && window.supervisor.faults",
                               timeout=10_000)
        queued = """() => { const r = window.supervisor.robots.find(r => r.queue.length > 0 && !r.broken);
                            return r ? r.id : null; }"""
        for _ in range(40):
            wait_for(lambda: page.evaluate(queued) is not None, 30, "a robot with a queued task")
            page.click("#pause")
            page.wait_for_function("window.supervisor.metrics.status === 'paused'", timeout=5_000)
            page.wait_for_timeout(300)  # the paused state reaches the page
            robot = page.evaluate(queued)
            if robot is not None:
                break
            page.click("#resume")
        else:
            pytest.fail("never paused with a queued task")
        tasks = page.evaluate(f"window.supervisor.robots[{robot}].queue")
        group = run.sim.fleet.group[robot]
        page.select_option("#fault-robot", str(robot))
        page.click("#break-robot")
        page.wait_for_function(f"window.supervisor.faults.broken.includes({robot})", timeout=5_000)
        page.wait_for_function(f"window.supervisor.robots[{robot}].broken && "
                               f"window.supervisor.robots[{robot}].queue.length === 0", timeout=5_000)
        _wait_reply(page, "fault/break_robot: ok")
        assert f"robot M{robot + 1}" in page.text_content("#fault-log")
        for k in tasks:  # re-auctioned, to a working robot of the same group
            owner = page.evaluate(f"window.supervisor.robots.find(r => r.queue.includes({k}) || r.task === {k}).id")
            assert owner != robot and run.sim.fleet.group[owner] == group

        # Move a queued task to another working robot of its group from the page (the run is still paused).
        pick = """() => { const S = window.supervisor;
            for (const o of S.robots) for (const k of o.queue) {
              const t = S.robots.find(r => r.group === o.group && r.id !== o.id && !r.broken);
              if (t) return [k, o.id, t.id]; }
            return null; }"""
        moved, src, dst = page.evaluate(pick)
        page.select_option("#move-task", str(moved))
        page.select_option("#move-robot", str(dst))
        page.click("#move-task-btn")
        page.wait_for_function(f"window.supervisor.robots[{dst}].queue.includes({moved}) && "
                               f"!window.supervisor.robots[{src}].queue.includes({moved})", timeout=5_000)
        _wait_reply(page, "fault/move_task: ok")

        # Block two cells of the aisle x = 12 by dragging over the map, then see them drawn and known to the run.
        cell = page.evaluate("document.getElementById('map').width") / run.sim.grid.width

        def drag(mode: str) -> None:  # over cells (12, 8) and (12, 9); the box after any scrolling
            page.check(f"input[name=drag][value={mode}]")
            page.locator("#map").scroll_into_view_if_needed()
            box = page.locator("#map").bounding_box()
            page.mouse.move(box["x"] + 12.5 * cell, box["y"] + 8.5 * cell)
            page.mouse.down()
            page.mouse.move(box["x"] + 12.5 * cell, box["y"] + 9.5 * cell, steps=4)
            page.mouse.up()

        drag("block")
        page.wait_for_function("window.supervisor.faults.blocked_cells.length === 2", timeout=5_000)
        assert sorted(page.evaluate("window.supervisor.faults.blocked_cells")) == [[12, 8], [12, 9]]
        page.click("#resume")
        page.wait_for_timeout(500)
        drag("unblock")
        page.wait_for_function("window.supervisor.faults.blocked_cells.length === 0", timeout=5_000)
        page.click("#repair-robot")
        page.wait_for_function("window.supervisor.faults.broken.length === 0", timeout=5_000)
        run.set_speed(1000)
        assert run.join(60), "the run did not finish"
        page.wait_for_function("window.supervisor.metrics.status === 'finished'", timeout=5_000)
        assert errors == []
    finally:
        srv.stop()
        run.stop()
    faults = json.loads((out / "faults.json").read_text())
    assert [(f["kind"], f["source"]) for f in faults] == [("robot", "operator"), ("cell", "operator")]
    assert faults[0]["target"] == f"M{robot + 1}" and faults[0]["end_s"] is not None
    assert faults[1]["cells"] == [[12, 8], [12, 9]]
    rows = {int(r["id"]): r for r in csv.DictReader(io.StringIO((out / "tasks.csv").read_text()))}
    for k in tasks:
        assert rows[k]["reallocations"] == str(1 + (k == moved)) and int(rows[k]["robot"]) != robot
    assert int(rows[moved]["robot"]) == dst and int(rows[moved]["reallocations"]) >= 1
    commands = json.loads((out / "commands.json").read_text())
    brk = next(c for c in commands if c["what"] == "break_robot")
    assert brk["target"] == robot and {e["task"] for e in brk["reallocated"]} >= set(tasks)
    mv = next(c for c in commands if c["what"] == "move_task")
    assert (mv["task"], mv["robot"], mv["from"]) == (moved, dst, src)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["robot_faults"] == 1 and summary["reallocations"] >= len(tasks) and summary["tasks_lost"] == 0


def _wait_reply(page, text: str) -> None:
    """Wait for the command's reply line: it can reach the page after the state that shows the command's effect."""
    page.wait_for_function(f"document.getElementById('cmd-msg').textContent.includes({text!r})", timeout=5_000)
