"""Multi-robot path planning: space-time A*, CBS and ECBS, one-shot and lifelong (docs/design.md §3)."""

from __future__ import annotations

from typing import Any

from mrsched.errors import InputError
from mrsched.planning.lifelong import LifelongPlanner, PlanRequest, PlanResult
from mrsched.planning.pibt import PIBTPlanner
from mrsched.planning.planners import AStarPlanner, CBSPlanner, ECBSPlanner
from mrsched.planning.wecbs import WindowedECBSPlanner

PLANNERS: dict[str, type[LifelongPlanner]] = {"astar": AStarPlanner, "cbs": CBSPlanner, "ecbs": ECBSPlanner,
                                              "pibt": PIBTPlanner, "wecbs": WindowedECBSPlanner}


def parse_planner_spec(text: str) -> tuple[str, dict[str, Any]]:
    """``"wecbs"`` or ``"wecbs:w=10:h=5"`` (``,`` also separates) → (registry name, options; numbers parsed).

    The same ``name:key=value`` form as the schedulers (:func:`mrsched.scheduling.parse_scheduler_spec`).
    """
    head, _, rest = text.partition(":")
    options: dict[str, Any] = {}
    for opt in (o.strip() for o in rest.replace(",", ":").split(":") if rest):
        key, eq, value = opt.partition("=")
        if not eq or not key.strip() or not value.strip():
            raise InputError(f"bad planner option {opt!r} in {text!r}; use name:key=value", where="--planner")
        if key.strip() in options:
            raise InputError(f"planner option {key.strip()!r} given twice in {text!r}", where="--planner")
        value = value.strip()
        for conv in (int, float):
            try:
                options[key.strip()] = conv(value)
                break
            except ValueError:
                continue
        else:
            options[key.strip()] = value
    return head.strip(), options


def make_planner(name: str, **options: Any) -> LifelongPlanner:
    """Build the lifelong planner registered as ``name``; ``InputError`` for an unknown name, an option it does
    not take or a bad value (checked by :func:`mrsched.planning.options.planner_options`).

    To add a planner, put its class in :data:`PLANNERS` (see docs/writing-a-planner.md).
    """
    from mrsched.planning.options import accepted_options, planner_options

    name, spec = parse_planner_spec(name)
    cls = PLANNERS.get(name)
    if cls is None:
        raise InputError(f"unknown planner {name!r}; valid: {', '.join(sorted(PLANNERS))}")
    # Options in the name ("wecbs:w=10:h=5") are the planner's own words (its constructor checks their values);
    # options given beside it come from flags and are checked under the flag's name.
    accepted = accepted_options(name)
    for key in spec:
        if accepted is not None and key not in accepted:
            raise InputError(f"planner {name!r} takes no option {key!r} (it takes {', '.join(sorted(accepted))})",
                             where="--planner")
    options = {**spec, **planner_options(name, **{k: v for k, v in options.items() if k not in spec})}
    try:
        return cls(**options)
    except (TypeError, ValueError) as e:
        raise InputError(f"bad options for planner {name!r}: {e}", where="--planner") from None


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
