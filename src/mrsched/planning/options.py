"""Planner options for ``mrsched run``, ``mrsched bench`` and the live supervisor, read from the declarations.

Each planner declares its options once, as a frozen dataclass registered with it (:mod:`mrsched.registry`);
this module only asks the registry. A value of ``None`` means "not given" (the planner's default applies); a
value that is given must be one the planner takes, or it is refused with one line naming the field
(``planner.w``, ``planner.max_expansions``) — never dropped. ``w`` is the suboptimality bound of every planner
that has one (``ecbs``, ``wecbs``). Which flag sets a field is the command line's business, not this module's.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from typing import Any

from mrsched import registry
from mrsched.planning.cbs import CBSOptions
from mrsched.planning.ecbs import ECBSOptions


def accepted_options(planner: str) -> frozenset[str]:
    """The option names the lifelong planner ``planner`` (``"wecbs"`` or ``"wecbs:window=8"``) declares."""
    e = registry.entry("planner", registry.parse_spec(planner, "planner")[0])
    return frozenset(f.name for f, _ in registry.fields(e.options)) if e.options is not None else frozenset()


def planner_options(planner: str, **given: Any) -> dict[str, Any]:
    """The options in ``given`` (``None`` values dropped) checked against ``planner``'s declaration and converted
    to the declared types; ``OptionError`` naming the field for an option it does not take or a bad value."""
    name, inline = registry.parse_spec(planner, "planner")
    opts = registry.options("planner", name, inline, given)
    return {k: getattr(opts, k) for k, v in given.items() if v is not None}


#: The same as :func:`planner_options` (the command line passes ``time_limit_s`` and ``w`` like any caller).
cli_planner_options = planner_options


def check_options(planner: str, options: dict[str, Any]) -> dict[str, Any]:
    """``planner_options`` for an options dict already assembled (a SimConfig's, a scenario file's)."""
    return planner_options(planner, **options)


def grid_planner_options(planners: Iterable[str], **given: Any) -> dict[str, dict[str, Any]]:
    """Options for each planner of a benchmark grid: a given option goes to every planner that takes it.

    In a grid the planners differ, so an option applies where it can (``w`` to ECBS, not to CBS); an option that no
    planner of the grid takes is refused (``OptionError`` for field ``planner.<option>``), as is a bad value.
    """
    plist = list(planners)
    out: dict[str, dict[str, Any]] = {p: {} for p in plist}
    for key, value in given.items():
        if value is None:
            continue
        takers = [p for p in plist if key in accepted_options(p)]
        if not takers:
            raise registry.OptionError(f"{key} applies to none of the planners {', '.join(plist)}",
                                       kind="planner", key=key, inline=False)
        for p in takers:
            out[p].update(planner_options(p, **{key: value}))
    return out


def _tagged(cls: type, tag: str) -> tuple[str, ...]:
    return tuple(f.name for f, _ in registry.fields(cls) if f.metadata.get(tag))


#: The high-level techniques of the one-shot searches (docs/planning-eecbs.md), each switched on (1) or off (0)
#: in the ``name:key=value`` form, e.g. ``mrsched plan --planner cbs:wdg=1`` or ``ecbs:ees=1:bypass=1``; read from
#: the fields tagged ``technique`` of :class:`~mrsched.planning.cbs.CBSOptions` and
#: :class:`~mrsched.planning.ecbs.ECBSOptions`.
TECHNIQUES: dict[str, tuple[str, ...]] = {"cbs": _tagged(CBSOptions, "technique"),
                                          "ecbs": _tagged(ECBSOptions, "technique")}
#: What ``mrsched plan`` switches on when not told otherwise (the fields tagged ``plan_default``): only what the
#: ablation showed helps (docs/planning-eecbs.md: corridor reasoning cuts CBS's nodes on both benchmark maps;
#: rectangle reasoning takes the warehouse map from 8/12 to 12/12 solved in 30 s with it; target conflicts first,
#: target claims and disjoint splitting solve random-32-32-20 scenario 1 with 50 agents, 21 of the 24 benchmark
#: instances). ``cbs:corridor=0`` etc. turn them off; the library's ``cbs()``/``solve()`` and the lifelong
#: planners keep every new technique off.
PLAN_DEFAULTS: dict[str, dict[str, bool]] = {"cbs": {k: True for k in _tagged(CBSOptions, "plan_default")}}
#: The ICBS improvements ``cbs-plain`` switches off (Sharon et al. 2015 as published).
PLAIN: dict[str, bool] = {f.name: False for f, _ in registry.fields(CBSOptions) if f.metadata.get("plain") is False}


def technique_options(planner: str, given: dict[str, Any]) -> dict[str, bool]:
    """The checked technique switches for one-shot ``planner`` (``OptionError`` naming the field otherwise).

    A key the planner does not take is refused (listing the ones it does), never dropped; values are 0/1 (or
    true/false, on/off, yes/no).
    """
    takes = TECHNIQUES.get(planner, ())
    out: dict[str, bool] = {}
    for key, value in given.items():
        if key not in takes:
            raise registry.OptionError(f"{key!r} is not a technique of {planner!r}{registry.suggest(key, list(takes))}",
                                       kind="solver", component=planner, key=key, takes=takes)
        f = next(f for f, _ in registry.fields(CBSOptions if planner == "cbs" else ECBSOptions) if f.name == key)
        try:
            out[key] = registry.convert(f, bool, value)
        except registry.BadOption:
            raise registry.OptionError(f"must be 0 or 1, got {value!r}", kind="solver", component=planner,
                                       key=key) from None
    return out


def options_record(opts: Any) -> dict[str, Any]:
    """Every field of an options object, as a run records it."""
    return registry.record(opts) if dataclasses.is_dataclass(opts) else dict(opts or {})


__all__ = ["PLAIN", "PLAN_DEFAULTS", "TECHNIQUES", "accepted_options", "check_options",
           "cli_planner_options", "grid_planner_options", "options_record", "planner_options", "technique_options"]
