"""``[execution] replan_delay_s``: a coordinated plan is redone once a robot falls that far behind it, and only then."""

from __future__ import annotations

from faultkit import make, paper_with


def test_replans_on_accumulated_delay_only_when_asked() -> None:
    off = make(paper_with({"delay_prob": 0.2}), planner="cbs", tasks=30, seed=5).run().summary
    on = make(paper_with({"delay_prob": 0.2, "replan_delay_s": 3}), planner="cbs", tasks=30, seed=5).run().summary
    assert off["delay_replans"] == 0
    assert on["delay_replans"] > 0
    assert on["replans"] > off["replans"]  # each delay re-plan is a planner call on top of the goal changes
    for s in (off, on):
        assert s["tasks_done"] == s["tasks"] and s["blocked_moves"] == 0


def test_no_delay_no_delay_replans() -> None:
    s = make(paper_with({"replan_delay_s": 1}), planner="ecbs", tasks=20, seed=1).run().summary
    assert s["delay_replans"] == 0 and s["delayed_moves"] == 0
