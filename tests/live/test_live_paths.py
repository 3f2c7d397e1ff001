"""Each robot's planned path: ``RobotView.plan`` in the frozen view, and ``nav_msgs/Path`` topics over rosbridge."""

from __future__ import annotations

from itertools import pairwise

from mrsched.live.rosview import remaining_plans
from mrsched.sim import SimConfig, Simulation


def _steps_ok(grid, cells) -> bool:
    """Consecutive cells are equal or 4-neighbours."""
    return all(b == a or b in grid.neighbors[a] for a, b in pairwise(cells))


def test_view_plan_starts_at_the_cell_and_is_what_the_robot_then_does():
    """The view's plan starts at the robot's cell, moves by 4-neighbours, and the robot's next cell is on it."""
    sim = Simulation(SimConfig(tasks=20, seed=1))
    grid = sim.scenario.grid
    moving_seen = 0
    for _ in range(400):
        v = sim.view()
        for rv in v.robots:
            assert rv.plan and rv.plan[0] == rv.cell
            assert _steps_ok(grid, rv.plan)
            moving_seen += len(rv.plan) > 1
        before = {rv.id: rv.plan for rv in v.robots}
        if not sim.step():
            break
        for rv in sim.view().robots:
            assert rv.cell in before[rv.id] or rv.cell in grid.neighbors[before[rv.id][0]]
    assert moving_seen > 100
    assert remaining_plans(sim.view()) == [rv.plan for rv in sim.view().robots]
