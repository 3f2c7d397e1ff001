"""One registry for every swappable component: lifelong planners, one-shot solvers, schedulers and allocators.

A component registers once, the same way whatever its kind::

    register("scheduler", "busiest", BusiestGroupFirst, BusiestOptions)

``Options`` is a frozen dataclass whose fields *are* the component's options: each has a type, a default and,
through :func:`option`, a one-line doc and a range. Everything else is read from that declaration: the spec
parser (``name:key=value``, :func:`parse_spec`), the checks and the one-line errors (:class:`OptionError`, which
names the field, e.g. ``planner.max_expansions``), the documentation tables (:func:`options_table`), and what a
run records (:func:`record`). The factory is called as ``factory(options)`` (``factory()`` for a component
without options), plus the caller's context keywords (e.g. ``true_p`` for the oracle scheduler).

Library code speaks fields, never command-line flags: the CLI maps fields to its flags (``mrsched.cli.voice``).
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import importlib
import math
import re
import types
import typing
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

from mrsched.errors import InputError

#: The kinds of component, and the module whose import registers the built-in ones.
KINDS: dict[str, str] = {
    "planner": "mrsched.planning",
    "solver": "mrsched.planning.solve",
    "scheduler": "mrsched.scheduling",
    "allocator": "mrsched.tasks.allocation",
}
_WHAT = {"planner": "lifelong planner", "solver": "one-shot solver", "scheduler": "scheduler",
         "allocator": "allocator"}


def option(default: Any, doc: str, *, ge: float | None = None, gt: float | None = None, le: float | None = None,
           lt: float | None = None, choices: tuple[Any, ...] | None = None, **tags: Any) -> Any:
    """A dataclass field of an ``Options`` class: its default, one line of doc and the values it takes.

    ``tags`` are kept in the field's metadata for the component's own use (e.g. ``technique=True``).
    """
    meta = {"doc": doc, "ge": ge, "gt": gt, "le": le, "lt": lt, "choices": choices, **tags}
    if isinstance(default, list | dict | set):
        raise TypeError("an option's default must be immutable (use a tuple)")
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class Entry:
    """One registered component."""

    kind: str
    name: str
    factory: Callable[..., Any]
    options: type | None
    doc: str = ""
    renamed: Mapping[str, str] = field(default_factory=dict)  # old option name → its name now


@dataclass(frozen=True)
class Refused:
    """A name that is not (or no longer) one of this kind, and what to use instead."""

    hint: str


class OptionError(InputError):
    """A bad component name, option name or option value; ``field`` is ``kind`` or ``kind.option``.

    ``component`` is the component's name, ``key`` the option (``None`` for the name itself), ``inline`` whether the
    option was written in the spec (``darts:discount=abc``) rather than passed by the caller, and ``takes`` the
    options the component takes when the option is not one of them (the message then ends with
    :func:`takes_text`, a form that works).
    """

    def __init__(self, message: str, *, kind: str, component: str | None = None, key: str | None = None,
                 inline: bool = True, takes: tuple[str, ...] | None = None) -> None:
        self.kind, self.component, self.key, self.inline, self.takes = kind, component, key, inline, takes
        self.base = message
        if takes is not None:
            message += "; it takes " + takes_text(component or kind, takes)
        super().__init__(message, field=kind if key is None else f"{kind}.{key}")


def takes_text(component: str, names: tuple[str, ...], flags: Mapping[str, str] | None = None) -> str:
    """The forms that set ``names``: ``astar:max_expansions=<value>``, or a flag where ``flags`` has one."""
    flags = flags or {}
    rest = [n for n in names if n not in flags]
    parts = []
    if len(rest) == 1:
        parts.append(f"{component}:{rest[0]}=<value>")
    elif rest:
        parts.append(f"{component}:<key>=<value> (key: {', '.join(rest)})")
    parts += [flags[n] for n in names if n in flags]
    return ", ".join(parts) if parts else "no options"


_TABLES: dict[str, dict[str, Entry]] = {k: {} for k in KINDS}
_ALIASES: dict[str, dict[str, str]] = {k: {} for k in KINDS}
_REFUSED: dict[str, dict[str, Refused]] = {k: {} for k in KINDS}
_LOADED: set[str] = set()
_NAME = re.compile(r"^[a-z][a-z0-9_-]*$")


def _kind(kind: str) -> str:
    if kind not in KINDS:
        raise ValueError(f"unknown component kind {kind!r}; kinds: {', '.join(KINDS)}")
    return kind


def _load(kind: str) -> dict[str, Entry]:
    """The table of ``kind``, with the built-in components registered (their module imported once)."""
    if kind not in _LOADED:
        _LOADED.add(kind)
        importlib.import_module(KINDS[_kind(kind)])
    return _TABLES[kind]


def _key(name: str) -> str:
    return str(name).strip().lower()


def register(kind: str, name: str, factory: Callable[..., Any], options: type | None = None, *, doc: str = "",
             aliases: tuple[str, ...] = (), renamed: Mapping[str, str] | None = None) -> None:
    """Make ``factory`` buildable by ``name``: ``make(kind, "name:key=value")``.

    ``options`` is a frozen dataclass (fields with defaults, best declared with :func:`option`) or ``None`` for a
    component without options. ``aliases`` are other accepted spellings of the name; ``renamed`` maps an option's
    old name to its name now (the old one is refused with a pointer). A name already taken is refused.
    """
    table = _TABLES[_kind(kind)]
    key = _key(name)
    if not isinstance(name, str) or not _NAME.match(key) or key != name.strip():
        raise InputError(f"a {_WHAT[kind]} name must be lower-case letters, digits, '-' or '_', got {name!r}",
                         field=kind)
    if options is not None:
        _check_options_class(options)
    if not callable(factory):
        raise InputError(f"the factory of {kind} {name!r} must be callable, got {factory!r}", field=kind)
    for n in (key, *map(_key, aliases)):
        if n in table or n in _ALIASES[kind]:
            raise InputError(f"{_WHAT[kind]} {n!r} is already registered", field=kind)
    table[key] = Entry(kind, key, factory, options, doc or _first_line(factory), dict(renamed or {}))
    for a in aliases:
        _ALIASES[kind][_key(a)] = key


def refuse(kind: str, name: str, hint: str) -> None:
    """Refuse ``name`` as a ``kind`` with ``hint`` (a form that works), e.g. an old or another command's name."""
    _REFUSED[_kind(kind)][_key(name)] = Refused(hint)


