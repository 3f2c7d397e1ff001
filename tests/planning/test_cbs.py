"""CBS optimality (regression instances, exhaustive joint search), ECBS bounds, statuses, infeasibility."""

from __future__ import annotations

import heapq
import itertools
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mrsched.planning.cbs import ConflictSearch, cbs, ecbs
from mrsched.planning.conflicts import sum_of_costs, validate
from mrsched.planning.space import Domain
from mrsched.types import Deadline, Status
from mrsched.world.grid import Grid


def joint_optimum(grid: Grid, starts: list[int], goals: list[int], limit: int = 400_000) -> int | None:
    """Exhaustive Dijkstra over joint states (positions, finished flags): the true min sum of costs.

    An agent pays 1 per step until it *commits* to resting at its goal for good (a free action when it is
    there); committed agents never move again. ``None`` if no joint plan exists.
    """
    k = len(starts)
    nb = grid.neighbors
    start = (tuple(starts), (False,) * k)
    dist = {start: 0}
    heap = [(0, start)]
    seen = 0
    while heap:
        d, (pos, done) = heapq.heappop(heap)
        if dist.get((pos, done), 1 << 30) < d:
            continue
        if all(done):
            return d
        seen += 1
        if seen > limit:
            raise RuntimeError("instance too big for the exhaustive oracle")
        # free commit actions
        for i in range(k):
            if not done[i] and pos[i] == goals[i]:
                nd = done[:i] + (True,) + done[i + 1:]
                if dist.get((pos, nd), 1 << 30) > d:
                    dist[(pos, nd)] = d
                    heapq.heappush(heap, (d, (pos, nd)))
        options = [((p,) if done[i] else (p, *nb[p])) for i, p in enumerate(pos)]
        step = sum(1 for x in done if not x)
        for nxt in itertools.product(*options):
            if len(set(nxt)) < k:
                continue
            if any(nxt[i] == pos[j] and nxt[j] == pos[i] and i != j for i in range(k) for j in range(i + 1, k)):
                continue
            key = (nxt, done)
            if dist.get(key, 1 << 30) > d + step:
                dist[key] = d + step
                heapq.heappush(heap, (d + step, key))
    return None


def check_cbs_against_oracle(grid: Grid, starts: list[int], goals: list[int], **options) -> None:
    """CBS with ``options`` proves what the exhaustive oracle proves: no plan when none exists, else a valid plan
    of the optimal sum of costs (a dense instance past the node budget says nothing and passes)."""
    opt = joint_optimum(grid, starts, goals)
    res = cbs(Domain(grid), starts, goals, deadline=Deadline(30), max_nodes=2_000 if opt is None else 20_000,
              **options)
    if opt is None:
        assert res.status is not Status.SOLVED
        return
    if res.status is Status.NODE_BUDGET:
        return
    assert res.status is Status.SOLVED, res.reason
    assert validate(grid, starts, goals, res.paths) == []
    assert res.sum_of_costs == opt


def _rows(g: Grid) -> list[str]:
    return ["".join("." if g.free[r * g.width + c] else "@" for c in range(g.width)) for r in range(g.height)]


def _check(grid, starts, goals, expected):
    res = cbs(Domain(grid), starts, goals, deadline=Deadline(20))
    assert res.status is Status.SOLVED
    assert validate(grid, starts, goals, res.paths) == []
    assert res.sum_of_costs == sum_of_costs(res.paths) == expected
    assert res.lower_bound == expected
    return res


# --- regression instances (named after the bug class they catch, each with its optimal cost) ----------
def test_swap2_corridor_with_pocket():
    g = Grid.from_lines(["....", "@.@@"])
    _check(g, [0, 3], [3, 0], joint_optimum(g, [0, 3], [3, 0]))
    assert joint_optimum(g, [0, 3], [3, 0]) == 8


def test_circle_rotation():
    g = Grid.from_lines(["...", ".@.", "..."])
    ring = [0, 1, 2, 5, 8, 7, 6, 3]
    starts = ring[:4]
    goals = ring[1:5]  # four agents each advance one cell around the ring: all move together
    _check(g, starts, goals, 4)


def test_agent_already_at_goal_must_step_aside():
    g = Grid.from_lines(["...", "@.@"])
    # agent 0 sits on its goal in the middle of the corridor; agent 1 must pass: 0 steps into the pocket
    starts, goals = [1, 0], [1, 2]
    opt = joint_optimum(g, starts, goals)
    res = _check(g, starts, goals, opt)
    assert len(res.paths[0]) > 1  # it left its goal and came back, and that counts


def test_several_agents_at_their_goals():
    g = Grid.from_lines([".....", ".....", "....."])
    starts = [6, 7, 8, 0]
    goals = [6, 7, 8, 14]
    _check(g, starts, goals, joint_optimum(g, starts, goals))


def test_all_at_goals_costs_zero():
    g = Grid.from_lines(["...."])
    res = _check(g, [0, 2], [0, 2], 0)
    assert res.paths == [[0], [2]]


# --- exhaustive oracle on tiny random instances ------------------------------------------------------
@st.composite
def tiny_instances(draw):
    """Tiny maps (2-3 rows, 2-4 columns, ~25 % blocked) with 1-3 agents; half the time the agents trade
    places, which forces them to interact."""
    h = draw(st.integers(2, 3))
    w = draw(st.integers(2, 4))
    cells = [draw(st.integers(0, 5)) > 0 for _ in range(h * w)]
    rows = ["".join("." if cells[r * w + c] else "@" for c in range(w)) for r in range(h)]
    g = Grid.from_lines(rows)
    free = [c for c in range(g.size) if g.free[c]]
    if not free:
        free = [0]
        g = Grid.from_lines(["." + rows[0][1:]] + rows[1:])
    k = draw(st.integers(min(2, len(free)), min(3, len(free))))
    starts = list(draw(st.permutations(free))[:k])
    if k > 1 and draw(st.booleans()):
        goals = starts[1:] + starts[:1]  # a rotation: every agent heads for another one's cell
    else:
        goals = list(draw(st.permutations(free))[:k])
    return g, starts, goals


