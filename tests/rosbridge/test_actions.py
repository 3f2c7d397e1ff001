"""ROS 2 actions over rosbridge: the /mrsched/run action driven by roslibpy's ActionClient, and the raw ops
(a client-advertised action, feedback, result, cancel, disconnects)."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time

import pytest

from mrsched.live.run_action import install_run_action
from mrsched.rosbridge.auth import TokenGuard
from servertools import TOKEN

VARYING = ("wall_s", "planner_time_s")  # wall-clock measurements, not results


def _cli_summary(*args: str) -> dict:
    out = subprocess.run([sys.executable, "-m", "mrsched", "run", "--format", "json", *args],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def _strip(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in VARYING}


@pytest.fixture
def ros(server):
    import roslibpy

    install_run_action(server.hub, TokenGuard(TOKEN))  # as mrsched serve does: goals need the operator token
    client = roslibpy.Ros(host="127.0.0.1", port=server.port)
    client.run(timeout=10)
    yield roslibpy, client
    client.close()


def _send(roslibpy, client, goal: dict, token: str | None = TOKEN):
    action = roslibpy.ActionClient(client, "/mrsched/run", "mrsched_msgs/action/Run")
    if token is not None:
        goal = {**goal, "token": token}
    feedback, results, errors = [], [], []
    done = threading.Event()

    def on_result(r):
        results.append(r)
        done.set()

    def on_error(e):
        errors.append(e)
        done.set()

    gid = action.send_goal(roslibpy.Goal(goal), on_result, feedback.append, on_error)
    return action, gid, feedback, results, errors, done


def test_run_goal_gives_feedback_and_the_summary_of_mrsched_run(ros, hub_log):
    roslibpy, client = ros
    goal = {"scenario": "paper", "planner": "astar", "scheduler": "darts", "tasks": 25, "seed": 3}
    _, _, feedback, results, errors, done = _send(roslibpy, client, goal)
    assert done.wait(120), "no result"
    assert errors == [] and len(results) == 1
    res = results[0]
    assert res["status"] == roslibpy.core.GoalStatus.SUCCEEDED
    values = res["values"]
    assert values["finished"] is True and values["tasks_done"] == 25
    summary = json.loads(values["summary_json"])
    cli = _cli_summary("--scenario", "paper", "--planner", "astar", "--scheduler", "darts", "--tasks", "25",
                       "--seed", "3")
    assert _strip(summary) == _strip(cli)
    assert values["dapi"] == pytest.approx(cli["dapi"]) and values["sim_time_s"] == cli["sim_time_s"]
    assert feedback, "feedback arrived"
    dones = [f["done"] for f in feedback]
    assert dones == sorted(dones) and feedback[-1]["done"] == 25 and feedback[-1]["progress"] == 1.0
    assert all(f["total"] == 25 for f in feedback)
    assert any("started" in r.getMessage() for r in hub_log.records)
    assert not any(TOKEN in r.getMessage() for r in hub_log.records), "the token is never logged"


def test_cancelling_stops_the_run(ros, server):
    roslibpy, client = ros
    action, gid, feedback, results, errors, done = _send(
        roslibpy, client, {"scenario": "paper", "tasks": 3000, "seed": 1})
    deadline = time.monotonic() + 30
    while not feedback and time.monotonic() < deadline:
        time.sleep(0.02)
    assert feedback, "the run started"
    action.cancel_goal(gid)
    t0 = time.monotonic()
    assert done.wait(30) and time.monotonic() - t0 < 10
    res = results[0]
    assert res["status"] == roslibpy.core.GoalStatus.CANCELED
    assert res["values"]["finished"] is False and res["values"]["tasks_done"] < 3000
    # the worker is free again: a new goal runs to its end
    _, _, _, results2, errors2, done2 = _send(roslibpy, client, {"tasks": 5, "seed": 2})
    assert done2.wait(60) and errors2 == []
    assert results2[0]["values"]["finished"] is True and results2[0]["values"]["tasks_done"] == 5


@pytest.mark.parametrize("goal, words", [
    ({"scenario": "/etc/passwd"}, "goal.scenario"),
    ({"tasks": -3}, "goal.tasks"),
    ({"planner": "dijkstra"}, "dijkstra"),
    ({"scheduler": "lifo"}, "lifo"),
    ({"speed": 3}, "unknown field"),
])
def test_bad_goals_are_aborted_with_one_line(ros, goal, words):
    roslibpy, client = ros
    _, _, _, results, errors, done = _send(roslibpy, client, goal)
    assert done.wait(30)
    assert results == [] and len(errors) == 1
    err = errors[0]
    assert err["status"] == roslibpy.core.GoalStatus.ABORTED
    assert words in err["values"] and "\n" not in err["values"]


@pytest.mark.parametrize("token, words", [(None, "operator token required (field 'token')"),
                                          ("guess", "invalid operator token"), (7, "invalid operator token")])
def test_a_run_goal_without_the_operator_token_is_aborted_before_it_runs(ros, token, words):
    roslibpy, client = ros
    goal = {"tasks": 5} if token is None else {"tasks": 5, "token": token}
    _, _, feedback, results, errors, done = _send(roslibpy, client, goal, token=None)
    assert done.wait(30)
    assert results == [] and feedback == [] and len(errors) == 1
    assert errors[0]["status"] == roslibpy.core.GoalStatus.ABORTED and errors[0]["values"] == words


def test_client_advertised_action_relays_goal_feedback_result_and_cancel(raw):
    server_side, caller = raw(), raw()
    server_side.send({"op": "advertise_action", "action": "fib", "type": "example_interfaces/action/Fibonacci"})
    server_side.call("/rosapi/get_time")
    assert "/fib" in caller.call("/rosapi/action_servers")["values"]["action_servers"]
    caller.send({"op": "send_action_goal", "id": "g1", "action": "/fib",
                 "action_type": "example_interfaces/Fibonacci", "args": {"order": 3}, "feedback": True})
    fwd = server_side.expect(lambda m: m.get("op") == "send_action_goal")
    assert fwd["action"] == "fib" and fwd["args"] == {"order": 3} and fwd["id"] != "g1"
    server_side.send({"op": "action_feedback", "id": fwd["id"], "action": "fib", "values": {"partial": [0, 1]}})
    fb = caller.expect(lambda m: m.get("op") == "action_feedback")
    assert fb == {"op": "action_feedback", "id": "g1", "action": "/fib", "values": {"partial": [0, 1]}}
    server_side.send({"op": "action_result", "id": fwd["id"], "action": "fib", "values": {"sequence": [0, 1, 1]},
                      "status": 4, "result": True})
    res = caller.expect(lambda m: m.get("op") == "action_result")
    assert res == {"op": "action_result", "id": "g1", "action": "/fib", "values": {"sequence": [0, 1, 1]},
                   "status": 4, "result": True}
    # cancel: forwarded to the action server with its own goal id; its answer goes back to the caller
    caller.send({"op": "send_action_goal", "id": "g2", "action": "fib", "args": {"order": 9}})
    fwd2 = server_side.expect(lambda m: m.get("op") == "send_action_goal")
    caller.send({"op": "cancel_action_goal", "id": "g2", "action": "fib"})
    cancel = server_side.expect(lambda m: m.get("op") == "cancel_action_goal")
    assert cancel["id"] == fwd2["id"] and cancel["action"] == "fib"
    server_side.send({"op": "action_result", "id": fwd2["id"], "action": "fib", "values": {"sequence": []},
                      "status": 5, "result": True})
    assert caller.expect(lambda m: m.get("op") == "action_result")["status"] == 5
    # the action server goes away: its pending goal is aborted, the action is gone
    caller.send({"op": "send_action_goal", "id": "g3", "action": "fib", "args": {}})
    server_side.expect(lambda m: m.get("op") == "send_action_goal")
    server_side.close()
    res = caller.expect(lambda m: m.get("op") == "action_result" and m.get("id") == "g3")
    assert res["result"] is False and res["status"] == 6 and "disconnected" in res["values"]
    caller.send({"op": "send_action_goal", "id": "g4", "action": "fib", "args": {}})
    res = caller.expect(lambda m: m.get("id") == "g4")
    assert res["result"] is False and "unknown action" in res["values"]


def test_action_ops_from_strangers_are_refused(raw, hub_log):
    a, b = raw(), raw()
    a.send({"op": "advertise_action", "action": "/mine", "type": "x/action/Y"})
    a.call("/rosapi/get_time")
    b.send({"op": "action_result", "id": "goal:/mine:1", "action": "/mine", "values": {}, "status": 4})
    b.send({"op": "unadvertise_action", "action": "/mine"})
    b.send({"op": "cancel_action_goal", "id": "nope", "action": "/mine"})
    assert b.call("/rosapi/get_time")["result"]
    assert sum("unknown goal id" in e or "not advertised by this client" in e or "no goal" in e
               for e in hub_log.errors()) == 3
    assert "/mine" in b.call("/rosapi/action_servers", cid="2")["values"]["action_servers"]


def test_server_shutdown_stops_a_running_goal(tmp_path):
    from mrsched.rosbridge.hub import Hub
    from mrsched.rosbridge.server import ServerThread, create_app
    from servertools import RawClient

    hub = Hub()
    install_run_action(hub)
    srv = ServerThread(create_app(hub, static_dir=False), hub).start()
    c = RawClient(srv.url)
    c.send({"op": "send_action_goal", "id": "long", "action": "/mrsched/run", "args": {"tasks": 5000}})
    c.expect(lambda m: m.get("op") == "action_feedback", timeout=30)
    t0 = time.monotonic()
    srv.stop(timeout=20)
    assert not srv.thread.is_alive() and time.monotonic() - t0 < 10