def unregister(kind: str, name: str) -> None:
    """Remove a component registered by ``register`` (tests and examples clean up with it)."""
    key = _key(name)
    _TABLES[_kind(kind)].pop(key, None)
    for a in [a for a, k in _ALIASES[kind].items() if k == key]:
        del _ALIASES[kind][a]


def names(kind: str) -> list[str]:
    """The registered names of ``kind``, in registration order."""
    return list(_load(kind))


def aliases(kind: str) -> dict[str, str]:
    """Other accepted spellings of ``kind``'s names: alias → name."""
    _load(kind)
    return dict(_ALIASES[kind])


def factories(kind: str) -> dict[str, Callable[..., Any]]:
    """Name → factory of every registered ``kind`` (a copy)."""
    return {n: e.factory for n, e in _load(kind).items()}


def suggest(word: str, choices: list[str]) -> str:
    """`` (did you mean 'x'?)`` for the nearest of ``choices`` (difflib), or ``""``."""
    close = difflib.get_close_matches(word, choices, n=1, cutoff=0.5)
    return f" (did you mean {close[0]!r}?)" if close else ""


def entry(kind: str, name: str) -> Entry:
    """The component ``name`` of ``kind`` (case and aliases forgiven); ``OptionError`` naming the nearest otherwise."""
    table = _load(kind)
    key = _key(name).replace("_", "-") if _key(name).replace("_", "-") in table else _key(name)
    key = _ALIASES[kind].get(key, _ALIASES[kind].get(key.replace("_", "-"), key))
    if key in table:
        return table[key]
    refused = _REFUSED[kind].get(key)
    if refused is not None:
        raise OptionError(f"{key!r} is not a {_WHAT[kind]} here: {refused.hint}", kind=kind, component=key)
    valid = list(table)
    raise OptionError(f"unknown {_WHAT[kind]} {name!r}{suggest(key, valid + list(_ALIASES[kind]))}; "
                      f"valid: {', '.join(valid)}", kind=kind, component=key)


