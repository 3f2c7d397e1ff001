"""The move executor's rule, as a pure function: which of the robots that want to move this step may move.

A robot moves into its target cell if the cell is empty or its occupant moves on this step too; chains of
followers move together and rotations of three or more robots are allowed, but two robots never swap cells and
two robots never enter one cell (the lower robot id goes first). Refused robots stay where they are.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class MoveOutcome:
    """``moved``: robots that step into their target; ``refused``: robots that wanted to move and may not."""

    moved: tuple[int, ...]
    refused: tuple[int, ...]


def resolve_moves(want: Sequence[int], occ: Sequence[int]) -> MoveOutcome:
    """Decide the moves of one step.

    ``want[r]`` is the cell robot ``r`` steps into (``-1``: it stays); ``occ[c]`` is the robot in cell ``c``
    (``-1``: empty). Both are left unchanged.
    """
    n = len(want)
    target = [-1] * n
    claimed: dict[int, int] = {}
    refused: list[int] = []
    for r in range(n):
        c = want[r]
        if c < 0:
            continue
        if c in claimed:  # vertex conflict on the same target: the lower robot id goes first
            refused.append(r)
            continue
        claimed[c] = r
        target[r] = c
    # Resolve chains and cycles: move if the target is empty or its occupant moves on (no swaps).
    ok = [0] * n  # 0 unknown, 1 moves, -1 stays
    for r in range(n):
        if target[r] < 0 or ok[r]:
            continue
        chain: list[int] = []
        on_chain: dict[int, int] = {}
        x, verdict = r, 0
        while True:
            on_chain[x] = len(chain)
            chain.append(x)
            o = occ[target[x]]
            if o < 0:
                verdict = 1
                break
            if target[o] < 0 or ok[o] == -1:
                verdict = -1
                break
            if ok[o] == 1:
                verdict = 1
                break
            if o in on_chain:
                verdict = 1 if len(chain) - on_chain[o] >= 3 else -1
                break
            x = o
        for x in chain:
            ok[x] = verdict
    moved = tuple(r for r in range(n) if target[r] >= 0 and ok[r] == 1)
    refused.extend(r for r in range(n) if target[r] >= 0 and ok[r] != 1)
    return MoveOutcome(moved=moved, refused=tuple(sorted(refused)))


def occupancy_problem(pos: Sequence[int], occ: Sequence[int], free: Sequence[bool]) -> str | None:
    """What is wrong with robots at cells ``pos`` and the occupancy table ``occ`` (None: nothing)."""
    if len(set(pos)) != len(pos):
        shared = sorted({c for c in pos if pos.count(c) > 1})
        return f"two robots share a cell (cell {shared[0]})"
    for r, c in enumerate(pos):
        if not free[c]:
            return f"robot {r} stands on a wall (cell {c})"
        if occ[c] != r:
            return f"robot {r} at cell {c} disagrees with the occupancy table"
    return None
