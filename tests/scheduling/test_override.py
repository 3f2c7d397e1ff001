"""The human-override wrapper: pins, priority orders, clearing, the log and thread safety (docs/design.md §5, §8)."""

from __future__ import annotations

import json
import threading

import numpy as np
import pytest
from helpers_sched import paper_context, waiting

from mrsched.errors import InputError
from mrsched.scheduling import FCFSScheduler, OverrideScheduler, make_scheduler


def wrapped(base=None):
    ctx = paper_context()
    s = OverrideScheduler(base or FCFSScheduler())
    s.reset(ctx, np.random.default_rng(0))
    return s, ctx


def test_no_commands_delegates_and_logs_nothing():
    s, ctx = wrapped()
    assert s.choose(0, waiting(ctx, (5, 2.0), (0, 1.0)), 3.0).robot == 0
    assert s.log == []


def test_pin_serves_the_robot_next_and_logs_the_base_choice():
    s, ctx = wrapped()
    s.pin(0, 16, who="alice", t=2.5)
    assert s.choose(0, waiting(ctx, (0, 1.0), (16, 2.0)), 3.0).robot == 16
    (entry,) = s.log
    assert entry == {
        "t": 3.0,
        "who": "alice",
        "what": "pin",
        "drop": 0,
        "robot": 16,
        "task": 116,
        "group": 4,
        "base_robot": 0,
        "base_task": 100,
        "overrode": True,
        "commanded_t": 2.5,
    }
    json.dumps(s.log)
    # applied once: the next service is the base scheduler's again
    assert s.choose(0, waiting(ctx, (0, 1.0), (17, 2.0)), 60.0).robot == 0
    assert len(s.log) == 1


def test_pin_waits_until_the_robot_is_at_that_drop_point():
    s, ctx = wrapped()
    s.pin(1, 16)
    assert s.choose(0, waiting(ctx, (0, 1.0), (16, 2.0)), 3.0).robot == 0  # other drop point
    assert s.choose(1, waiting(ctx, (0, 1.0)), 4.0).robot == 0  # robot not waiting yet
    assert s.pending(1)["pins"] == [16]
    assert s.choose(1, waiting(ctx, (0, 1.0), (16, 5.0)), 6.0).robot == 16
    assert s.pending(1)["pins"] == []
    assert [e["what"] for e in s.log] == ["pin"]


def test_pin_agreeing_with_the_base_is_logged_as_not_overriding():
    s, ctx = wrapped()
    s.pin(0, 0)
    s.choose(0, waiting(ctx, (0, 1.0), (16, 2.0)), 3.0)
    assert s.log[0]["overrode"] is False and s.log[0]["base_robot"] == 0


def test_several_pins_apply_in_the_order_given():
    s, ctx = wrapped()
    s.pin(0, 17)
    s.pin(0, 9)
    q = waiting(ctx, (0, 1.0), (9, 2.0), (17, 3.0))
    assert s.choose(0, q, 4.0).robot == 17
    assert s.choose(0, [w for w in q if w.robot != 17], 60.0).robot == 9


def test_set_order_for_k_services_then_back_to_base():
    s, ctx = wrapped()
    s.set_order(0, [2, 4], services=2, who="bob", t=1.0)
    q = waiting(ctx, (0, 0.0), (16, 3.0), (9, 4.0), (17, 2.0))
    assert s.choose(0, q, 5.0).robot == 9  # Ψ3 first
    assert s.choose(0, [w for w in q if w.robot != 9], 60.0).robot == 17  # then Ψ5, FCFS
    assert s.choose(0, waiting(ctx, (0, 0.0), (16, 3.0)), 120.0).robot == 0  # order used up
    assert [(e["what"], e["robot"], e["base_robot"], e["remaining"]) for e in s.log] == [
        ("order", 9, 0, 1),
        ("order", 17, 0, 0),
    ]
    assert s.log[0]["kappa"] == [2, 4] and s.log[0]["who"] == "bob"
    assert s.pending(0)["order"] is None


