"""Multi-robot path planning: space-time A*, CBS and ECBS, one-shot and lifelong (docs/design.md §3).

The lifelong planners the simulator calls are registered here under kind ``planner`` of
:mod:`mrsched.registry` (the one-shot solvers of ``mrsched plan``, kind ``solver``, in
:mod:`mrsched.planning.solve`); each declares its options once, as a frozen dataclass.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from mrsched import registry
from mrsched.planning.lifelong import LifelongPlanner, PlanRequest, PlanResult
from mrsched.planning.pibt import PIBTOptions, PIBTPlanner
from mrsched.planning.planners import (
    AStarOptions,
    AStarPlanner,
    CBSPlanner,
    CBSPlannerOptions,
    ECBSPlanner,
    ECBSPlannerOptions,
)
from mrsched.planning.wecbs import WindowedECBSOptions, WindowedECBSPlanner

registry.register("planner", "astar", AStarPlanner, AStarOptions,
                  doc="independent space-time A* per robot; conflicts resolved at execution")
registry.register("planner", "cbs", CBSPlanner, CBSPlannerOptions,
                  doc="optimal CBS per call, prioritized fallback on its budget")
registry.register("planner", "ecbs", ECBSPlanner, ECBSPlannerOptions,
                  doc="ECBS(w) per call, prioritized fallback on its budget")
registry.register("planner", "pibt", PIBTPlanner, PIBTOptions, doc="PIBT, one step for every robot per call")
registry.register("planner", "wecbs", WindowedECBSPlanner, WindowedECBSOptions,
                  doc="windowed ECBS(w) (RHCR): conflicts count within the first window steps",
                  renamed={"bound": "w"})
registry.refuse("planner", "prioritized", "prioritized planning is the one-shot solver of `mrsched plan`; in a run "
                "use astar (independent A*) or cbs/ecbs (whose fallback is prioritized planning)")
registry.refuse("planner", "lacam", "LaCAM is a one-shot solver of `mrsched plan`; lifelong planners: "
                "astar, cbs, ecbs, pibt, wecbs")
registry.refuse("planner", "cbs-plain", "cbs-plain is a one-shot solver of `mrsched plan`; in a run use cbs")


class _Planners(Mapping[str, Any]):
    """The registered lifelong planners, name → class (a live, read-only view of the registry)."""

    def __getitem__(self, name: str) -> Any:
        return registry.factories("planner")[name]

    def __iter__(self):  # type: ignore[no-untyped-def]
        return iter(registry.names("planner"))

    def __len__(self) -> int:
        return len(registry.names("planner"))


#: Name → lifelong planner class (read-only; add one with :func:`register_planner`).
PLANNERS: Mapping[str, Any] = _Planners()


def parse_planner_spec(text: str) -> tuple[str, dict[str, Any]]:
    """``"wecbs"`` or ``"wecbs:window=10:h=5"`` → (name, options, numbers parsed); the registry's spec form."""
    name, raw = registry.parse_spec(text, "planner")
    return name, {k: _number(v) for k, v in raw.items()}


def _number(text: str) -> Any:
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            continue
    return text


def make_planner(name: str, **options: Any) -> LifelongPlanner:
    """The lifelong planner ``name`` (``"ecbs"`` or ``"ecbs:w=1.2"``) with ``options`` (``None`` = not given).

    ``OptionError`` (an ``InputError``) names the field — ``planner`` or ``planner.<option>`` — for an unknown name,
    an option it does not take, or a bad value. To add a planner see docs/writing-a-planner.md.
    """
    return registry.make("planner", name, **options)


def planner_options(spec: str, **given: Any) -> Any:
    """The checked options object of the planner ``spec`` (its inline options and ``given``)."""
    name, inline = registry.parse_spec(spec, "planner")
    return registry.options("planner", name, inline, given)


def register_planner(name: str, cls: type[LifelongPlanner], options: type | None = None) -> None:
    """Make ``cls`` buildable as ``make_planner(name, ...)``; ``options`` is its frozen options dataclass
    (``cls(options)`` builds it; ``None``: it takes none). A name already registered is refused."""
    if not (isinstance(cls, type) and issubclass(cls, LifelongPlanner)):
        raise registry.OptionError(f"{cls!r} is not a LifelongPlanner subclass", kind="planner", component=name)
    registry.register("planner", name, cls, options)


__all__ = ["PLANNERS", "AStarOptions", "CBSPlannerOptions", "ECBSPlannerOptions", "LifelongPlanner", "PIBTOptions",
           "PlanRequest", "PlanResult", "WindowedECBSOptions", "make_planner", "parse_planner_spec",
           "planner_options", "register_planner"]
