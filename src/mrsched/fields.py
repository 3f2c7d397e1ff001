"""Known-field checks for TOML tables: a misspelled key is refused with the nearest known one, not ignored.

Used by every reader of a TOML file (scenarios, the study config), so that ``lod_time_s = 30`` fails with
``unknown field 'lod_time_s' (did you mean load_time_s?)`` instead of silently keeping the default.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping
from typing import Any

from mrsched.errors import InputError


def nearest(key: str, known: Iterable[str]) -> str | None:
    """The known name closest to ``key``, or None if none is close enough to be a likely typo."""
    names = list(known)
    longer = [n for n in names if n.startswith(key) and n != key]
    if len(key) >= 4 and len(longer) == 1:  # a name cut short ("arrival_rat") means the one it starts
        return longer[0]
    hits = difflib.get_close_matches(key, names, n=1, cutoff=0.7)
    if hits:
        return hits[0]
    low = {n.lower(): n for n in names}
    return low.get(key.lower())


def unknown_field(key: str, known: Iterable[str], where: str | None, path: str = "") -> InputError:
    """The error for one unknown key; ``path`` (dotted, e.g. ``task.lod_time_s``) is kept on it as ``field``."""
    known = list(known)
    hint = nearest(key, known)
    tail = f" (did you mean {hint}?)" if hint else f" (known: {', '.join(sorted(known))})"
    err = InputError(f"unknown field {key!r}{tail}", where=where)
    if path:
        err.field = path  # type: ignore[attr-defined]
    return err


def check_fields(table: Mapping[str, Any], known: Iterable[str], where: str | None, path: str = "") -> None:
    """Raise ``InputError`` for the first key of ``table`` that is not in ``known``.

    ``where`` names the file and table for the message (``my.toml: [task]``); ``path`` is the table's dotted
    path (``task``), so the error can be traced back to a command-line override of that key.
    """
    known = list(known)
    for key in table:
        if key not in known:
            raise unknown_field(str(key), known, where, f"{path}.{key}" if path else str(key))