def test_order_without_listed_group_waiting_delegates_and_does_not_count():
    s, ctx = wrapped()
    s.set_order(0, [3], services=1)
    assert s.choose(0, waiting(ctx, (16, 1.0), (0, 0.0)), 2.0).robot == 0
    assert s.log == [] and s.pending(0)["order"]["remaining"] == 1
    assert s.choose(0, waiting(ctx, (0, 0.0), (12, 1.0)), 60.0).robot == 12


def test_order_until_cleared_and_clear():
    s, ctx = wrapped()
    s.set_order(2, [4])
    for k in range(5):
        assert s.choose(2, waiting(ctx, (0, 0.0), (16, 1.0)), 10.0 * k).robot == 16
    s.pin(2, 1)
    s.clear(2, who="carol", t=55.0)
    assert s.pending(2) == {"pins": [], "order": None}
    assert s.choose(2, waiting(ctx, (0, 0.0), (16, 1.0), (1, 2.0)), 60.0).robot == 0
    assert s.commands[-1] == {"what": "clear", "drop": 2, "who": "carol", "t": 55.0}


def test_pin_beats_order():
    s, ctx = wrapped()
    s.set_order(0, [4], services=1)
    s.pin(0, 9)
    q = waiting(ctx, (0, 0.0), (16, 1.0), (9, 2.0))
    assert s.choose(0, q, 3.0).robot == 9
    assert s.choose(0, [w for w in q if w.robot != 9], 60.0).robot == 16
    assert [e["what"] for e in s.log] == ["pin", "order"]


def test_base_is_consulted_and_logged_for_darts():
    ctx = paper_context()
    s = OverrideScheduler(make_scheduler("oracle", true_p=[0.3, 0.1, 0.05, 0.05, 0.5]))
    s.reset(ctx, np.random.default_rng(0))
    s.pin(0, 0)
    assert s.choose(0, waiting(ctx, (0, 0.0), (16, 1.0)), 2.0).robot == 0
    assert s.log[0]["base_robot"] == 16  # the oracle would have served Ψ5
    snap = s.snapshot()
    assert snap["kappa"] == [4, 0, 1, 2, 3] and snap["overrides"]["applied"] == 1


def test_snapshot_shows_pending_commands():
    s, ctx = wrapped()
    s.pin(1, 3)
    s.set_order(2, [1, 0], services=3)
    assert s.snapshot()["overrides"] == {
        "pins": {"1": [3]},
        "orders": {"2": {"kappa": [1, 0], "remaining": 3}},
        "applied": 0,
    }
    json.dumps(s.snapshot())


@pytest.mark.parametrize(
    "call",
    [
        lambda s: s.pin(3, 0),  # only three drop points
        lambda s: s.pin(0, 20),  # only twenty robots
        lambda s: s.pin(-1, 0),
        lambda s: s.set_order(0, [0, 0]),
        lambda s: s.set_order(0, [5]),
        lambda s: s.set_order(0, []),
        lambda s: s.set_order(0, [1], services=0),
        lambda s: s.clear(7),
    ],
)
def test_bad_commands_raise_input_error(call):
    s, _ = wrapped()
    with pytest.raises(InputError):
        call(s)


def test_commands_from_another_thread_are_safe():
    s, ctx = wrapped()
    q = waiting(ctx, *((r, float(r)) for r in range(20)))
    stop = threading.Event()

    def supervisor():
        k = 0
        while not stop.is_set():
            s.pin(k % 3, k % 20, who="thread")
            s.set_order(k % 3, [k % 5, (k + 1) % 5], services=2)
            if k % 7 == 0:
                s.clear(None)
            k += 1

    th = threading.Thread(target=supervisor)
    th.start()
    try:
        for i in range(3000):
            assert s.choose(i % 3, q, float(i)) in q
    finally:
        stop.set()
        th.join()
    assert s.log and all(e["robot"] in range(20) and e["base_robot"] == 0 for e in s.log)
    json.dumps(s.log)
