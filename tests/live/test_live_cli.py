"""`mrsched serve --scenario ...` hosts a live run: the process keeps serving while it runs, then saves it."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time

from mrsched.rosbridge.client import RosbridgeClient, RosbridgeError
from servertools import RawClient


def test_serve_hosts_a_live_run_and_saves_it(tmp_path):
    out = tmp_path / "live"
    cmd = [sys.executable, "-m", "mrsched", "serve", "--port", "0", "--db", str(tmp_path / "s.sqlite"),
           "--token", "tok", "--scenario", "paper", "--scheduler", "darts", "--tasks", "10", "--seed", "1",
           "--speed", "50", "--paused", "--run-out", str(out), "--log-level", "warning"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        lines = []
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and not any("operator token" in x for x in lines):
            lines.append(proc.stdout.readline())
        text = "".join(lines)
        assert "supervisor.html" in text, text
        url = re.search(r"rosbridge v2 at (ws://\S+)", text).group(1)
        with RosbridgeClient(url) as c:
            metrics = []
            c.subscribe("/mrsched/metrics", metrics.append)
            time.sleep(0.5)
            assert metrics[-1]["status"] == "paused" and metrics[-1]["t"] == 0
            assert c.call("/rosapi/topics")["topics"]  # the study side keeps serving too
            try:
                c.call("/mrsched/resume", {})
                raise AssertionError("resume without the token was accepted")
            except RosbridgeError as e:
                assert "token" in str(e)
            raw = RawClient(url)  # the /mrsched/run action starts compute: serve wants the token for it too
            raw.send({"op": "send_action_goal", "id": "g", "action": "/mrsched/run", "args": {"tasks": 3}})
            res = raw.expect(lambda m: m.get("op") == "action_result")
            assert (res["status"], res["result"]) == (6, False)
            assert res["values"] == "operator token required (field 'token')"
            raw.close()
            c.call("/mrsched/override/set_order", {"token": "tok", "drop": 0, "kappa": [0, 4], "services": 0})
            c.call("/mrsched/resume", {"token": "tok"})
            c.call("/mrsched/set_speed", {"token": "tok", "speed": 1000})
            deadline = time.monotonic() + 20
            while metrics[-1]["status"] != "finished" and time.monotonic() < deadline:
                time.sleep(0.05)
            assert metrics[-1]["status"] == "finished" and metrics[-1]["saved_to"] == str(out)
            assert c.call("/rosapi/topics")["topics"]  # still serving after the run ended
    finally:
        proc.terminate()
        proc.wait(10)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["tasks_done"] == 10 and summary["scheduler"] == "override(darts)" and summary["live"]
    applied = json.loads((out / "overrides.json").read_text())
    assert applied and all(e["what"] == "order" and e["drop"] == 0 for e in applied)
    assert [c["what"] for c in json.loads((out / "commands.json").read_text())] == ["order", "resume", "speed"]
