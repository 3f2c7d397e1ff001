"""PIBT (lifelong and one-shot) and LaCAM: every step conflict-free, one-shot plans validated, runs complete."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mrsched.cli import main
from mrsched.planning import PlanRequest, make_planner
from mrsched.planning.conflicts import validate
from mrsched.planning.lacam import lacam_solve
from mrsched.planning.pibt import PIBTCore, distance_tables, pibt_solve
from mrsched.planning.solve import solve
from mrsched.types import Deadline, Status
from mrsched.world.grid import Grid


@st.composite
def instances(draw, max_side: int = 9):
    """A random grid (one free component kept) with agents on distinct starts and distinct goals."""
    w, h = draw(st.integers(3, max_side)), draw(st.integers(3, max_side))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    free = rng.random((h, w)) > draw(st.sampled_from([0.0, 0.1, 0.25]))
    g = Grid(free)
    cells = [c for c in range(g.size) if g.free[c]]
    if not cells:
        return None
    comp = g.dist(cells[0])
    cells = [c for c in cells if comp[c] < 10**9]
    n = draw(st.integers(1, max(1, min(len(cells) - 1, 12))))
    if len(cells) < n + 1:
        return None
    starts = [int(c) for c in rng.permutation(cells)[:n]]
    goals = [int(c) for c in rng.permutation(cells)[:n]]
    return g, starts, goals, seed


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
@given(instances(), st.integers(0, 6))
def test_lifelong_pibt_steps_are_conflict_free(inst, n_obstacles):
    if inst is None:
        return
    g, starts, goals, seed = inst
    # some robots stand still (obstacles for the others), the rest move for 30 steps
    still = set(range(min(n_obstacles, len(starts) - 1)))
    obstacles = frozenset(starts[r] for r in still)
    pos = {r: starts[r] for r in range(len(starts)) if r not in still}
    goal = {r: goals[r] for r in pos if goals[r] not in obstacles}
    pos = {r: c for r, c in pos.items() if r in goal}
    planner = make_planner("pibt")
    assert planner.coordinated and planner.replan_every == 1
    for t in range(30):
        moving = {r: c for r, c in pos.items() if c != goal[r]}
        if not moving:
            break
        req = PlanRequest(grid=g, t=t, starts=moving, goals={r: goal[r] for r in moving}, changed=set(moving),
                          current={}, obstacles=obstacles | {pos[r] for r in pos if r not in moving})
        res = planner.plan(req)
        assert res.status is Status.SOLVED and not res.fallback
        assert set(res.paths) == set(moving)
        assert validate(g, moving, None, res.paths, req.obstacles) == []
        pos.update({r: p[-1] for r, p in res.paths.items()})


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
@given(instances())
def test_lacam_plans_are_valid_and_pibt_plans_valid_when_found(inst):
    if inst is None:
        return
    g, starts, goals, _seed = inst
    res = lacam_solve(g, starts, goals, deadline=Deadline(20.0))
    # LaCAM is complete: on a connected component with distinct starts and goals it solves or proves none
    assert res.status in (Status.SOLVED, Status.INFEASIBLE), res.reason
    if res.status is Status.SOLVED:
        assert validate(g, starts, goals, res.paths) == []
        assert res.sum_of_costs >= res.lower_bound
    p = pibt_solve(g, starts, goals, max_steps=500)
    if p.paths is not None:
        assert validate(g, starts, goals, p.paths) == []


def test_lacam_reports_an_instance_with_no_solution():
    g = Grid.from_lines(["...."])  # a corridor: two agents cannot pass each other
    res = lacam_solve(g, [0, 3], [3, 0])
    assert res.status is Status.INFEASIBLE and res.paths is None
    assert pibt_solve(g, [0, 3], [3, 0], max_steps=50).paths is None


def test_pibt_core_honours_fixed_moves_and_refuses_inconsistent_ones():
    g = Grid.from_lines(["...", "...", "..."])
    core = PIBTCore(g)
    tables = distance_tables(g)
    cur, goal = [0, 1], [2, 0]
    dist = [tables(c) for c in goal]
    nxt = core.step(cur, dist, [0, 1], fixed={1: 4})
    assert nxt is not None and nxt[1] == 4 and nxt[0] != 4
    assert core.step(cur, dist, [0, 1], fixed={0: 1, 1: 0}) is None  # a swap
    assert core.step(cur, dist, [0, 1], fixed={0: 3, 1: 3}) is None  # one cell, two agents
    assert all(v == -1 for v in core.occ_now) and all(v == -1 for v in core.occ_next)  # reset after use


def test_distance_tables_are_shared_and_lazy(movingai):
    from mrsched.world.movingai import read_map

    g = read_map(movingai / "warehouse-10-20-10-2-1.map")
    t = distance_tables(g)
    assert distance_tables(g) is t and len(t) == 0
    c = next(c for c in range(g.size) if g.free[c])
    assert t(c) is t(c) and len(t) == 1
    assert list(t(c)) == [int(v) for v in g.dist(c)]  # the same figures as the grid's own BFS


def test_the_detour_table_is_local_and_leads_out_of_a_pocket():
    """A robot whose way to the goal is walled off by stationary robots gets a table that goes round them near
    it (exact inside its box) and is the shared table farther away; boxed in, it gets none."""
    g = Grid.from_lines(["." * 30] * 5)
    t = distance_tables(g)
    goal, here = g.cell(2, 29), g.cell(2, 5)
    wall = {g.cell(r, 6) for r in range(4)}  # the way past column 6 is only through row 4
    d = t.around(goal, wall, here, radius=4)
    assert d is not None
    assert d[here] == int(g.dist(goal)[here]) + 4  # down to row 4 and back up, inside the box
    assert all(d[c] == t(goal)[c] for c in range(g.size) if g.rc(c)[1] > 9)  # outside the box: shared table
    assert all(d[c] == np.iinfo(np.int32).max for c in wall)
    boxed = {g.cell(1, 5), g.cell(3, 5), g.cell(2, 4), g.cell(2, 6)}
    assert t.around(goal, boxed, here, radius=4) is None


def test_plan_cli_lacam_and_pibt_solve_200_agents_on_a_warehouse(movingai, capsys):
    import json

    for planner in ("lacam", "pibt"):
        assert main(["plan", "--map", str(movingai / "warehouse-10-20-10-2-1.map"), "--scen",
                     str(movingai / "warehouse-10-20-10-2-1-random-1.scen"), "--agents", "200",
                     "--planner", planner, "--json"]) == 0
        doc = json.loads(capsys.readouterr().out)
        assert doc["status"] == "solved" and doc["valid"] is True and doc["agents"] == 200


def test_solve_lacam_is_deterministic(movingai):
    from mrsched.world.movingai import read_map, read_scen

    g = read_map(movingai / "random-32-32-20.map")
    e = read_scen(movingai / "random-32-32-20-random-1.scen", g, 80)
    a = solve(g, [x.start for x in e], [x.goal for x in e], "lacam")
    b = solve(g, [x.start for x in e], [x.goal for x in e], "lacam")
    assert a.status is Status.SOLVED and a.paths == b.paths and a.stats["valid"]


def test_detour_over_the_whole_map_is_the_exact_distance_around_the_obstacles():
    """``around(radius=None)``, a stalled robot's second detour towards one goal: exact over the whole map (a
    wall longer than any box), and ``None`` when the obstacles box the robot in."""
    from collections import deque

    g = Grid.from_lines(["." * 30] * 12)
    t = distance_tables(g)
    goal, here = g.cell(2, 29), g.cell(2, 5)
    wall = {g.cell(r, 6) for r in range(11)}  # the only way past column 6 is row 11, far outside a 4-cell box
    d = t.around(goal, wall, here, radius=None)
    assert d is not None
    want = {goal: 0}
    q = deque([goal])
    while q:
        u = q.popleft()
        for v in g.neighbors[u]:
            if v not in want and v not in wall:
                want[v] = want[u] + 1
                q.append(v)
    assert all(d[c] == want.get(c, np.iinfo(np.int32).max) for c in range(g.size))
    assert d[here] == int(g.dist(goal)[here]) + 2 * 9  # down to row 11 and back up
    boxed = {g.cell(1, 5), g.cell(3, 5), g.cell(2, 4), g.cell(2, 6)}
    assert t.around(goal, boxed, here, radius=None) is None


def test_a_robot_between_two_cells_steps_from_the_cell_it_enters():
    """``PlanRequest.moving_into``: a robot caught driving from a to b (the kinematic executor) takes its step
    from b; its path starts in a, so the executor keeps it driving. Without it, it is planned from a."""
    g = Grid.from_lines(["....."])
    req = PlanRequest(grid=g, t=0, starts={0: 0, 1: 4}, goals={0: 3, 1: 4 - 3}, changed={0, 1}, current={},
                      obstacles=frozenset(), moving_into={0: 1})
    res = make_planner("pibt").plan(req)
    assert res.paths[0] == [0, 1, 2]  # a → b, then b's step towards the goal
    assert res.paths[1] == [4, 3]
    again = make_planner("pibt").plan(PlanRequest(grid=g, t=0, starts={0: 0}, goals={0: 3}, changed={0},
                                                  current={}, obstacles=frozenset(), moving_into={0: 1}))
    assert again.paths[0] == [0, 1, 2]
    at_goal = make_planner("pibt").plan(PlanRequest(grid=g, t=0, starts={0: 0}, goals={0: 1}, changed={0},
                                                    current={}, obstacles=frozenset(), moving_into={0: 1}))
    assert at_goal.paths[0] == [0, 1]  # entering its goal: it stays there
    plain = make_planner("pibt").plan(PlanRequest(grid=g, t=0, starts={0: 0}, goals={0: 3}, changed={0},
                                                  current={}, obstacles=frozenset()))
    assert plain.paths[0] == [0, 1]
