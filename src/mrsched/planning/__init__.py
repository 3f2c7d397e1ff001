"""Multi-robot path planning: space-time A*, CBS and ECBS, one-shot and lifelong (docs/design.md §3)."""

from __future__ import annotations

from typing import Any

from mrsched.errors import InputError
from mrsched.planning.lifelong import LifelongPlanner, PlanRequest, PlanResult
from mrsched.planning.planners import AStarPlanner, CBSPlanner, ECBSPlanner

PLANNERS: dict[str, type[LifelongPlanner]] = {"astar": AStarPlanner, "cbs": CBSPlanner, "ecbs": ECBSPlanner}


def make_planner(name: str, **options: Any) -> LifelongPlanner:
    """Build the lifelong planner registered as ``name``; ``InputError`` for an unknown name, an option it does
    not take or a bad value (checked by :func:`mrsched.planning.options.planner_options`).

    To add a planner, put its class in :data:`PLANNERS` (see docs/writing-a-planner.md).
    """
    from mrsched.planning.options import planner_options

    cls = PLANNERS.get(name)
    if cls is None:
        raise InputError(f"unknown planner {name!r}; valid: {', '.join(sorted(PLANNERS))}")
    options = planner_options(name, **options)
    try:
        return cls(**options)
    except (TypeError, ValueError) as e:
        raise InputError(f"bad options for planner {name!r}: {e}") from None


__all__ = ["PLANNERS", "LifelongPlanner", "PlanRequest", "PlanResult", "make_planner"]
