"""Space-time A* and focal A* on explicit per-agent search spaces."""

from mrsched.planning.lowlevel import ConflictTable, astar, focal_astar
from mrsched.planning.space import AgentSpace, Constraints, Domain
from mrsched.types import Deadline, Status
from mrsched.world.grid import Grid

G = Grid.from_lines([".....", ".@@@.", "....."])  # 5 x 3
N = G.size


def test_astar_shortest_and_reentrant():
    dom = Domain(G)
    space = AgentSpace(dom, 0, 14)
    r1 = astar(space)
    r2 = astar(space)
    assert r1.status is Status.SOLVED and r1.cost == 6 and r1.path == r2.path
    assert space.valid_path(r1.path)


def test_vertex_and_edge_constraints_are_respected():
    dom = Domain(G)
    free = astar(AgentSpace(dom, 0, 4)).path
    assert free == [0, 1, 2, 3, 4]
    cons = Constraints().with_vertex(2 * N + 2)
    r = astar(AgentSpace(dom, 0, 4, cons))
    assert r.cost == 5 and r.path[2] != 2
    cons = Constraints().with_edge((1 * N + 0) * N + 1).with_edge((1 * N + 0) * N + 5)
    r = astar(AgentSpace(dom, 0, 4, cons))
    assert r.path[1] == 0 and r.cost == 5


def test_goal_constraint_forces_late_arrival_and_counts_it():
    dom = Domain(G)
    cons = Constraints().with_vertex(7 * N + 4)  # goal 4 is occupied by someone at t=7
    r = astar(AgentSpace(dom, 0, 4, cons))
    assert r.status is Status.SOLVED and r.cost == 8 and len(r.path) == 9


def test_infeasible_is_proved_by_exhaustion():
    dom = Domain(G, obstacles=[2, 9])  # cut the ring
    r = astar(AgentSpace(dom, 0, 4))
    assert r.status is Status.INFEASIBLE
    # blocked for ever from t=3 at the only way out: the finite space-time search still terminates
    g2 = Grid.from_lines(["...."])
    cons = Constraints().with_block(1, 3).with_vertex(1 * 4 + 1).with_vertex(2 * 4 + 1)
    r = astar(AgentSpace(Domain(g2), 0, 3, cons))
    assert r.status is Status.INFEASIBLE


def test_budget_and_deadline_statuses():
    big = Grid.from_lines(["." * 40] * 40)
    dom = Domain(big)
    assert astar(AgentSpace(dom, 0, 1599), max_expansions=5).status is Status.EXPANSION_BUDGET
    d = Deadline(0.0)
    assert focal_astar(AgentSpace(dom, 0, 1599), 1.0, max_expansions=10**6, deadline=d).status in (
        Status.TIMEOUT, Status.SOLVED)


def test_focal_bound_and_conflict_avoidance():
    dom = Domain(Grid.from_lines(["." * 6] * 6))
    cat = ConflictTable(dom.n)
    cat.add([6 * 0 + 2, 6 * 1 + 2, 6 * 2 + 2, 6 * 3 + 2])  # another agent walks down column 2
    space = AgentSpace(dom, 6 * 1 + 0, 6 * 1 + 5)
    opt = astar(space).cost
    for w in (1.0, 1.5, 2.0):
        r = focal_astar(space, w, cat)
        assert r.status is Status.SOLVED
        assert r.lb <= opt <= r.cost <= w * r.lb
        assert space.valid_path(r.path)
    r = focal_astar(space, 2.0, cat)
    assert sum(cat.count(r.path[t - 1], r.path[t], t) for t in range(1, len(r.path))) == 0
