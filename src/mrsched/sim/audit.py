"""Where every task is: the check that none is lost, and why each unfinished one is not done."""

from __future__ import annotations

from typing import Any

from mrsched.sim.disruption import Disruptions
from mrsched.sim.state import DropPoints, Fleet, TaskBook
from mrsched.sim.view import RobotState


def tasks_lost(fleet: Fleet, book: TaskBook) -> int:
    """Released tasks that are neither done nor held by exactly one robot (queue or current task): always 0."""
    held: dict[int, int] = {}
    for r in range(fleet.n):
        for k in [*fleet.queue[r], *([fleet.cur_task[r]] if fleet.cur_task[r] >= 0 else [])]:
            held[k] = held.get(k, 0) + 1
    for task in book.held:  # held back by the allocator for the operator (tasks/override.py)
        held[task.id] = held.get(task.id, 0) + 1
    return sum(1 for k in range(book.next_task) if book.records[k].transfer_end_s is None and held.get(k) != 1)


def unfinished(fleet: Fleet, drops: DropPoints, book: TaskBook, faults: Disruptions) -> list[dict[str, Any]]:
    """Each task not done yet, with where it is and why it is not done."""
    out = []
    for k in range(len(book.tasks)):
        rec = book.records[k]
        if rec.done:
            continue
        r = rec.robot
        if k >= book.next_task:
            reason = "not released yet"
        elif r < 0:
            reason = "never allocated"
        elif fleet.cur_task[r] != k:
            reason = f"queued behind task {fleet.cur_task[r]} at M{r + 1}" + (" (broken)" if fleet.broken[r] else "")
        else:
            st = fleet.state[r]
            j = book.tasks[k].drop
            reason = f"M{r + 1} {st.label}"
            if fleet.broken[r]:
                reason += ", robot broken"
            if drops.down[j] and st in (RobotState.IN_BAY, RobotState.SERVING, RobotState.HOLDING):
                reason += f", D{j + 1} down"
            if faults.held(r) and not fleet.broken[r]:
                reason += ", held by blocked cells"
        out.append({"task": k, "robot": r, "reason": reason})
    return out
