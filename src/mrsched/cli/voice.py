"""The command line's one voice for bad input: library errors name fields, this module names the flags.

Library code raises ``InputError(field="tasks")`` or the registry's ``OptionError`` (field ``planner``,
``scheduler.discount``...). Here a field becomes the flag the user typed — ``--tasks``, ``--scheduler
darts:discount`` — and an option a command sets through a flag of its own (``mrsched run --w`` sets
``planner.w``) is named by that flag, in the error and in the hint listing the forms that work.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path

from mrsched.errors import InputError
from mrsched.registry import OptionError, takes_text

#: The flag that gives each field, in every command that has it.
FLAGS: dict[str, str] = {
    "planner": "--planner",
    "solver": "--planner",
    "scheduler": "--scheduler",
    "allocator": "--allocator",
    "scenario": "--scenario",
    "tasks": "--tasks",
    "seed": "--seed",
    "seeds": "--seeds",
}


def _flag(field: str) -> str:
    head = field.split(".", 1)[0]
    return FLAGS.get(field, FLAGS.get(head, f"--{head.replace('_', '-')}"))


def render(e: InputError, flags: Mapping[str, str] | None = None) -> InputError:
    """``e`` in the command line's words: its place a flag (``flags``: this command's field → flag), its hint the
    forms that work in this command. An error already placed (``where``) is returned as it is."""
    if e.where is not None or e.field is None:
        return e
    flags = dict(flags or {})
    message = e.message
    if isinstance(e, OptionError):
        own = f"{e.kind}.{e.key}" if e.key else None
        if own is not None and not e.inline and own in flags:
            where = flags[own]
        elif e.component and e.key:
            where = f"{flags.get(e.kind, _flag(e.kind))} {e.component}:{e.key}"
        else:
            where = flags.get(e.kind, _flag(e.kind))
        if e.takes is not None:  # the forms that work here: this command's flags where it has them
            own_flags = {f.split(".", 1)[1]: flag for f, flag in flags.items() if f.startswith(e.kind + ".")}
            message = e.base + "; it takes " + takes_text(e.component or e.kind, e.takes, own_flags)
    else:
        where = flags.get(e.field, _flag(e.field))
    return InputError(message, where=where)


@contextmanager
def flags(mapping: Mapping[str, str]) -> Iterator[None]:
    """Inside, an ``InputError`` naming a field is re-raised naming this command's flag for it."""
    try:
        yield
    except InputError as e:
        out = render(e, mapping)
        if out is e:
            raise
        raise out from None


def check_not_directory(text: str | Path | None, flag: str) -> None:
    """``InputError`` naming ``flag`` when a file is expected and ``text`` names a directory."""
    if text is not None and str(text) and Path(text).is_dir():
        raise InputError("is a directory, not a file", where=f"{flag} {text}")
