"""The plan validator: one negative case per kind of invalidity, and the allowed 'following' move."""

from mrsched.planning.conflicts import EDGE, TARGET, VERTEX, all_conflicts, pair_conflicts, validate
from mrsched.world.grid import Grid

G = Grid.from_lines(["....", ".@..", "...."])  # 4 x 3, cell = row * 4 + col; cell 5 is blocked


def test_valid_plan_passes():
    assert validate(G, [0, 3], [2, 11], [[0, 1, 2], [3, 7, 11]]) == []


def test_following_into_vacated_cell_is_allowed():
    # agent 1 moves 1 -> 2 while agent 0 moves 0 -> 1 at the same step
    assert validate(G, [0, 1], [1, 3], [[0, 1], [1, 2, 3]]) == []


def test_bad_start():
    errs = validate(G, [0], [2], [[1, 2]])
    assert any("starts at" in e for e in errs)


def test_bad_goal():
    errs = validate(G, [0], [3], [[0, 1, 2]])
    assert any("expected goal" in e for e in errs)


def test_jump():
    errs = validate(G, [0], [3], [[0, 2, 3]])
    assert any("jumps" in e for e in errs)


def test_blocked_cell_and_obstacle():
    assert any("not a free cell" in e for e in validate(G, [4], [6], [[4, 5, 6]]))
    assert any("obstacle" in e for e in validate(G, [0], [2], [[0, 1, 2]], obstacles=[1]))


def test_vertex_conflict():
    errs = validate(G, [0, 2], [2, 0], [[0, 1, 2], [2, 1, 0]])
    assert any("vertex conflict" in e and "t=1" in e for e in errs)


def test_swap_conflict():
    errs = validate(G, [0, 1], [1, 0], [[0, 1], [1, 0]])
    assert any("swap conflict" in e for e in errs)


def test_agent_at_goal_blocks_its_cell():
    # agent 0 stays at cell 1 from t=0; agent 1 passes through cell 1 at t=1
    errs = validate(G, [1, 0], [1, 2], [[1], [0, 1, 2]])
    assert any("vertex conflict" in e for e in errs)


def test_conflict_module_kinds_agree_with_validator():
    assert pair_conflicts(0, [0, 1, 2], 1, [2, 1, 0], first=True)[0][0] == VERTEX
    assert pair_conflicts(0, [0, 1], 1, [1, 0], first=True)[0][0] == EDGE
    kind, a, b, t, u, _ = pair_conflicts(0, [1], 1, [0, 1, 2], first=True)[0]
    assert (kind, a, b, t, u) == (TARGET, 0, 1, 1, 1)
    assert pair_conflicts(0, [0, 1], 1, [1, 2, 3]) == []
    # three agents meet at cell 1 at t=1 (every pair must be reported); agent 3 follows agent 0
    paths = [[0, 1, 2], [2, 1, 0], [9, 1, 0], [4, 0, 1]]
    pairs = {frozenset(c[1:3]) for c in all_conflicts(paths, G.size)}
    expected = {frozenset((i, j)) for i in range(4) for j in range(i + 1, 4)
                if pair_conflicts(i, paths[i], j, paths[j])}
    assert pairs == expected
    assert {frozenset((0, 1)), frozenset((0, 2)), frozenset((1, 2))} <= pairs