# --- specs -----------------------------------------------------------------------------------------------
_SPLIT = re.compile(r":|,(?=\s*[A-Za-z_][\w-]*\s*=)")  # ":" always; "," only before another "key="


def parse_spec(text: str, kind: str) -> tuple[str, dict[str, str]]:
    """``"wecbs"`` or ``"wecbs:window=10:h=5"`` → (name as written, {key: value text}); ``OptionError`` if malformed.

    Options are separated by ``:`` (or ``,`` before another ``key=``, so ``darts:prior=2,3`` keeps its comma).
    """
    if not isinstance(text, str) or not text.strip():
        raise OptionError(f"a {_WHAT[_kind(kind)]} name is needed, got {text!r}", kind=kind)
    head, _, rest = text.partition(":")
    head = head.strip()
    options: dict[str, str] = {}
    for part in (p.strip() for p in _SPLIT.split(rest)) if rest else ():
        key, eq, value = part.partition("=")
        key, value = key.strip(), value.strip()
        if not eq or not key or not value:
            raise OptionError(f"bad option {part!r} in {text!r}; write {head}:key=value", kind=kind,
                              component=head)
        if key in options:
            raise OptionError(f"option {key!r} given twice in {text!r}", kind=kind, component=head, key=key)
        options[key] = value
    return head, options


# --- options ---------------------------------------------------------------------------------------------
def _check_options_class(cls: type) -> None:
    if not (dataclasses.is_dataclass(cls) and isinstance(cls, type)):
        raise InputError(f"options must be a frozen dataclass, got {cls!r}")
    if not cls.__dataclass_params__.frozen:  # type: ignore[attr-defined]
        raise InputError(f"options class {cls.__name__} must be frozen (@dataclass(frozen=True))")
    for f in dataclasses.fields(cls):
        if f.default is dataclasses.MISSING:
            raise InputError(f"option {cls.__name__}.{f.name} needs a default")


def fields(options: type) -> Iterator[tuple[dataclasses.Field, Any]]:
    """(field, resolved type) of every option of an ``Options`` class."""
    yield from _fields(options)


@functools.cache
def _fields(options: type) -> tuple[tuple[dataclasses.Field, Any], ...]:
    hints = typing.get_type_hints(options)
    return tuple((f, hints[f.name]) for f in dataclasses.fields(options))


def configure(cls: type, options: Any, changes: Mapping[str, Any]) -> Any:
    """``options`` (or ``cls()``) with ``changes`` applied and checked: how a component takes its options, e.g.
    ``AStarPlanner(AStarOptions(max_expansions=5))`` or ``AStarPlanner(max_expansions=5)``."""
    if options is None:
        return cls(**changes)
    if not isinstance(options, cls):
        raise TypeError(f"options must be {cls.__name__}, got {type(options).__name__}")
    return dataclasses.replace(options, **changes) if changes else options


def _members(tp: Any) -> tuple[Any, ...]:
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        return typing.get_args(tp)
    return (tp,)


def type_text(tp: Any) -> str:
    """A type as a reader writes it: ``int``, ``float | None``, ``float,float``."""
    out = []
    for m in _members(tp):
        if m is type(None):
            out.append("none")
        elif typing.get_origin(m) is tuple:
            out.append(",".join(getattr(a, "__name__", str(a)) for a in typing.get_args(m)))
        else:
            out.append(getattr(m, "__name__", str(m)))
    return " | ".join(out)


_BOOL = {"1": True, "0": False, "true": True, "false": False, "on": True, "off": False, "yes": True, "no": False}


