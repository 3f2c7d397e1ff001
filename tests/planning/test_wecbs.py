"""Windowed ECBS (RHCR): windows conflict-free, options as name:key=value, runs complete and repeat exactly; on
both high levels (native/highlevel.cpp and the Python reference)."""

from __future__ import annotations

import tomllib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_pibt import instances

from mrsched.errors import InputError
from mrsched.planning import PlanRequest, engine, make_planner, parse_planner_spec
from mrsched.planning.conflicts import validate
from mrsched.planning.wecbs import WindowedECBSPlanner
from mrsched.sim.config import SimConfig
from mrsched.sim.engine import Simulation
from mrsched.world.generate import GenerateRequest, generate_scenario
from mrsched.world.scenario import scenario_from_dict


@pytest.fixture(params=engine.HIGH_LEVELS, autouse=True)
def high_level(request, planning_engine):
    """Every test on both CBS/ECBS high levels (on the native engine; the pure-Python engine has Python's only)."""
    if planning_engine == "python" and request.param == "native":
        pytest.skip("the pure-Python engine has the Python high level only")
    engine.use_high_level(request.param)
    yield request.param
    engine.use_high_level(None)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
@given(instances(max_side=8), st.integers(1, 6), st.integers(1, 6))
def test_windows_are_conflict_free_and_robots_progress(inst, window, h):
    if inst is None:
        return
    g, starts, goals, _seed = inst
    h = min(h, window)
    planner = WindowedECBSPlanner(window=window, h=h)
    pos = dict(enumerate(starts))
    goal = dict(enumerate(goals))
    current: dict[int, list[int]] = {}
    for t in range(0, 24):
        moving = {r: c for r, c in pos.items() if c != goal[r]}
        if not moving:
            break
        obstacles = frozenset(c for r, c in pos.items() if r not in moving)
        changed = set(moving) if t % h == 0 or not current else set()
        if not changed:
            continue
        req = PlanRequest(grid=g, t=t, starts=moving, goals={r: goal[r] for r in moving}, changed=changed,
                          current={r: p for r, p in current.items() if r in moving}, obstacles=obstacles)
        res = planner.plan(req)
        assert set(res.paths) >= set(moving)
        assert all(len(p) <= window + 1 for p in res.paths.values())
        assert validate(g, moving, None, res.paths, obstacles) == []
        # follow the window for h steps (the simulator calls again then)
        for r, p in res.paths.items():
            pos[r] = p[min(h, len(p) - 1)]
            current[r] = p[min(h, len(p) - 1):]
        assert len(set(pos.values())) == len(pos)


def test_options_in_name_key_value_form():
    assert parse_planner_spec("wecbs:window=12:h=4") == ("wecbs", {"window": 12, "h": 4})
    assert parse_planner_spec("wecbs:window=12,h=4,w=1.2") == ("wecbs", {"window": 12, "h": 4, "w": 1.2})
    p = make_planner("wecbs:window=12:h=4")
    assert isinstance(p, WindowedECBSPlanner) and (p.window, p.h, p.replan_every, p.w) == (12, 4, 4, 1.5)
    for bad in ("wecbs:window=4:h=8", "wecbs:window=0", "wecbs:window=2.5", "wecbs:zz=1", "wecbs:window",
                "wecbs:w=0.5", "wecbs:bound=2"):
        with pytest.raises(InputError):
            make_planner(bad)


def _run(movingai, planner: str, robots: int, tasks: int, seed: int = 0):
    text = generate_scenario(GenerateRequest(map_file=movingai / "warehouse-10-20-10-2-1.map", robots=robots,
                                             pickups=5, drops=3, seed=seed))
    sc = scenario_from_dict(tomllib.loads(text))
    return Simulation(SimConfig(scenario=sc, planner=planner, tasks=tasks, seed=seed)).run()


def test_wecbs_run_completes_without_collisions_and_repeats(movingai):
    a = _run(movingai, "wecbs:window=8:h=4", 40, 60)
    s = a.summary
    assert s["tasks_done"] == 60 and s["collisions"] == 0 and s["blocked_moves"] == 0
    assert s["fallbacks"] <= s["planner_calls"] * 0.05
    b = _run(movingai, "wecbs:window=8:h=4", 40, 60)
    assert [(r.robot, r.transfer_end_s) for r in a.records] == [(r.robot, r.transfer_end_s) for r in b.records]
