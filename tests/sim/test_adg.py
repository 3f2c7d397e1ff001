"""The lean action dependency graph (sim/adg.py) answers exactly as the straightforward one it replaced."""

from __future__ import annotations

import random
from collections.abc import Sequence

from mrsched.sim.adg import DependencyGraph, allowed_moves


class ReferenceGraph:
    """The former implementation: one (robot, first, leave) record per visit, per cell in (first, robot) order."""

    def __init__(self, paths: dict[int, Sequence[int]]) -> None:
        self.visits: dict[int, list[tuple[int, int, int]]] = {}
        for r, p in paths.items():
            i = 0
            while i < len(p):
                j = i
                while j + 1 < len(p) and p[j + 1] == p[i]:
                    j += 1
                self.visits.setdefault(p[i], []).append((r, i, j + 1))
                i = j + 1
        for vs in self.visits.values():
            vs.sort(key=lambda v: (v[1], v[0]))
        self.robots = frozenset(paths)

    def blockers(self, r: int, index: int, cell: int, pidx: Sequence[int]) -> list[tuple[int, int]]:
        out = []
        for robot, first, leave in self.visits.get(cell, ()):
            if first >= index:
                break
            if robot != r and pidx[robot] < leave:
                out.append((robot, leave))
        return out


def random_plan(rng: random.Random, robots: int, cells: int) -> dict[int, list[int]]:
    """Random walks with waits on a line of ``cells`` cells (revisits, shared cells, empty and one-cell paths)."""
    paths: dict[int, list[int]] = {}
    for r in rng.sample(range(robots + 5), robots):
        n = rng.choice([0, 1, 2, rng.randint(1, 40)])
        p: list[int] = []
        c = rng.randrange(cells)
        for _ in range(n):
            p.append(c)
            c = min(cells - 1, max(0, c + rng.choice([-1, 0, 0, 1])))
        paths[r] = p
    return paths


def test_blockers_match_the_reference_on_random_plans() -> None:
    rng = random.Random(7)
    for _ in range(200):
        robots, cells = rng.randint(1, 12), rng.randint(1, 15)
        paths = random_plan(rng, robots, cells)
        lean, ref = DependencyGraph(paths), ReferenceGraph(paths)
        assert lean.robots == ref.robots
        top = max(paths) + 1
        for _ in range(20):
            pidx = [rng.randint(0, 42) for _ in range(top)]
            for r in paths:
                for cell in range(-1, cells + 2):
                    for index in (0, 1, rng.randint(0, 42), 45):
                        assert lean.blockers(r, index, cell, pidx) == ref.blockers(r, index, cell, pidx)
        for cell in range(cells):
            assert lean.visits(cell) == ref.visits.get(cell, [])


def reference_allowed(graph: ReferenceGraph, want: Sequence[int], pidx: Sequence[int]) -> list[bool]:
    """The former allowed_moves, word for word, over the reference graph."""
    n = len(want)
    ok = [want[r] >= 0 for r in range(n)]
    deps: dict[int, list[int]] = {}
    for r in range(n):
        if not ok[r] or r not in graph.robots:
            continue
        bl = graph.blockers(r, pidx[r] + 1, want[r], pidx)
        if any(leave > pidx[o] + 1 for o, leave in bl):
            ok[r] = False
        elif bl:
            deps[r] = [o for o, _ in bl]
    changed = True
    while changed:
        changed = False
        for r, os in deps.items():
            if ok[r] and not all(ok[o] for o in os):
                ok[r] = False
                changed = True
    return ok


def test_allowed_moves_match_the_reference_on_random_plans() -> None:
    rng = random.Random(11)
    differs = 0
    for _ in range(400):
        robots, cells = rng.randint(2, 10), rng.randint(2, 8)
        paths = random_plan(rng, robots, cells)
        lean, ref = DependencyGraph(paths), ReferenceGraph(paths)
        n = max(paths) + 2
        for _ in range(10):
            pidx = [rng.randint(0, 10) for _ in range(n)]
            want = [rng.choice([-1, rng.randrange(cells)]) for _ in range(n)]
            got = allowed_moves(lean, want, pidx)
            assert got == reference_allowed(ref, want, pidx)
            differs += got != [w >= 0 for w in want]
    assert differs > 100  # the plans are dense enough that the graph does hold robots back


def test_a_follower_moves_with_its_leader_and_a_late_robot_waits() -> None:
    # robot 0 plans 1 -> 2, robot 1 plans 0 -> 1 one step later (it follows 0 into cell 1)
    g = DependencyGraph({0: [1, 2], 1: [0, 1]})
    assert allowed_moves(g, [2, 1], [0, 0]) == [True, True]
    assert allowed_moves(g, [-1, 1], [0, 0]) == [False, False]  # 0 is delayed: 1 must not enter cell 1
    assert g.blockers(1, 1, 1, [0, 0]) == [(0, 1)]
    assert g.blockers(1, 1, 1, [1, 0]) == []
