"""Multi-robot path planning: space-time A*, CBS and ECBS, one-shot and lifelong (docs/design.md §3)."""

from __future__ import annotations

from typing import Any

from mrsched.errors import InputError
from mrsched.planning.lifelong import LifelongPlanner, PlanRequest, PlanResult
from mrsched.planning.pibt import PIBTPlanner
from mrsched.planning.planners import AStarPlanner, CBSPlanner, ECBSPlanner

PLANNERS: dict[str, type[LifelongPlanner]] = {"astar": AStarPlanner, "cbs": CBSPlanner, "ecbs": ECBSPlanner,
                                              "pibt": PIBTPlanner}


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


def register_planner(name: str, cls: type[LifelongPlanner]) -> None:
    """Make ``cls`` buildable as ``make_planner(name, **options)``; a name already registered is refused."""
    if not isinstance(name, str) or not name or name != name.strip():
        raise InputError(f"a planner name must be a non-empty string without spaces, got {name!r}")
    if name in PLANNERS:
        raise InputError(f"planner {name!r} is already registered")
    if not (isinstance(cls, type) and issubclass(cls, LifelongPlanner)):
        raise InputError(f"{cls!r} is not a LifelongPlanner subclass")
    PLANNERS[name] = cls


__all__ = ["PLANNERS", "LifelongPlanner", "PlanRequest", "PlanResult", "make_planner", "register_planner"]
