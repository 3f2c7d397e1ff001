"""Drop-point schedulers by name: FCFS, rate-monotonic, min-interference, DARTS, oracle, cμ (docs/design.md §5)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from mrsched.errors import InputError
from mrsched.scheduling.base import Scheduler, SchedulerContext, WaitingRobot, fcfs_key
from mrsched.scheduling.cmu import CMuScheduler
from mrsched.scheduling.darts import DartsFullScheduler, DartsScheduler, OracleScheduler, darts_order
from mrsched.scheduling.fcfs import FCFSScheduler
from mrsched.scheduling.min_interference import MinInterferenceScheduler, min_interference_key
from mrsched.scheduling.override import OverrideScheduler
from mrsched.scheduling.rate_monotonic import RateMonotonicScheduler

#: Canonical name → scheduler class; ``oracle`` is built with ``true_p``.
SCHEDULERS: dict[str, Callable[..., Scheduler]] = {
    "fcfs": FCFSScheduler,
    "rm": RateMonotonicScheduler,
    "mi": MinInterferenceScheduler,
    "darts": DartsScheduler,
    "darts-full": DartsFullScheduler,
    "oracle": OracleScheduler,
    "cmu": CMuScheduler,
}

#: Other accepted spellings.
ALIASES: dict[str, str] = {
    "rate-monotonic": "rm",
    "min-interference": "mi",
    "first-come-first-served": "fcfs",
    "darts-full-info": "darts-full",
}

# Options each scheduler accepts through make_scheduler (the CLI passes them as strings).
_OPTIONS: dict[str, tuple[str, ...]] = {
    "fcfs": (),
    "rm": ("period",),
    "mi": (),
    "darts": ("agents", "epsilon", "prior", "discount", "shared", "history", "scope", "lookahead"),
    "darts-full": ("prior", "discount", "history", "scope", "lookahead"),
    "oracle": ("history", "lookahead"),
    "cmu": ("known", "scope", "prior"),
}


def register_scheduler(name: str, factory: Callable[..., Scheduler], options: Sequence[str] = ()) -> None:
    """Make ``factory`` (a Scheduler class or a function returning one) buildable as ``make_scheduler(name)``.

    ``options`` are the keyword options it accepts. A name already registered (or an alias) is refused.
    """
    key = str(name).strip().lower().replace("_", "-")
    if not key or ":" in key:
        raise InputError(f"a scheduler name must be non-empty and without ':', got {name!r}")
    if key in SCHEDULERS or key in ALIASES:
        raise InputError(f"scheduler {key!r} is already registered")
    SCHEDULERS[key] = factory
    _OPTIONS[key] = tuple(options)


def canonical_name(name: str) -> str:
    """The registry key for ``name`` (case, ``_`` and aliases forgiven); InputError listing valid names."""
    key = str(name).strip().lower().replace("_", "-")
    key = ALIASES.get(key, key)
    if key not in SCHEDULERS:
        valid = ", ".join(sorted(SCHEDULERS)) + " (aliases: " + ", ".join(sorted(ALIASES)) + ")"
        raise InputError(f"unknown scheduler {name!r}; valid names: {valid}")
    return key


def parse_scheduler_spec(text: str) -> tuple[str, tuple[tuple[str, str], ...]]:
    """``"darts"`` or ``"darts:discount=0.95:epsilon=0.05"`` → (registry name, ((key, value), ...)) as CLI strings."""
    head, *opts = [p.strip() for p in text.split(":")]
    options: list[tuple[str, str]] = []
    for opt in opts:
        key, eq, value = opt.partition("=")
        if not eq or not key.strip() or not value.strip():
            raise InputError(f"bad scheduler option {opt!r} in {text!r}; use name:key=value")
        options.append((key.strip(), value.strip()))
    return canonical_name(head), tuple(options)


def make_scheduler(name: str, *, true_p: Sequence[float] | None = None, **options: Any) -> Scheduler:
    """Build the scheduler called ``name`` with ``options``; ``true_p`` is used by ``oracle`` only."""
    key = canonical_name(name)
    unknown = sorted(set(options) - set(_OPTIONS[key]))
    if unknown:
        accepted = ", ".join(_OPTIONS[key]) or "none"
        raise InputError(
            f"scheduler {key!r} does not take option(s) {', '.join(unknown)}; accepted: {accepted}"
        )
    if key == "oracle":
        return OracleScheduler(true_p, **options)  # type: ignore[arg-type]
    if key == "cmu":
        return CMuScheduler(true_p, **options)
    return SCHEDULERS[key](**options)


__all__ = [
    "ALIASES",
    "SCHEDULERS",
    "CMuScheduler",
    "DartsFullScheduler",
    "DartsScheduler",
    "FCFSScheduler",
    "MinInterferenceScheduler",
    "OracleScheduler",
    "OverrideScheduler",
    "RateMonotonicScheduler",
    "Scheduler",
    "SchedulerContext",
    "WaitingRobot",
    "canonical_name",
    "darts_order",
    "fcfs_key",
    "make_scheduler",
    "min_interference_key",
    "register_scheduler",
]
