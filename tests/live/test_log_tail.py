"""The live /mrsched/overrides and /mrsched/faults messages carry the latest log entries and the totals, not the
whole history: they go out at every tick, so a long session would otherwise send more and more."""

from __future__ import annotations

from mrsched.live import messages
from mrsched.sim import SimConfig, Simulation


def _command(i: int) -> dict:
    return {"t": float(i), "what": "pin", "drop": 0, "robot": i % 3, "who": "op"}


def _applied(i: int) -> dict:
    return {"t": float(i), "who": "op", "what": "pin", "drop": 0, "robot": 1, "task": i, "group": 0,
            "base_robot": 2, "base_task": i, "overrode": True}


def test_overrides_message_holds_the_latest_entries_and_the_totals():
    n = messages.LOG_TAIL + 70
    msg = messages.overrides_msg(5.0, [_applied(i) for i in range(n)], [_command(i) for i in range(n)], [], [],
                                 {"hold_s": 0.0, "assigned": {}})
    assert (msg["applied_total"], msg["commands_total"], msg["assigned_total"]) == (n, n, 0)
    assert len(msg["applied"]) == len(msg["commands"]) == messages.LOG_TAIL
    assert msg["commands"][-1]["t"] == n - 1 and msg["commands"][0]["t"] == n - messages.LOG_TAIL
    short = messages.overrides_msg(5.0, [_applied(0)], [_command(0)], [], [], {})
    assert short["applied_total"] == 1 and len(short["applied"]) == 1


def test_faults_message_holds_the_latest_faults_and_the_total():
    sim = Simulation(SimConfig(scenario="paper", planner="astar", scheduler="fcfs", tasks=2, seed=0))
    log = [{"t_s": float(i), "end_s": float(i + 1), "kind": "robot", "target": "M1", "source": "random"}
           for i in range(messages.LOG_TAIL * 3)]
    msg = messages.faults_msg(sim.grid, sim.view(), log)
    assert msg["log_total"] == len(log) and len(msg["log"]) == messages.LOG_TAIL
    assert msg["log"][-1]["t_s"] == len(log) - 1

