"""Drop-point schedulers by name: FCFS, rate-monotonic, min-interference, DARTS, oracle, cμ (docs/design.md §5).

Each scheduler is registered under kind ``scheduler`` of :mod:`mrsched.registry` with its options declared once
(a frozen dataclass); adding one is one line, e.g. ``register_scheduler("busiest", BusiestGroupFirst, BusiestOptions)``
(docs/writing-a-scheduler.md).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from mrsched import registry
from mrsched.scheduling.base import Scheduler, SchedulerContext, WaitingRobot, fcfs_key
from mrsched.scheduling.cmu import CMuOptions, CMuScheduler
from mrsched.scheduling.darts import (
    DartsFullOptions,
    DartsFullScheduler,
    DartsOptions,
    DartsScheduler,
    OracleOptions,
    OracleScheduler,
    darts_order,
)
from mrsched.scheduling.fcfs import FCFSScheduler
from mrsched.scheduling.min_interference import MinInterferenceScheduler, min_interference_key
from mrsched.scheduling.override import OverrideScheduler
from mrsched.scheduling.rate_monotonic import RateMonotonicOptions, RateMonotonicScheduler


def _with_options(cls: type[Scheduler]) -> Callable[..., Scheduler]:
    """The registry factory of a scheduler class ``cls(options)`` (the context's ``true_p`` is not its business)."""

    def build(*options: Any, true_p: Sequence[float] | None = None) -> Scheduler:
        return cls(*options)

    build.__doc__ = cls.__doc__
    return build


def _oracle(options: OracleOptions, true_p: Sequence[float] | None = None) -> Scheduler:
    return OracleScheduler(true_p, options)  # type: ignore[arg-type]


def register_scheduler(name: str, factory: Callable[..., Scheduler], options: type | None = None, *,
                       aliases: tuple[str, ...] = ()) -> None:
    """Make ``factory`` (a Scheduler class, or a function returning one) buildable as ``make_scheduler(name)``.

    ``options`` is its frozen options dataclass (``factory(options)`` builds it; ``None``: it takes none); a
    factory that wants the true pickup probabilities takes a keyword ``true_p``. A name already registered (or an
    alias) is refused.
    """
    try:
        wants_true_p = "true_p" in inspect.signature(factory).parameters
    except (TypeError, ValueError):
        wants_true_p = False
    registry.register("scheduler", name, factory if wants_true_p else _with_options(factory), options,
                      aliases=aliases, doc=((factory.__doc__ or "").strip().splitlines() or [""])[0])


register_scheduler("fcfs", FCFSScheduler, aliases=("first-come-first-served",))
register_scheduler("rm", RateMonotonicScheduler, RateMonotonicOptions, aliases=("rate-monotonic",))
register_scheduler("mi", MinInterferenceScheduler, aliases=("min-interference",))
register_scheduler("darts", DartsScheduler, DartsOptions)
register_scheduler("darts-full", DartsFullScheduler, DartsFullOptions, aliases=("darts-full-info",))
register_scheduler("oracle", _oracle, OracleOptions)


def _cmu(options: CMuOptions, true_p: Sequence[float] | None = None) -> Scheduler:
    return CMuScheduler(true_p, options)


register_scheduler("cmu", _cmu, CMuOptions)


class _Schedulers(Mapping[str, Any]):
    """The registered schedulers, name → factory (a live, read-only view of the registry)."""

    def __getitem__(self, name: str) -> Any:
        return registry.factories("scheduler")[name]

    def __iter__(self):  # type: ignore[no-untyped-def]
        return iter(registry.names("scheduler"))

    def __len__(self) -> int:
        return len(registry.names("scheduler"))


#: Name → scheduler factory (read-only; add one with :func:`register_scheduler`).
SCHEDULERS: Mapping[str, Any] = _Schedulers()


def __getattr__(name: str) -> Any:
    if name == "ALIASES":  # other accepted spellings, alias → name
        return registry.aliases("scheduler")
    raise AttributeError(name)


def canonical_name(name: str) -> str:
    """The registry name for ``name`` (case, ``_`` and aliases forgiven); ``OptionError`` naming the nearest."""
    return registry.entry("scheduler", name).name


def parse_scheduler_spec(text: str) -> tuple[str, tuple[tuple[str, str], ...]]:
    """``"darts"`` or ``"darts:discount=0.95:epsilon=0.05"`` → (registry name, ((key, value), ...)) as written."""
    head, options = registry.parse_spec(text, "scheduler")
    return canonical_name(head), tuple(options.items())


def scheduler_options(spec: str, **given: Any) -> Any:
    """The checked options object of the scheduler ``spec`` (its inline options and ``given``)."""
    name, inline = registry.parse_spec(spec, "scheduler")
    return registry.options("scheduler", name, inline, given)


def make_scheduler(name: str, *, true_p: Sequence[float] | None = None, **options: Any) -> Scheduler:
    """Build the scheduler ``name`` (or ``"name:key=value"``) with ``options``; ``true_p`` is used by ``oracle``."""
    return registry.make("scheduler", name, context={"true_p": true_p}, **options)


__all__ = [
    "ALIASES",
    "SCHEDULERS",
    "CMuOptions",
    "CMuScheduler",
    "DartsFullOptions",
    "DartsFullScheduler",
    "DartsOptions",
    "DartsScheduler",
    "FCFSScheduler",
    "MinInterferenceScheduler",
    "OracleOptions",
    "OracleScheduler",
    "OverrideScheduler",
    "RateMonotonicOptions",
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
    "scheduler_options",
]
