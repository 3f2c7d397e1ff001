"""Operator fault commands over rosbridge: break/repair a robot, close/open a drop point, block/unblock cells,
move a queued task; each needs the token, is logged like the overrides, saved, and replays byte-identically."""

from __future__ import annotations

import json
import time

import pytest

from mrsched.rosbridge.client import RosbridgeClient, RosbridgeError
from mrsched.sim import SimConfig, tasks_csv
from mrsched.sim.replay import replay
from servertools import TOKEN


def test_operator_faults_over_rosbridge_are_logged_saved_and_replayed(live_run):
    run, srv = live_run(SimConfig(scheduler="darts", tasks=30, seed=1), speed=50, paused=True)
    with RosbridgeClient(srv.url) as c:
        with pytest.raises(RosbridgeError, match="token"):
            c.call("/mrsched/fault/break_robot", {"robot": 3})
        c.call("/mrsched/resume", {"token": TOKEN})
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and not any(rv.queue for rv in run.sim.view().robots):
            time.sleep(0.02)
        c.call("/mrsched/pause", {"token": TOKEN})
        busy = max(run.sim.view().robots, key=lambda r: len(r.queue))
        assert busy.queue, "a robot should have queued tasks by now"
        queued = list(busy.queue)
        c.call("/mrsched/fault/break_robot", {"token": TOKEN, "robot": busy.id, "who": "op"})
        assert c.call("/mrsched/fault/close_drop", {"token": TOKEN, "drop": 2})["changed"] is True
        again = c.call("/mrsched/fault/close_drop", {"token": TOKEN, "drop": 2})  # already closed: no change
        assert again["changed"] is False and "changed nothing" in again["note"]
        c.call("/mrsched/fault/block_cells", {"token": TOKEN, "cells": [[12, 8], [12, 9]]})
        for bad, field in (({"drop": 7}, "drop"), ({"cells": [[0, 0]]}, "wall"), ({"cells": [[99, 1]]}, "off")):
            svc = "/mrsched/fault/close_drop" if "drop" in bad else "/mrsched/fault/block_cells"
            with pytest.raises(RosbridgeError, match=field):
                c.call(svc, {"token": TOKEN, **bad})
        view = run.sim.view()
        assert view.robots[busy.id].broken and view.drops[2].down and len(view.blocked_cells) == 2
        for k in queued:
            rec = run.sim.records[k]
            assert rec.robot != busy.id and run.sim.fleet.group[rec.robot] == busy.group
        # Move a queued task to another robot of its group (and a robot of another group is refused).
        owner = next((rv for rv in run.sim.view().robots if rv.queue and not rv.broken), None)
        moved = None
        if owner is not None:
            moved = owner.queue[-1]
            mates = [o for o in run.sim.fleet.group_robots[owner.group] if o != owner.id]
            stranger = next(o for o in range(run.sim.n) if run.sim.fleet.group[o] != owner.group)
            with pytest.raises(RosbridgeError, match="not in group"):
                c.call("/mrsched/fault/move_task", {"token": TOKEN, "task": moved, "robot": stranger})
            c.call("/mrsched/fault/move_task", {"token": TOKEN, "task": moved, "robot": mates[0]})
            assert moved in run.sim.view().robots[mates[0]].queue
        c.call("/mrsched/resume", {"token": TOKEN})
        time.sleep(0.3)
        c.call("/mrsched/fault/repair_robot", {"token": TOKEN, "robot": busy.id})
        c.call("/mrsched/fault/open_drop", {"token": TOKEN, "drop": 2})
        c.call("/mrsched/fault/unblock_cells", {"token": TOKEN, "cells": [[12, 8], [12, 9]]})
        assert run.join(60)
    out = run.saved_to
    faults = json.loads((out / "faults.json").read_text())
    assert [f["kind"] for f in faults] == ["robot", "drop", "cell"]
    assert faults[0]["source"] == "operator" and faults[0]["who"].startswith("op@")
    commands = json.loads((out / "commands.json").read_text())
    whats = [c["what"] for c in commands]
    assert whats[:2] == ["resume", "pause"] and "break_robot" in whats and "unblock_cells" in whats
    assert whats.count("close_drop") == 1  # the second close changed nothing and is not logged
    brk = next(c for c in commands if c["what"] == "break_robot")
    assert {r["task"] for r in brk["reallocated"]} >= set(queued)  # what the system did with its tasks
    rows = (out / "tasks.csv").read_text().splitlines()
    assert rows[0].endswith(",reallocations") and any(not r.endswith(",0") for r in rows[1:])
    if moved is not None:
        assert any(c["what"] == "move_task" and c["task"] == moved for c in commands)
    again = replay(out)
    assert tasks_csv(again.records) == (out / "tasks.csv").read_text()
