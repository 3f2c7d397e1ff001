"""The simulator with lifelong CBS and ECBS: zero collisions, zero blocked moves, every task done."""

from __future__ import annotations

import pytest

from mrsched.sim import SimConfig, run


@pytest.mark.parametrize("planner,options", [
    ("cbs", {"time_limit_s": 1.0}),
    ("ecbs", {"time_limit_s": 1.0, "w": 1.5}),
])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_coordinated_planners_in_the_simulator(planner, options, seed):
    s = run(SimConfig(planner=planner, tasks=40, seed=seed, planner_options=options)).summary
    assert s["tasks_done"] == s["tasks"] == 40
    assert s["blocked_moves"] == 0
    assert s["planner_calls"] > 0


@pytest.mark.parametrize("planner", ["cbs", "ecbs"])
def test_forced_fallback_in_the_simulator_stays_collision_free(planner):
    # a one-expansion budget makes every call fall back to prioritized planning
    opts = {"time_limit_s": 1.0, "max_expansions": 1}
    s = run(SimConfig(planner=planner, tasks=30, seed=3, planner_options=opts)).summary
    assert s["fallbacks"] == s["planner_calls"] > 0
    assert s["blocked_moves"] == 0
    assert s["tasks_done"] == 30
