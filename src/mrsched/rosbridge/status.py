"""rosbridge ``status`` messages: what a client that asked with ``set_level`` hears about its own ops.

Levels, as the rosbridge v2 protocol (its "Status messages" section) has them: ``error`` (a message the server
could not act on: bad JSON, an unknown op, a missing field, a refused publish), ``warning`` (it acted, but on
something the client may not have meant: unadvertising a topic it never advertised, a publish whose missing
fields took their defaults, a ``cbor-raw`` subscription that gets plain CBOR), ``info`` (an op done), and
``none``. A client hears its level and the levels above it.

The protocol's default level is ``error``; ours is ``none``, so a client hears nothing until it sends
``set_level``. rosbridge_suite's server sends no status messages at all, and roslibpy, which raises on an op
it has no handler for, logs each one as an error: a default of ``error`` would fill its users' logs.
"""

from __future__ import annotations

from typing import Any

from mrsched.rosbridge.wire import JsonDict, ProtocolError, encode

LEVELS = ("info", "warning", "error", "none")  # from the most to the least talkative
_RANK = {name: i for i, name in enumerate(LEVELS)}
DEFAULT = "none"


def check_level(value: Any) -> str:
    """A ``set_level`` op's level; ProtocolError (the op is dropped) for anything else."""
    if not isinstance(value, str) or value not in _RANK:
        raise ProtocolError(f"set_level: level must be one of {', '.join(LEVELS)}, got {value!r}")
    return value


def wanted(client_level: str, level: str) -> bool:
    """Whether a client at ``client_level`` hears a status of ``level``."""
    return client_level != "none" and _RANK[level] >= _RANK[client_level]


def status_frame(level: str, text: str, mid: Any = None) -> str:
    """The ``status`` op as one text frame; ``mid`` is the id of the op it is about, if it had one."""
    out: JsonDict = {"op": "status", "level": level, "msg": text}
    if mid is not None:
        out["id"] = mid
    return encode(out)
