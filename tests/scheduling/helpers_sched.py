"""Tiny hand-built contexts and queues shared by the scheduler tests."""

from __future__ import annotations

from mrsched.scheduling.base import SchedulerContext, WaitingRobot

PAPER_SIZES = (4, 4, 3, 3, 6)  # Ψ1..Ψ5 = M1–4, M5–8, M9–11, M12–14, M15–20 (docs/design.md §1)
PAPER_P = (0.30, 0.10, 0.05, 0.05, 0.50)


def paper_context(cycle=None, backlog=None) -> SchedulerContext:
    """The paper warehouse's 20 robots in five groups, three drop points."""
    robot_group = [g for g, n in enumerate(PAPER_SIZES) for _ in range(n)]
    return SchedulerContext(
        n_groups=5,
        n_drops=3,
        robot_group=robot_group,
        cycle_time_s=list(cycle) if cycle is not None else [100.0] * 20,
        backlog=list(backlog) if backlog is not None else [0] * 20,
    )


def waiting(ctx: SchedulerContext, *robots_and_arrivals: tuple[int, float]) -> list[WaitingRobot]:
    """Waiting robots (robot id, arrival) with their true group; task id = 100 + robot."""
    return [WaitingRobot(robot=r, group=ctx.robot_group[r], arrival_s=a, task=100 + r) for r, a in robots_and_arrivals]