def _as(value: Any, tp: Any) -> Any:
    """``value`` as type ``tp`` (a member of the field's union), or raise ValueError."""
    if tp is type(None):
        if value is None or (isinstance(value, str) and value.strip().lower() in ("none", "null")):
            return None
        raise ValueError
    if tp is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, int) and value in (0, 1):
            return bool(value)
        if isinstance(value, str) and value.strip().lower() in _BOOL:
            return _BOOL[value.strip().lower()]
        raise ValueError
    if tp is int:
        if isinstance(value, bool):
            raise ValueError
        if isinstance(value, int):
            return value
        if isinstance(value, float) and value.is_integer():
            return int(value)
        if isinstance(value, str):
            return int(value.strip())
        raise ValueError
    if tp is float:
        if isinstance(value, bool):
            raise ValueError
        v = float(value.strip()) if isinstance(value, str) else float(value) if isinstance(value, int | float) \
            else None
        if v is None or not math.isfinite(v):
            raise ValueError
        return v
    if tp is str:
        if isinstance(value, str):
            return value.strip()
        raise ValueError
    if typing.get_origin(tp) is tuple:
        args = typing.get_args(tp)
        parts = value.split(",") if isinstance(value, str) else list(value) if isinstance(value, list | tuple) \
            else None
        if parts is None or len(parts) != len(args):
            raise ValueError
        return tuple(_as(p, a) for p, a in zip(parts, args, strict=True))
    if isinstance(tp, type) and isinstance(value, tp):
        return value
    raise ValueError


def _expect(f: dataclasses.Field, tp: Any) -> str:
    """What a valid value of field ``f`` is, in words."""
    m = f.metadata
    if m.get("choices"):
        return "one of " + ", ".join(map(str, m["choices"]))
    words = {"int": "a whole number", "float": "a number", "bool": "0 or 1", "str": "a word", "none": "none"}
    kinds = [words.get(t.strip(), t.strip()) for t in type_text(tp).split("|")]
    if kinds[0] in ("a whole number", "a number") and (rng := range_text(f)):
        kinds[0] += " " + rng
    elif "," in kinds[0]:
        kinds[0] = f"numbers {kinds[0].replace('float', 'a')}"
    return " or ".join(kinds)


def range_text(f: dataclasses.Field) -> str:
    """``>= 1``, ``in (0, 1]`` ... from a field's bounds (``""`` when it has none)."""
    m = f.metadata
    lo = (m.get("ge"), "[") if m.get("ge") is not None else (m.get("gt"), "(") if m.get("gt") is not None else None
    hi = (m.get("le"), "]") if m.get("le") is not None else (m.get("lt"), ")") if m.get("lt") is not None else None
    if lo and hi:
        return f"in {lo[1]}{lo[0]:g}, {hi[0]:g}{hi[1]}"
    if lo:
        return f"{'>=' if lo[1] == '[' else '>'} {lo[0]:g}"
    if hi:
        return f"{'<=' if hi[1] == ']' else '<'} {hi[0]:g}"
    if m.get("choices"):
        return "one of " + ", ".join(map(str, m["choices"]))
    return ""


def _in_range(f: dataclasses.Field, v: Any) -> bool:
    m = f.metadata
    if isinstance(v, tuple):
        return all(_in_range(f, x) for x in v)
    if m.get("choices") is not None and v not in m["choices"]:
        return False
    if isinstance(v, bool) or not isinstance(v, int | float):
        return True
    return not ((m.get("ge") is not None and v < m["ge"]) or (m.get("gt") is not None and v <= m["gt"])
                or (m.get("le") is not None and v > m["le"]) or (m.get("lt") is not None and v >= m["lt"]))


def takes(e: Entry) -> tuple[str, ...]:
    """The names of the options component ``e`` declares."""
    return tuple(f.name for f, _ in fields(e.options)) if e.options is not None else ()


class BadOption(ValueError):
    """A bad value of one option (``key``), raised by an ``Options`` class's checks."""

    def __init__(self, key: str | None, message: str) -> None:
        self.key = key
        self.message = message
        super().__init__(f"{key} {message}" if key and not message.startswith(key) else message)


