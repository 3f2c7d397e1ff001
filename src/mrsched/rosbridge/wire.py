"""The rosbridge v2 wire format: names, types, errors, and how one outgoing message becomes frames.

A message leaves the hub as a *payload*: one text frame (compact ASCII JSON, or a ``png`` op carrying it for a
receiver that asked for ``compression: "png"``), one binary frame (CBOR, for ``compression: "cbor"``), or a
tuple of text frames (``fragment`` ops, for a receiver that asked for a ``fragment_size`` smaller than the
message, a ``png`` op included). Nothing here knows about
connections or topics.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Callable
from typing import Any

JsonDict = dict[str, Any]
Frame = str | bytes
Payload = str | bytes | tuple[str, ...]

SERVER = "<server>"  # the advertiser/provider id of server-side (Python) code
COMPRESSIONS = ("none", "png", "cbor", "cbor-raw")  # what subscribers and callers may ask for


class ServiceError(Exception):
    """Raised by a service or action handler: the caller gets ``result: false`` with this message as ``values``."""


class ProtocolError(Exception):
    """A client message the hub cannot act on; logged, never fatal to the connection."""


MAX_NAME_CHARS = 1024  # a topic, service, action or param name


def norm_name(name: Any, what: str = "topic") -> str:
    """Canonical topic/service/action/param name: one leading slash, no doubled or trailing slash.

    ``chatter``, ``//chatter`` and ``/chatter/`` are all ``/chatter``; ``/a//b`` is ``/a/b`` (so a trailing
    slash cannot make a second, unguarded ``/mrsched/robots``). Empty names and names longer than
    ``MAX_NAME_CHARS`` are refused.
    """
    if not isinstance(name, str) or not name.strip("/"):
        raise ProtocolError(f"{what} must be a non-empty string, got {name!r}")
    if len(name) > MAX_NAME_CHARS:
        raise ProtocolError(f"{what} of {len(name)} characters is longer than {MAX_NAME_CHARS}")
    if "//" in name or name.endswith("/") or not name.startswith("/"):
        return "/" + "/".join(part for part in name.split("/") if part)
    return name


def norm_type(type_: Any) -> str | None:
    """``pkg/msg/Name``, ``pkg/srv/Name``, ``pkg/action/Name`` and ``pkg/Name`` compare equal; ``""`` is unknown."""
    if type_ is None or type_ == "":
        return None
    if not isinstance(type_, str):
        raise ProtocolError(f"type must be a string, got {type_!r}")
    parts = type_.strip("/").split("/")
    if len(parts) == 3 and parts[1] in ("msg", "srv", "action"):
        parts = [parts[0], parts[2]]
    return "/".join(parts)


def _reject_constant(name: str) -> Any:
    raise ProtocolError(f"{name} is not JSON (rosbridge clients could not parse it)")


def encode(obj: JsonDict) -> str:
    """Compact ASCII-only JSON (rosbridge clients expect text frames); NaN and infinities are refused."""
    return json.dumps(obj, ensure_ascii=True, separators=(",", ":"), allow_nan=False)


def decode(text: str) -> Any:
    """Parse one JSON text, refusing ``NaN``/``Infinity`` and nesting too deep to parse (ProtocolError)."""
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except (json.JSONDecodeError, RecursionError) as e:
        raise ProtocolError(f"malformed JSON: {e}") from None


def _check_finite(obj: Any) -> None:
    """CBOR can carry NaN; JSON subscribers could not, so the hub refuses it for both alike."""
    if isinstance(obj, float):
        if not math.isfinite(obj):
            raise ValueError("Out of range float values are not JSON compliant")
    elif isinstance(obj, dict):
        for v in obj.values():
            _check_finite(v)
    elif isinstance(obj, list | tuple):
        for v in obj:
            _check_finite(v)


def encode_cbor(obj: JsonDict) -> bytes:
    """The message as one CBOR item (what roslibjs decodes from a binary frame)."""
    import cbor2

    _check_finite(obj)
    return cbor2.dumps(obj)


_fragment_ids = itertools.count(1)


def fragments(text: str, size: int, base_id: str) -> tuple[str, ...]:
    """Split a JSON text into ``fragment`` ops of at most ``size`` characters of data each."""
    n = max(1, math.ceil(len(text) / size))
    fid = f"{base_id}:{next(_fragment_ids)}"
    return tuple(encode({"op": "fragment", "id": fid, "data": text[i * size:(i + 1) * size], "num": i, "total": n})
                 for i in range(n))


def check_fragment_size(value: Any) -> int | None:
    """A subscriber's or caller's ``fragment_size``: a positive int, or ``None`` (absent, null or 0)."""
    if value is None or value == 0:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or value < 1:
        raise ProtocolError(f"fragment_size must be a positive integer, got {value!r}")
    return int(value)


def check_compression(value: Any) -> str:
    """A subscriber's or caller's ``compression``: ``none`` (also absent/null), ``png``, ``cbor`` or ``cbor-raw``."""
    if value is None or value == "":
        return "none"
    if value not in COMPRESSIONS:
        raise ProtocolError(f"compression must be one of {', '.join(COMPRESSIONS)}, got {value!r}")
    return value


RawEncoder = Callable[[str, JsonDict], bytes | None]


def render(obj: JsonDict, compression: str = "none", fragment_size: int | None = None,
           text: str | None = None) -> Payload:
    """The payload of ``obj`` for one receiver: JSON text, CBOR bytes, or JSON fragments.

    ``text`` is ``encode(obj)`` when the caller already has it. CBOR payloads are never fragmented (a binary
    frame has no size problem the ``fragment`` op would solve; rosbridge_suite does the same).
    """
    if compression in ("cbor", "cbor-raw"):
        return encode_cbor(obj)
    if text is None:
        text = encode(obj)
    if compression == "png":  # the JSON text as a PNG image; fragmented below like any text
        from mrsched.rosbridge.png import png_data

        text = encode({"op": "png", "data": png_data(text)})
    if fragment_size is not None and len(text) > fragment_size:
        base = f"{obj.get('op', 'msg')}:{obj.get('topic') or obj.get('service') or obj.get('action') or ''}"
        return fragments(text, fragment_size, base)
    return text
