"""Planner options, built and checked in one place for ``mrsched run``, ``mrsched bench`` and the live supervisor.

The rule that tells defaults from choices: a value of ``None`` means "not given", and the planner's own default
applies; a value that is given must be one the planner takes, or it is refused with one line (``InputError``
naming the flag) — never dropped. So ``mrsched run --planner cbs`` works (``--w`` is not given), and
``mrsched run --planner cbs --w 1.2`` is refused. ``time_limit_s`` (the per-call safety deadline, which the
simulator also uses) is taken by every lifelong planner. Which options a planner takes is read from its
constructor's signature, so a newly registered planner needs no entry here; the values of the options listed in
:data:`OPTIONS` are checked here, any other option by the planner itself.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from mrsched.errors import InputError


@dataclass(frozen=True)
class Option:
    """A planner option the command line sets: its flag and what a valid value is."""

    flag: str
    ok: Callable[[Any], bool]
    expect: str


def _number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _count(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 1


OPTIONS: dict[str, Option] = {
    "w": Option("--w", lambda v: _number(v) and v >= 1.0, "a number >= 1"),
    "bound": Option("--w", lambda v: _number(v) and v >= 1.0, "a number >= 1"),
    "time_limit_s": Option("--time-limit", lambda v: _number(v) and v > 0, "a positive number of seconds"),
    "max_nodes": Option("--max-nodes", _count, "a positive integer"),
    "max_expansions": Option("--max-expansions", _count, "a positive integer"),
    "search_share": Option("--search-share", lambda v: _number(v) and 0 < v <= 1, "a number in (0, 1]"),
}


def _flag(name: str) -> str:
    opt = OPTIONS.get(name)
    return opt.flag if opt is not None else name


def accepted_options(planner: str) -> frozenset[str] | None:
    """The option names the lifelong planner ``planner`` takes (``None``: it takes any keyword)."""
    from mrsched.planning import PLANNERS

    planner = planner.partition(":")[0]  # "wecbs:w=10:h=5": the options after the name are the planner's own
    cls = PLANNERS.get(planner)
    if cls is None:
        raise InputError(f"unknown planner {planner!r}; valid: {', '.join(sorted(PLANNERS))}", where="--planner")
    params = inspect.signature(cls.__init__).parameters.values()
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params):
        return None
    return frozenset(p.name for p in params if p.name != "self" and p.kind is not inspect.Parameter.VAR_POSITIONAL)


def bound_option(planner: str) -> str:
    """The name under which ``planner`` takes the command line's ``--w`` (the suboptimality bound).

    ``w`` for ECBS; a planner whose ``w`` means something else (windowed ECBS: the window, as in RHCR) names its
    bound in a class attribute ``bound_option``, so ``--w`` keeps one meaning everywhere.
    """
    from mrsched.planning import PLANNERS

    return getattr(PLANNERS.get(planner.partition(":")[0]), "bound_option", "w")


def cli_planner_options(planner: str, *, time_limit_s: float | None = None, w: float | None = None) -> dict[str, Any]:
    """:func:`planner_options` from the command line's flags: ``--w`` goes to the planner's bound option."""
    return planner_options(planner, time_limit_s=time_limit_s, **{bound_option(planner): w})


def check_value(name: str, value: Any) -> None:
    """``InputError`` naming the flag if ``value`` is not a valid value of option ``name``."""
    opt = OPTIONS.get(name)
    if opt is not None and not opt.ok(value):
        raise InputError(f"must be {opt.expect}, got {value!r}", where=opt.flag)


def planner_options(planner: str, **given: Any) -> dict[str, Any]:
    """The validated options of lifelong planner ``planner`` from ``given`` (``None`` values = not given).

    Raises ``InputError`` for an unknown planner, a value out of range, or an option the planner does not take.
    """
    accepted = accepted_options(planner)
    out: dict[str, Any] = {}
    for name, value in given.items():
        if value is None:
            continue
        if accepted is not None and name not in accepted:
            takes = ", ".join(_flag(a) for a in sorted(accepted)) or "no options"
            raise InputError(f"does not apply to planner {planner!r} (it takes {takes})", where=_flag(name))
        check_value(name, value)
        out[name] = value
    return out


def grid_planner_options(planners: Iterable[str], **given: Any) -> dict[str, dict[str, Any]]:
    """Options for each planner of a benchmark grid: a given option goes to every planner that takes it.

    In a grid the planners differ, so an option applies where it can (``--w`` to ECBS, not to CBS); an option
    that no planner of the grid takes is refused (``InputError``), as is a bad value.
    """
    plist = list(planners)
    out: dict[str, dict[str, Any]] = {p: {} for p in plist}
    for name, value in given.items():
        if value is None:
            continue
        check_value(name, value)
        key = {p: bound_option(p) if name == "w" else name for p in plist}  # --w: each planner's bound
        takers = [p for p in plist if (acc := accepted_options(p)) is None or key[p] in acc]
        if not takers:
            raise InputError(f"applies to none of the planners {', '.join(plist)}", where=_flag(name))
        for p in takers:
            out[p][key[p]] = value
    return out


def check_options(planner: str, options: dict[str, Any]) -> dict[str, Any]:
    """``planner_options`` for an options dict already assembled (a SimConfig's, a scenario file's)."""
    return planner_options(planner, **options)


#: The high-level techniques of the one-shot searches (docs/planning-eecbs.md), each switched on (1) or off (0)
#: in the ``name:key=value`` form, e.g. ``mrsched plan --planner cbs:wdg=1`` or ``ecbs:ees=1:bypass=1``.
TECHNIQUES: dict[str, tuple[str, ...]] = {
    "cbs": ("prioritize", "bypass", "heuristic", "target_reasoning", "wdg", "corridor", "rectangle", "disjoint",
            "target_first", "target_claim"),
    "ecbs": ("prioritize", "bypass", "ees", "target_reasoning"),
}
#: What ``mrsched plan`` switches on when not told otherwise: only what the ablation showed helps
#: (docs/planning-eecbs.md: corridor reasoning cuts CBS's nodes on both benchmark maps; rectangle reasoning takes
#: the warehouse map from 8/12 to 12/12 solved in 30 s with it; target conflicts first, target claims and disjoint
#: splitting solve random-32-32-20 scenario 1 with 50 agents, 21 of the 24 benchmark instances).
#: ``cbs:corridor=0`` etc. turn them off; the library's ``cbs()``/``solve()`` and the lifelong planners keep every
#: new technique off.
PLAN_DEFAULTS: dict[str, dict[str, bool]] = {"cbs": {"corridor": True, "rectangle": True, "disjoint": True,
                                                     "target_first": True, "target_claim": True}}
_ON = {1: True, 0: False, "true": True, "false": False, "on": True, "off": False, "yes": True, "no": False}


def technique_options(planner: str, given: dict[str, Any], where: str = "--planner") -> dict[str, bool]:
    """The validated technique switches for one-shot ``planner`` (``InputError`` naming the key otherwise).

    A key the planner does not take is refused (listing the ones it does), never dropped; values are 0/1
    (or true/false, on/off, yes/no).
    """
    takes = TECHNIQUES.get(planner, ())
    out: dict[str, bool] = {}
    for key, value in given.items():
        if key not in takes:
            valid = ", ".join(takes) if takes else "no techniques"
            raise InputError(f"{key!r} does not apply to planner {planner!r} (it takes {valid})", where=where)
        on = _ON.get(value.lower() if isinstance(value, str) else value) if not isinstance(value, float) else None
        if on is None:
            raise InputError(f"{key} must be 0 or 1, got {value!r}", where=where)
        out[key] = on
    return out