def convert(f: dataclasses.Field, tp: Any, value: Any) -> Any:
    """``value`` as field ``f`` declares it (strings parsed), range checked; ``BadOption`` otherwise."""
    if f.metadata.get("choices") and isinstance(value, str):
        value = value.strip().lower()
    for m in _members(tp):
        try:
            conv = _as(value, m)
            break
        except (TypeError, ValueError):
            continue
    else:
        raise BadOption(f.name, f"must be {_expect(f, tp)}, got {value!r}")
    if not _in_range(f, conv):
        raise BadOption(f.name, f"must be {_expect(f, tp)}, got {value!r}")
    return conv


@dataclass(frozen=True)
class Options:
    """Base of the components' options: at construction every field is converted to its declared type (``"0.2"``
    → 0.2) and checked against its range (``BadOption`` naming the field); :meth:`check` adds cross-field rules."""

    def __post_init__(self) -> None:
        for f, tp in fields(type(self)):
            object.__setattr__(self, f.name, convert(f, tp, getattr(self, f.name)))
        self.check()

    def check(self) -> None:
        """Rules between fields; raise ``BadOption(field, message)``."""


def options(kind: str, name: str, inline: Mapping[str, Any] | None = None, given: Mapping[str, Any] | None = None,
            *, base: Any = None) -> Any:
    """The checked ``Options`` instance of component ``name`` (``None`` if it declares none).

    ``inline`` are the options written in the spec, ``given`` those the caller passes (``None`` values: not given;
    an option in both is refused); strings are converted to the declared types. ``base`` (an ``Options`` instance)
    supplies the values not given. ``OptionError`` names the field for an unknown option (with the nearest name)
    or a bad value.
    """
    e = entry(kind, name)
    inline = dict(inline or {})
    given = {k: v for k, v in (given or {}).items() if v is not None}
    decl0 = {f.name: (f, tp) for f, tp in fields(e.options)} if e.options is not None else {}
    for k in sorted(set(inline) & set(given) & set(decl0)):
        try:
            if convert(*decl0[k], inline[k]) == convert(*decl0[k], given[k]):
                del given[k]  # the same value twice (a run record replayed with its spec): once is enough
        except BadOption:
            pass
    for k in sorted(set(inline) & set(given)):
        raise OptionError(f"option {k!r} given twice (in {e.name}:{k}= and by the caller)", kind=kind,
                          component=e.name, key=k, inline=False)
    if e.options is None:
        for k, is_inline in [*((k, True) for k in inline), *((k, False) for k in given)]:
            raise OptionError(f"{_WHAT[kind]} {e.name!r} takes no option {k!r}", kind=kind, component=e.name,
                              key=k, inline=is_inline, takes=())
        return None
    decl = {f.name: (f, tp) for f, tp in fields(e.options)}
    values: dict[str, Any] = {}
    for k, v, is_inline in [*((k, v, True) for k, v in inline.items()), *((k, v, False) for k, v in given.items())]:
        if k not in decl and k in e.renamed:
            raise OptionError(f"{e.name}'s option {k!r} is now {e.renamed[k]!r} ({e.name}:{e.renamed[k]}=...)",
                              kind=kind, component=e.name, key=k, inline=is_inline)
        if k not in decl:
            near = suggest(k, list(decl)) if is_inline else ""
            raise OptionError(f"{_WHAT[kind]} {e.name!r} takes no option {k!r}{near}", kind=kind,
                              component=e.name, key=k, inline=is_inline, takes=takes(e))
        try:
            values[k] = convert(*decl[k], v)
        except BadOption as err:
            raise OptionError(err.message, kind=kind, component=e.name, key=k, inline=is_inline) from None
    try:
        return dataclasses.replace(base, **values) if base is not None else e.options(**values)
    except (TypeError, ValueError) as err:
        key = err.key if isinstance(err, BadOption) else None
        raise OptionError(err.message if isinstance(err, BadOption) else str(err), kind=kind, component=e.name, key=key,
                          inline=key in inline if key else bool(inline)) from None


