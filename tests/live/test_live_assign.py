"""Hand assignment of arriving tasks (tasks/override.py): held arrivals, the assign command in the simulator and
over rosbridge, one-line refusals, the log in overrides.json and a byte-identical replay."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest

from mrsched.errors import InputError
from mrsched.live.app import LiveRun
from mrsched.rosbridge.auth import TokenGuard
from mrsched.rosbridge.client import RosbridgeClient, RosbridgeError
from mrsched.rosbridge.hub import Hub
from mrsched.rosbridge.server import ServerThread, create_app
from mrsched.sim import SimConfig, Simulation, tasks_csv
from mrsched.sim.replay import replay, run_with_commands
from mrsched.tasks.override import OverrideAllocator
from mrsched.world.builtin import load_scenario
from servertools import TOKEN


def _supervised(cfg: SimConfig) -> Simulation:
    return Simulation(cfg, wrap_allocator=OverrideAllocator)


def _until(sim: Simulation, cond, limit: int = 3000) -> None:
    for _ in range(limit):
        if cond():
            return
        assert sim.step()
    raise AssertionError("condition never met")


def test_without_commands_the_wrapper_changes_nothing():
    cfg = SimConfig(scheduler="darts", tasks=15, seed=2, allocator="demand")
    assert tasks_csv(_supervised(cfg).run().records) == tasks_csv(Simulation(cfg).run().records)


def test_held_and_queued_tasks_are_assigned_by_hand_logged_and_replayed():
    busy = load_scenario("paper", {"task.arrival_rate_per_s": 0.2})  # queues form behind the current tasks
    cfg = SimConfig(scenario=busy, scheduler="fcfs", tasks=25, seed=4)
    sim = _supervised(cfg)
    sim.hold_arrivals(40)
    commands = [{"t": 0.0, "what": "hold_arrivals", "seconds": 40}]
    _until(sim, lambda: bool(sim.book.held))
    task = sim.book.held[0]
    assert sim.records[task.id].robot == -1 and sim.tasks_lost() == 0  # held, not lost
    mates = sim.fleet.group_robots[task.pickup]
    robot = mates[-1]
    stranger = next(r for r in range(sim.n) if sim.fleet.group[r] != task.pickup)
    with pytest.raises(InputError) as e:
        sim.assign(task.id, stranger)
    assert "\n" not in str(e.value) and f"robot M{stranger + 1} is in group" in str(e.value)
    with pytest.raises(InputError, match="not released yet"):
        sim.assign(len(sim.tasks) - 1, robot)
    with pytest.raises(InputError, match=r"no robot M99 \(M1–M20\)"):
        sim.assign(task.id, 98)
    sim.assign(task.id, robot, who="op")
    commands.append({"t": float(sim.t), "what": "assign", "task": task.id, "robot": robot, "who": "op"})
    sim.step()
    assert sim.records[task.id].robot == robot and task.id not in {h.id for h in sim.book.held}
    # A task queued behind another one: moved to a mate by hand, logged with the allocator's choice.
    _until(sim, lambda: any(len(q) > 0 and sim.fleet.cur_task[r] >= 0 for r, q in enumerate(sim.fleet.queue)))
    owner = next(r for r, q in enumerate(sim.fleet.queue) if q and sim.fleet.cur_task[r] >= 0)
    k = sim.fleet.queue[owner][-1]
    mate = next(r for r in sim.fleet.group_robots[sim.fleet.group[owner]] if r != owner)
    sim.assign(k, mate, who="op")
    commands.append({"t": float(sim.t), "what": "assign", "task": k, "robot": mate, "who": "op"})
    assert k in sim.fleet.queue[mate] and sim.records[k].robot == mate
    started = sim.fleet.cur_task[owner]
    with pytest.raises(InputError, match="only a released task not yet started"):
        sim.assign(started, mate)
    sim.hold_arrivals(0)
    commands.append({"t": float(sim.t), "what": "hold_arrivals", "seconds": 0})
    res = sim.run()
    log = [e for e in res.overrides if e["what"] == "assign"]
    assert [(e["task"], e["robot"], e["from"]) for e in log] == [(task.id, robot, -1), (k, mate, owner)]
    assert log[1]["base_robot"] == owner and log[1]["overrode"] and all(e["who"] == "op" for e in log)
    assert res.summary["tasks_done"] == 25 and res.summary["tasks_lost"] == 0
    again = _supervised(cfg)
    assert tasks_csv(run_with_commands(again, commands).records) == tasks_csv(res.records)


def test_assign_over_rosbridge_is_saved_and_replays_byte_identical(live_run):
    run, srv = live_run(SimConfig(scheduler="darts", tasks=20, seed=1), speed=50, paused=True)
    sim = run.sim
    with RosbridgeClient(srv.url) as c:
        with pytest.raises(RosbridgeError, match="token"):
            c.call("/mrsched/override/hold_arrivals", {"seconds": 60})
        with pytest.raises(RosbridgeError, match="hold must be"):
            c.call("/mrsched/override/hold_arrivals", {"token": TOKEN, "seconds": -1})
        c.call("/mrsched/override/hold_arrivals", {"token": TOKEN, "seconds": 60, "who": "op"})
        c.call("/mrsched/resume", {"token": TOKEN})
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and not sim.book.held:
            time.sleep(0.01)
        c.call("/mrsched/pause", {"token": TOKEN})
        task = sim.book.held[0]
        robot = sim.fleet.group_robots[task.pickup][-1]
        stranger = next(r for r in range(sim.n) if sim.fleet.group[r] != task.pickup)
        with pytest.raises(RosbridgeError) as e:
            c.call("/mrsched/override/assign", {"token": TOKEN, "task": task.id, "robot": stranger})
        assert "is in group" in str(e.value) and "\n" not in str(e.value)
        got = c.call("/mrsched/override/assign", {"token": TOKEN, "task": task.id, "robot": robot, "who": "op"})
        assert got["ok"] and got["robot"] == robot and got["previous"] == -1
        c.call("/mrsched/override/hold_arrivals", {"token": TOKEN, "seconds": 0})
        c.call("/mrsched/resume", {"token": TOKEN})
        assert run.join(60)
    assert sim.records[task.id].robot == robot
    out = run.saved_to
    applied = json.loads((out / "overrides.json").read_text())
    entry = next(e for e in applied if e["what"] == "assign")
    assert entry["task"] == task.id and entry["robot"] == robot and entry["from"] == -1
    assert entry["who"].startswith("op@") and "base_robot" in entry and "overrode" in entry
    commands = json.loads((out / "commands.json").read_text())
    assert [c["what"] for c in commands if c["what"] in ("assign", "hold_arrivals")] == \
        ["hold_arrivals", "assign", "hold_arrivals"]
    again = replay(out)
    assert tasks_csv(again.records) == (out / "tasks.csv").read_text()
    assert [e for e in again.overrides if e["what"] == "assign"][0]["robot"] == robot
    cli = subprocess.run([sys.executable, "-m", "mrsched", "run", "--replay", str(out), "--out", str(out / "re")],
                         capture_output=True, text=True, timeout=120)
    assert cli.returncode == 0, cli.stderr
    assert (out / "re" / "tasks.csv").read_text() == (out / "tasks.csv").read_text()
    assert any(e["what"] == "assign" for e in json.loads((out / "re" / "overrides.json").read_text()))


@pytest.mark.browser
def test_supervisor_page_holds_arrivals_and_assigns_a_held_task(tmp_path):
    """In the page: hold arrivals, click a held task, type a robot, press assign; the task goes to that robot."""
    from test_live_browser import ARGS, CHROMIUM, wait_for

    from servertools import require_tool

    require_tool(CHROMIUM, "Debian chromium")
    from playwright.sync_api import sync_playwright

    hub = Hub()
    run = LiveRun(hub, SimConfig(scheduler="fcfs", tasks=15, seed=2), TokenGuard(TOKEN), speed=20,
                  run_out=tmp_path / "run")
    srv = ServerThread(create_app(hub, on_startup=[lambda: run.install().start()]), hub).start()
    try:
        with sync_playwright() as pw:
            b = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
            page = b.new_page(viewport={"width": 1400, "height": 950})
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(f"{srv.http_url}/supervisor.html#token={TOKEN}")
            page.wait_for_function("window.supervisor && window.supervisor.map", timeout=10_000)
            page.fill("#hold-s", "120")
            page.click("#hold-btn")
            wait_for(lambda: run.allocation.hold_s == 120, 5, "the hold to be set")
            page.wait_for_selector("#held-tasks a", timeout=20_000)
            page.click("#pause")
            wait_for(lambda: run.paused, 5, "the pause")
            page.click("#held-tasks a")
            page.wait_for_function("document.getElementById('assign-task').value !== ''", timeout=5_000)
            k = int(page.input_value("#assign-task"))
            task = run.sim.tasks[k]
            robot = run.sim.fleet.group_robots[task.pickup][-1]
            page.fill("#assign-robot", f"M{robot + 1}")
            page.click("#assign-btn")
            page.wait_for_function("document.getElementById('cmd-msg').textContent.includes('override/assign: ok')",
                                   timeout=5_000)
            page.fill("#hold-s", "0")
            page.click("#hold-btn")
            page.click("#resume")
            wait_for(lambda: run.sim.records[k].robot == robot, 10, "the assignment to apply")
            page.wait_for_function(f"document.getElementById('override-log').textContent.includes('task {k} → "
                                   f"M{robot + 1}')", timeout=10_000)
            assert not errors, errors
            b.close()
    finally:
        run.stop()
        srv.stop()
