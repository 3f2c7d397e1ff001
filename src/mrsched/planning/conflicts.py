"""Conflicts between agents' paths (shared by CBS, ECBS, the lifelong planners) and the plan validator.

Semantics: paths are lists of cells, one per time step; after its last entry an agent stays at its last cell
for ever (it blocks it). Two agents conflict at a *vertex* (same cell, same time) or on an *edge* (they swap
cells between ``t - 1`` and ``t``). Following (moving into a cell that is being vacated) is allowed.
A vertex conflict where one agent has already finished is a *target* conflict (Li et al. 2021).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

from mrsched.planning import engine
from mrsched.types import Cell
from mrsched.world.grid import Grid

VERTEX, EDGE, TARGET = 0, 1, 2

# A conflict is a tuple (kind, a, b, t, u, v):
#   VERTEX: a and b both at cell u at time t (v == u);
#   EDGE:   a moves u -> v and b moves v -> u, arriving at time t;
#   TARGET: a rests at its final cell u since before or at t, and b is at u at time t (v == u).
Conflict = tuple[int, int, int, int, int, int]


def pair_conflicts(
    a: int, pa: Sequence[Cell], b: int, pb: Sequence[Cell], first: bool = False,
    backend: str | engine.Backend | None = None,
) -> list[Conflict]:
    """All (or the first) conflicts between agent ``a``'s and agent ``b``'s paths (``backend``: the engine that
    looks, e.g. the searching domain's; ``None``: the process default)."""
    nat = engine.get(backend).native
    if nat is not None:
        return nat.pair_conflicts(a, pa, b, pb, first)
    la, lb = len(pa), len(pb)
    out: list[Conflict] = []
    if pa[0] == pb[0]:
        out.append((VERTEX, a, b, 0, pa[0], pa[0]))
        if first:
            return out
    ea, eb = la - 1, lb - 1
    if ea == 0 and eb == 0:
        return out
    ga, gb = pa[ea], pb[eb]
    # quick reject: after both finish nothing changes, so only t < max(la, lb) matters
    prev_a, prev_b = pa[0], pb[0]
    for t in range(1, max(la, lb)):
        x = pa[t] if t < la else ga
        y = pb[t] if t < lb else gb
        if x == y:
            if t >= ea:
                out.append((TARGET, a, b, t, x, x))
            elif t >= eb:
                out.append((TARGET, b, a, t, x, x))
            else:
                out.append((VERTEX, a, b, t, x, x))
            if first:
                return out
        elif x == prev_b and y == prev_a:
            out.append((EDGE, a, b, t, prev_a, x))
            if first:
                return out
        prev_a, prev_b = x, y
    return out


def agent_conflicts(i: int, paths: Sequence[Sequence[Cell]],
                    backend: str | engine.Backend | None = None) -> list[Conflict]:
    """Every conflict of agent ``i``'s path with each other agent's, in agent order."""
    nat = engine.get(backend).native
    if nat is not None:
        return nat.agent_conflicts(i, paths)
    out: list[Conflict] = []
    pi = paths[i]
    for j, pj in enumerate(paths):
        if j != i:
            out.extend(pair_conflicts(i, pi, j, pj, backend=engine.PYTHON))
    return out


def all_conflicts(paths: Sequence[Sequence[Cell]], n: int,
                  backend: str | engine.Backend | None = None) -> list[Conflict]:
    """Conflicts among all paths (``n`` = number of grid cells), found with space-time hash tables.

    Every conflicting pair appears at least once (at a resting cell, once per pair), which is what CBS/ECBS
    need to seed their conflict lists; use :func:`pair_conflicts` for a complete per-pair list.
    """
    nat = engine.get(backend).native
    if nat is not None:
        return nat.all_conflicts(paths, n)
    occ: dict[int, list[int]] = {}  # t * n + cell -> agents there (while moving)
    visits: dict[Cell, list[tuple[int, int]]] = {}  # cell -> [(t, agent)] while moving
    hold: dict[Cell, list[tuple[int, int]]] = {}  # cell -> [(agent, time it rests there from)]
    moves: dict[int, list[int]] = {}
    out: list[Conflict] = []
    for i, p in enumerate(paths):
        last = len(p) - 1
        seen_hold: set[int] = set()
        for t in range(last + 1):
            c = p[t]
            if t > 0:
                u = p[t - 1]
                if u != c:
                    for j in moves.get((t * n + c) * n + u, ()):
                        out.append((EDGE, j, i, t, c, u))
                    moves.setdefault((t * n + u) * n + c, []).append(i)
            for j, T in hold.get(c, ()):
                if T <= t and j not in seen_hold:
                    seen_hold.add(j)
                    out.append((TARGET, j, i, t, c, c))
            if t < last:
                k = t * n + c
                lst = occ.setdefault(k, [])
                for j in lst:
                    out.append((VERTEX, j, i, t, c, c))
                lst.append(i)
                visits.setdefault(c, []).append((t, i))
        c = p[last]
        reported: set[int] = set()
        for t, j in visits.get(c, ()):
            if t >= last and j not in reported:
                reported.add(j)
                out.append((TARGET, i, j, t, c, c))
        for j, T in hold.get(c, ()):
            if j not in seen_hold:
                out.append((VERTEX, j, i, max(T, last), c, c))  # both rest on one cell: unsolvable pair
        hold.setdefault(c, []).append((i, last))
    return out


def validate(
    grid: Grid,
    starts: Sequence[Cell] | Mapping[int, Cell],
    goals: Sequence[Cell] | Mapping[int, Cell] | None,
    paths: Sequence[Sequence[Cell]] | Mapping[int, Sequence[Cell]],
    obstacles: Iterable[Cell] = (),
    backend: str | engine.Backend | None = None,
) -> list[str]:
    """Every reason ``paths`` is not a valid joint plan (empty list = valid); the oracle for tests and CLI.

    Checks: non-empty paths, the right start and goal, free cells, moves to a 4-neighbour or waits, no
    obstacle cell, no vertex conflict and no swap conflict (agents stay at their last cell afterwards).
    ``goals=None`` skips the goal check (lifelong fallbacks may stop short). On the native backend the checks
    run compiled and the same messages come back in the same order (tests/planning/test_engines.py); the code
    below is the reference.
    """
    if isinstance(paths, Mapping):
        ids = sorted(paths)
        plist = [list(paths[i]) for i in ids]
        slist = [starts[i] for i in ids]  # type: ignore[index]
        glist = [goals[i] for i in ids] if goals is not None else None  # type: ignore[index]
    else:
        ids = list(range(len(paths)))
        plist = [list(p) for p in paths]
        slist = list(starts)  # type: ignore[arg-type]
        glist = list(goals) if goals is not None else None  # type: ignore[arg-type]
    errors: list[str] = []
    if len(slist) != len(plist) or (glist is not None and len(glist) != len(plist)):
        return [f"{len(plist)} paths for {len(slist)} starts"]
    obs = frozenset(obstacles)
    nat = engine.get(backend).native
    if nat is not None:
        found = nat.validate(grid, slist, glist, plist, obs)
        if found is not None:  # (None: cells the native side cannot take, e.g. not ints; the reference runs)
            return [_word(grid, ids, slist, glist, plist, f) for f in found]
    for k, p in enumerate(plist):
        a = ids[k]
        if not p:
            errors.append(f"agent {a}: empty path")
            continue
        if p[0] != slist[k]:
            errors.append(f"agent {a}: starts at {grid.xy(p[0])}, expected {grid.xy(slist[k])}")
        if glist is not None and p[-1] != glist[k]:
            errors.append(f"agent {a}: ends at {grid.xy(p[-1])}, expected goal {grid.xy(glist[k])}")
        for t, c in enumerate(p):
            if not grid.is_free(c):
                errors.append(f"agent {a}: t={t} cell {c} is not a free cell")
                break
            if c in obs:
                errors.append(f"agent {a}: t={t} enters obstacle {grid.xy(c)}")
                break
            if t and c != p[t - 1] and not grid.adjacent(p[t - 1], c):
                errors.append(f"agent {a}: t={t} jumps from {grid.xy(p[t - 1])} to {grid.xy(c)}")
                break
    if errors:
        return errors
    horizon = max(len(p) for p in plist) if plist else 0
    for t in range(horizon + 1):
        at: dict[Cell, int] = {}
        for k, p in enumerate(plist):
            c = p[min(t, len(p) - 1)]
            if c in at:
                errors.append(f"vertex conflict: agents {ids[at[c]]} and {ids[k]} at {grid.xy(c)} at t={t}")
            else:
                at[c] = k
        if t == 0:
            continue
        moved: dict[tuple[Cell, Cell], int] = {}
        for k, p in enumerate(plist):
            u, v = p[min(t - 1, len(p) - 1)], p[min(t, len(p) - 1)]
            if u != v:
                j = moved.get((v, u))
                if j is not None:
                    errors.append(
                        f"swap conflict: agents {ids[j]} and {ids[k]} swap "
                        f"{grid.xy(u)}<->{grid.xy(v)} at t={t}"
                    )
                moved[(u, v)] = k
    return errors


def _word(grid: Grid, ids: list[int], slist: list[Cell], glist: list[Cell] | None, plist: list[list[Cell]],
          finding: tuple[int, int, int, int, int, int]) -> str:
    """A native validator finding (``code, k, t, x, y, z``) worded as :func:`validate`'s reference does."""
    code, k, t, x, y, z = finding
    a, xy = ids[k], grid.xy
    if code == 0:
        return f"agent {a}: empty path"
    if code == 1:
        return f"agent {a}: starts at {xy(plist[k][0])}, expected {xy(slist[k])}"
    if code == 2:
        assert glist is not None
        return f"agent {a}: ends at {xy(plist[k][-1])}, expected goal {xy(glist[k])}"
    if code == 3:
        return f"agent {a}: t={t} cell {x} is not a free cell"
    if code == 4:
        return f"agent {a}: t={t} enters obstacle {xy(x)}"
    if code == 5:
        return f"agent {a}: t={t} jumps from {xy(x)} to {xy(y)}"
    if code == 6:
        return f"vertex conflict: agents {ids[x]} and {a} at {xy(y)} at t={t}"
    return f"swap conflict: agents {ids[x]} and {a} swap {xy(y)}<->{xy(z)} at t={t}"


def trim(path: list[Cell]) -> list[Cell]:
    """Drop trailing waits: the agent stays at its last cell anyway."""
    end = len(path)
    while end > 1 and path[end - 1] == path[end - 2]:
        end -= 1
    return path[:end] if end != len(path) else path


def sum_of_costs(paths: Iterable[Sequence[Cell]]) -> int:
    """Sum over agents of the time of their last arrival at their final cell."""
    return sum(len(trim(list(p))) - 1 for p in paths)