# derandomized: the same examples every run (a fixed seed), so the suite cannot pass or fail by chance
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True,
          database=None)
@given(tiny_instances())
def test_cbs_matches_exhaustive_search(inst):
    g, starts, goals = inst
    opt = joint_optimum(g, starts, goals)
    res = cbs(Domain(g), starts, goals, deadline=Deadline(30), max_nodes=2_000 if opt is None else 100_000)
    if opt is None:
        assert res.status is not Status.SOLVED
        return
    assert res.status is Status.SOLVED, (_rows(g), res.reason)
    assert validate(g, starts, goals, res.paths) == []
    assert res.sum_of_costs == opt, _rows(g)
    for w in (1.0, 1.2, 2.0):
        e = ecbs(Domain(g), starts, goals, w=w, deadline=Deadline(30), max_nodes=100_000)
        assert e.status is Status.SOLVED
        assert validate(g, starts, goals, e.paths) == []
        assert e.lower_bound <= opt <= e.sum_of_costs <= w * e.lower_bound + 1e-9


@settings(max_examples=40, deadline=None, derandomize=True, database=None)
@given(tiny_instances(), st.booleans(), st.booleans(), st.booleans(), st.booleans())
def test_every_cbs_improvement_keeps_optimality(inst, prio, byp, heur, target):
    g, starts, goals = inst
    opt = joint_optimum(g, starts, goals)
    if opt is None:
        return
    res = ConflictSearch(Domain(g), starts, goals, deadline=Deadline(30), max_nodes=100_000, prioritize=prio,
                         bypass=byp, heuristic=heur, target_reasoning=target).solve()
    assert res.status is Status.SOLVED and res.sum_of_costs == opt, _rows(g)


# --- ECBS on a real map -------------------------------------------------------------------------------
def test_ecbs_bounds_against_cbs_on_random_map(mapf_instance):
    grid, entries = mapf_instance("random-32-32-20", 1, 15)
    starts = [e.start for e in entries]
    goals = [e.goal for e in entries]
    opt = cbs(Domain(grid), starts, goals, deadline=Deadline(30))
    assert opt.status is Status.SOLVED
    for w in (1.1, 1.5):
        r = ecbs(Domain(grid), starts, goals, w=w, deadline=Deadline(30))
        assert r.status is Status.SOLVED
        assert validate(grid, starts, goals, r.paths) == []
        assert r.lower_bound <= opt.sum_of_costs <= r.sum_of_costs <= w * opt.sum_of_costs
        assert r.sum_of_costs <= w * r.lower_bound


# --- statuses -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("starts,goals,what", [
    ([0, 3], [5, 5], "share the goal"),
    ([0, 0], [4, 5], "share the start"),
    ([0], [12], "unreachable"),
    ([0, 3], [3, 0], "corridor"),
])
def test_infeasible_instances_fail_fast(starts, goals, what):
    g = Grid.from_lines(["....@..", "@@@@@.@"])  # a corridor 0-3 and a separate piece 5, 12
    for solver in (lambda d: cbs(d, starts, goals), lambda d: ecbs(d, starts, goals, w=1.5)):
        t0 = time.perf_counter()
        res = solver(Domain(g))
        assert res.status is Status.INFEASIBLE and what in res.reason
        assert time.perf_counter() - t0 < 0.5


def test_infeasible_by_search_exhaustion():
    # a T-junction with one pocket: three agents cannot all get past each other
    g = Grid.from_lines(["@.@", "..."])
    res = cbs(Domain(g), [3, 5, 1], [5, 3, 4], deadline=Deadline(10), max_nodes=5_000)
    assert joint_optimum(g, [3, 5, 1], [5, 3, 4]) is None
    assert res.status is not Status.SOLVED


def test_deadline_and_node_budget(mapf_instance):
    grid, entries = mapf_instance("random-32-32-20", 1, 60)
    starts = [e.start for e in entries]
    goals = [e.goal for e in entries]
    r = cbs(Domain(grid), starts, goals, deadline=Deadline(0.3))
    assert r.status is Status.TIMEOUT and r.paths is None and r.runtime_s < 2.0
    r = cbs(Domain(grid), starts, goals, max_nodes=3)
    assert r.status is Status.NODE_BUDGET and r.paths is None
    r = cbs(Domain(grid), starts, goals, max_expansions=2_000)
    assert r.status is Status.EXPANSION_BUDGET and r.paths is None
    r = cbs(Domain(grid), starts, goals, max_memory_mb=1.0)  # the memory guard stops the search
    assert r.status is Status.MEMORY and r.paths is None
    assert "memory" in r.reason


def test_options_that_do_not_apply_are_refused():
    g = Grid.from_lines(["...."])
    with pytest.raises(TypeError, match="heuristic"):
        ecbs(Domain(g), [0], [3], w=1.5, heuristic=False)
    with pytest.raises(TypeError, match="ees"):
        cbs(Domain(g), [0], [3], ees=True)
    with pytest.raises(TypeError, match="w"):
        cbs(Domain(g), [0], [3], w=1.5)
    with pytest.raises(ValueError, match="w must be a number >= 1"):
        ecbs(Domain(g), [0], [3], w=0.9)