def make(kind: str, spec: str, *, context: Mapping[str, Any] | None = None, **given: Any) -> Any:
    """Build ``kind`` from ``spec`` (``"name"`` or ``"name:key=value:..."``) plus the caller's options ``given``."""
    name, inline = parse_spec(spec, kind)
    e = entry(kind, name)
    opts = options(kind, e.name, inline, given)
    args = () if opts is None else (opts,)
    try:
        return e.factory(*args, **dict(context or {}))
    except OptionError:
        raise
    except InputError as err:
        raise OptionError(err.message, kind=kind, component=e.name, inline=bool(inline)) from None


def record(opts: Any) -> dict[str, Any]:
    """The options as a run records them (``run.json``): every field, JSON-able (tuples as lists)."""
    if opts is None:
        return {}
    return {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(opts).items()}


def changed(opts: Any) -> dict[str, Any]:
    """The options that differ from the declared defaults (what a spec needs to repeat the component)."""
    if opts is None:
        return {}
    default = type(opts)()
    return {f.name: getattr(opts, f.name) for f in dataclasses.fields(opts)
            if getattr(opts, f.name) != getattr(default, f.name)}


def options_table(kind: str) -> str:
    """The Markdown table of every ``kind``'s options, from the declarations (docs embed it; a test compares)."""
    rows = ["| name | option | type | default | values | meaning |", "|---|---|---|---|---|---|"]
    for n, e in _load(kind).items():
        if e.options is None:
            rows.append(f"| `{n}` | — | | | | {e.doc} |")
            continue
        for f, tp in fields(e.options):
            d = f.default
            dtext = ",".join(map(str, d)) if isinstance(d, tuple) else "none" if d is None else str(d).lower() \
                if isinstance(d, bool) else str(d)
            rows.append(f"| `{n}` | `{f.name}` | {type_text(tp).replace(' | ', ' or ')} | {dtext} | "
                        f"{range_text(f)} | {f.metadata.get('doc', '')} |")
    return "\n".join(rows) + "\n"


_PAGE_HEAD = """# Component options

Generated from the declarations (`mrsched.registry.options_table`); `tests/cli/test_options_doc.py` fails when
this page and the code differ. Regenerate with
`python -c "from mrsched.registry import options_page; print(options_page(), end='')" > docs/options.md`.

Every component is named as `name` or `name:key=value:key=value` (`,` also separates options), e.g.
`mrsched run --planner ecbs:max_nodes=20000 --scheduler darts:discount=0.95`. A value is converted to the
declared type (`0`/`1`, `true`/`false`, `on`/`off` for a bool; `none` where none is allowed); a value out of
its range, or an option the component does not take, is refused with one line naming the flag and the field,
and a misspelt name gets the nearest one. `mrsched run --w` and `--time-limit` set the planner's `w` and
`time_limit_s`; `mrsched plan --w`, `--time-limit` and `--max-nodes` set the solver's. Each run's run.json
records every option of its planner and scheduler.
"""
_TITLES = {"planner": "Lifelong planners (`mrsched run --planner`, `mrsched bench --planners`)",
           "solver": "One-shot solvers (`mrsched plan --planner`)",
           "scheduler": "Schedulers (`--scheduler`, `--schedulers`)",
           "allocator": "Allocators (`--allocator`)"}


def options_page() -> str:
    """docs/options.md: every kind's table of options."""
    parts = [_PAGE_HEAD]
    for kind in KINDS:
        parts.append(f"\n## {_TITLES[kind]}\n\n{options_table(kind)}")
    return "".join(parts)


def _first_line(obj: Any) -> str:
    return ((getattr(obj, "__doc__", None) or "").strip().splitlines() or [""])[0]


__all__ = ["KINDS", "BadOption", "Entry", "OptionError", "Options", "aliases", "changed", "configure", "convert",
           "entry", "factories", "fields", "make", "names", "option", "options", "options_page", "options_table",
           "parse_spec", "range_text", "record", "refuse", "register", "suggest", "takes", "takes_text", "type_text",
           "unregister"]
