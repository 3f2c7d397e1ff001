"""Conformance checks a user runs against their own implementation (like Gymnasium's environment checker).

``check_scheduler(obj)`` runs the Scheduler contract (docs/writing-a-scheduler.md); ``check_planner(obj)`` the
Planner contract (docs/writing-a-planner.md). Each raises an ``AssertionError`` naming the first rule broken.
"""

from __future__ import annotations

from typing import Any

from mrsched.checks.scheduler import SchedulerContractError, check_scheduler


def check_planner(obj: Any, *args: Any, **kwargs: Any) -> Any:
    """Run the Planner contract against ``obj`` (see :mod:`mrsched.checks.planner`)."""
    from mrsched.checks.planner import check_planner as _check_planner

    return _check_planner(obj, *args, **kwargs)


__all__ = ["SchedulerContractError", "check_planner", "check_scheduler"]
