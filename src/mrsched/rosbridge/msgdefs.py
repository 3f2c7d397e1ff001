"""ROS 2 message definitions: parse ``.msg`` text, answer rosapi's questions, shape and encode messages.

A :class:`MessageDefinitions` registry maps ``pkg/Name`` (``pkg/msg/Name`` is the same type) to its parsed
definition. It gives what rosapi gives: the full definition text with its dependencies
(``/rosapi/topics_and_raw_types``, in rosapi's layout: the type's own text, then for each dependency a line of
80 ``=``, ``MSG: pkg/Name`` and its text) and per-type field tables (``/rosapi/message_details``). It also
*conforms* a JSON message to its definition (exactly the defined fields; absent or ``null`` fields get their
defaults; a wrong type or an unknown field is refused), as rosbridge_suite does when it fills a ROS message from
JSON (a time may come in ROS 1's ``{secs, nsecs}`` spelling, which roslibpy sends). And it encodes messages as
ROS 2 CDR (with ``mcap_ros2``) for ``cbor-raw`` subscribers and bags.

The definitions of the package live as files in ``mrsched/msgs/<pkg>/msg/<Name>.msg`` (a data directory,
found as a resource: no other mrsched module is imported).
"""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from mrsched.rosbridge.wire import JsonDict, ProtocolError, norm_type

INT_RANGES = {
    "byte": (0, 255), "char": (0, 255), "uint8": (0, 255), "int8": (-128, 127),
    "uint16": (0, 65535), "int16": (-32768, 32767), "uint32": (0, 2**32 - 1), "int32": (-(2**31), 2**31 - 1),
    "uint64": (0, 2**64 - 1), "int64": (-(2**63), 2**63 - 1),
}
FLOATS = ("float32", "float64")
STRINGS = ("string", "wstring")
BUILTINS = frozenset((*INT_RANGES, *FLOATS, *STRINGS, "bool"))
SEPARATOR = "=" * 80
TIME_TYPES = ("builtin_interfaces/Time", "builtin_interfaces/Duration")  # also take ROS 1's {secs, nsecs}
_STRING_CONST = re.compile(r"^\s*w?string(?:<=\d+)?\s+\w+\s*=")  # its value runs to the line's end, '#' included
_FIELD = re.compile(r"^(?P<type>[A-Za-z][\w/]*(?:<=\d+)?)(?P<array>\[(?:<=)?\d*\])?\s+(?P<name>[A-Za-z]\w*)"
                    r"(?:\s*=\s*(?P<const>.+?)|\s+(?P<default>\S.*?))?\s*$")


@dataclass(frozen=True)
class Field:
    """One field: its base type (a builtin or ``pkg/Name``), whether it is an array and how long."""

    name: str
    type: str
    array: bool = False
    length: int | None = None  # fixed length T[N]
    bound: int | None = None  # bounded T[<=N]

    @property
    def builtin(self) -> bool:
        return self.type in BUILTINS

    @property
    def arraylen(self) -> int:
        """rosapi's ``fieldarraylen``: -1 not an array, 0 variable length, N fixed length."""
        return -1 if not self.array else (self.length or 0)


@dataclass(frozen=True)
class Constant:
    name: str
    type: str
    value: str


@dataclass(frozen=True)
class MessageDef:
    """A parsed ``.msg``: its ``pkg/Name``, its text as written, fields and constants in order."""

    name: str
    text: str
    fields: tuple[Field, ...]
    constants: tuple[Constant, ...]

    @functools.cached_property
    def names(self) -> frozenset[str]:
        return frozenset(f.name for f in self.fields)

    @property
    def ros2_name(self) -> str:
        pkg, short = self.name.split("/")
        return f"{pkg}/msg/{short}"


def parse_msg(name: str, text: str) -> MessageDef:
    """Parse the ``.msg`` text of type ``name`` (``pkg/Name``); ProtocolError names the bad line."""
    pkg = name.split("/")[0]
    fields: list[Field] = []
    consts: list[Constant] = []
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.strip() if _STRING_CONST.match(raw) else raw.split("#", 1)[0].strip()
        if not line:
            continue
        m = _FIELD.match(line)
        if m is None:
            raise ProtocolError(f"{name}.msg line {lineno}: cannot parse {raw.strip()!r}")
        base = m.group("type").split("<=")[0]
        if m.group("const") is not None:
            value = m.group("const").strip() if base in STRINGS else m.group("const").split("#")[0].strip()
            consts.append(Constant(m.group("name"), base, value))
            continue
        if base not in BUILTINS:
            parts = base.split("/")
            if len(parts) == 1:
                base = "std_msgs/Header" if base == "Header" else f"{pkg}/{base}"
            elif len(parts) == 3:
                base = f"{parts[0]}/{parts[2]}"
        arr = m.group("array")
        length = bound = None
        if arr:
            inner = arr[1:-1]
            if inner.startswith("<="):
                bound = int(inner[2:])
            elif inner:
                length = int(inner)
        fields.append(Field(m.group("name"), base, bool(arr), length, bound))
    return MessageDef(name, text, tuple(fields), tuple(consts))


class MessageDefinitions:
    """A registry of message definitions by type name."""

    def __init__(self) -> None:
        self._defs: dict[str, MessageDef] = {}
        self._encoders: dict[str, Callable[[Any], bytes]] = {}

    @classmethod
    def from_dir(cls, root: Path | Any) -> MessageDefinitions:
        """Every ``<pkg>/msg/<Name>.msg`` under ``root`` (a path or an importlib resource)."""
        reg = cls()
        for pkg in sorted(root.iterdir(), key=lambda p: p.name):
            msg_dir = pkg / "msg"
            if not msg_dir.is_dir():
                continue
            for f in sorted(msg_dir.iterdir(), key=lambda p: p.name):
                if f.name.endswith(".msg"):
                    reg.add(f"{pkg.name}/{f.name[:-4]}", f.read_text(encoding="utf-8"))
        return reg

    def add(self, type_: str, text: str) -> MessageDef:
        key = self._key(type_)
        d = self._defs[key] = parse_msg(key, text)
        self._encoders.pop(key, None)
        return d

    @staticmethod
    def _key(type_: str) -> str:
        key = norm_type(type_)
        if key is None or key.count("/") != 1:
            raise ProtocolError(f"a message type is pkg/Name or pkg/msg/Name, got {type_!r}")
        return key

    def get(self, type_: str | None) -> MessageDef | None:
        if not type_:
            return None
        try:
            return self._defs.get(self._key(type_))
        except ProtocolError:
            return None

    def __contains__(self, type_: object) -> bool:
        return isinstance(type_, str) and self.get(type_) is not None

    def types(self) -> list[str]:
        return sorted(self._defs)

    def require(self, type_: str) -> MessageDef:
        d = self.get(type_)
        if d is None:
            raise ProtocolError(f"no definition of message type {type_!r}")
        return d

    def dependencies(self, type_: str) -> Iterator[MessageDef]:
        """The type's definition, then those of its field types, in rosapi's order (depth first, from the end)."""
        root = self.require(type_)
        yield root
        seen: set[str] = set()
        stack = [f.type for f in root.fields if not f.builtin]
        stack = list(dict.fromkeys(stack))
        for t in stack:
            seen.add(t)
        while stack:
            d = self.require(stack.pop())
            yield d
            for f in d.fields:
                if not f.builtin and f.type not in seen:
                    seen.add(f.type)
                    stack.append(f.type)

    def full_text(self, type_: str) -> str:
        """The definition text with every dependency, as ``/rosapi/topics_and_raw_types`` returns it."""
        parts: list[str] = []
        for i, d in enumerate(self.dependencies(type_)):
            parts.append(d.text if i == 0 else f"\n{SEPARATOR}\nMSG: {d.name}\n{d.text}")
        return "".join(parts)

    def details(self, type_: str) -> list[JsonDict]:
        """``/rosapi/message_details``: one typedef per type, the asked one first."""
        out = []
        for d in self.dependencies(type_):
            out.append({
                "type": d.name,
                "fieldnames": [f.name for f in d.fields],
                "fieldtypes": [f.type for f in d.fields],
                "fieldarraylen": [f.arraylen for f in d.fields],
                "examples": [_example(f) for f in d.fields],
                "constnames": [c.name for c in d.constants],
                "constvalues": [c.value for c in d.constants],
            })
        return out

    # ------------------------------------------------------------------ messages
    def default(self, type_: str) -> JsonDict:
        """A message of ``type_`` with every field at its default."""
        return {f.name: self._default_field(f) for f in self.require(type_).fields}

    def _default_field(self, f: Field) -> Any:
        if f.array:
            return [self._default_value(f.type) for _ in range(f.length or 0)]
        return self._default_value(f.type)

    def _default_value(self, t: str) -> Any:
        if t in INT_RANGES:
            return 0
        if t in FLOATS:
            return 0.0
        if t in STRINGS:
            return ""
        if t == "bool":
            return False
        return self.default(t)

    def conform(self, type_: str, msg: Any, where: str | None = None) -> JsonDict:
        """``msg`` with exactly the fields of ``type_``: defaults filled in, values checked (ProtocolError)."""
        d = self.require(type_)
        return self._conform(d, msg, where or d.name)

    def _conform(self, d: MessageDef, msg: Any, where: Any) -> JsonDict:
        # ``where`` is a path kept as nested tuples and spelled out only for an error message
        if not isinstance(msg, dict):
            raise ProtocolError(f"{_path(where)}: expected an object ({d.name}), got {type(msg).__name__}")
        if d.name in TIME_TYPES and ("secs" in msg or "nsecs" in msg):  # ROS 1 spelling, as roslibpy's Time
            msg = {"sec": msg.get("secs", msg.get("sec")), "nanosec": msg.get("nsecs", msg.get("nanosec")),
                   **{k: v for k, v in msg.items() if k not in ("secs", "nsecs", "sec", "nanosec")}}
        names = d.names
        if len(msg) > len(names) or any(k not in names for k in msg):
            extra = next(k for k in msg if k not in names)
            raise ProtocolError(f"{_path(where)}: {d.name} has no field {extra!r}")
        out: JsonDict = {}
        for f in d.fields:
            v = msg.get(f.name)
            if v is None:
                out[f.name] = self._default_field(f)
                continue
            path = (where, f.name)
            if not f.array:
                out[f.name] = self._value(f.type, v, path)
                continue
            if not isinstance(v, list | tuple):
                raise ProtocolError(f"{_path(path)}: expected an array, got {type(v).__name__}")
            if f.length is not None and len(v) != f.length:
                raise ProtocolError(f"{_path(path)}: expected {f.length} elements, got {len(v)}")
            if f.bound is not None and len(v) > f.bound:
                raise ProtocolError(f"{_path(path)}: at most {f.bound} elements, got {len(v)}")
            t = f.type
            if t in FLOATS and all(type(x) is float and math.isfinite(x) for x in v):
                out[f.name] = list(v)  # the common case, checked in one pass
            else:
                out[f.name] = [self._value(t, x, (path, i)) for i, x in enumerate(v)]
        return out

    def _value(self, t: str, v: Any, path: Any) -> Any:
        if t in FLOATS:
            if type(v) is float and math.isfinite(v):
                return v
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ProtocolError(f"{_path(path)}: expected a finite {t}, got {v!r}")
            return float(v)
        if t in INT_RANGES:
            if type(v) is not int:
                if isinstance(v, float) and v.is_integer():
                    v = int(v)
                else:
                    raise ProtocolError(f"{_path(path)}: expected {t}, got {v!r}")
            lo, hi = INT_RANGES[t]
            if not lo <= v <= hi:
                raise ProtocolError(f"{_path(path)}: {v} is out of range for {t}")
            return v
        if t in STRINGS:
            if not isinstance(v, str):
                raise ProtocolError(f"{_path(path)}: expected a string, got {v!r}")
            return v
        if t == "bool":
            if not isinstance(v, bool):
                raise ProtocolError(f"{_path(path)}: expected a bool, got {v!r}")
            return v
        return self._conform(self._defs[t], v, path)

    def cdr(self, type_: str, msg: JsonDict, *, check: bool = True) -> bytes:
        """``msg`` as ROS 2 CDR bytes, the wire format of DDS and of ROS 2 bags.

        ``check`` conforms it first; ``check=False`` is for messages built to the definition (bags).
        """
        d = self.require(type_)
        enc = self._encoders.get(d.name)
        if enc is None:
            from mcap_ros2._dynamic import serialize_dynamic

            enc = self._encoders[d.name] = serialize_dynamic(d.ros2_name, self.full_text(d.name))[d.ros2_name]
        return enc(self.conform(d.name, msg) if check else msg)


def _path(where: Any) -> str:
    """Spell out a nested-tuple path: ``((("T", "poses"), 3), "x")`` → ``T.poses[3].x``."""
    if not isinstance(where, tuple):
        return str(where)
    parent, key = where
    return f"{_path(parent)}[{key}]" if isinstance(key, int) else f"{_path(parent)}.{key}"


def _example(f: Field) -> str:
    """rosapi's ``examples``: the default as Python prints it; ``[]`` for arrays, ``{}`` for messages."""
    if f.array:
        return "[]"
    if f.type in INT_RANGES:
        return "0"
    if f.type in FLOATS:
        return "0.0"
    if f.type in STRINGS:
        return ""
    if f.type == "bool":
        return "False"
    return "{}"


@functools.lru_cache(maxsize=1)
def packaged() -> MessageDefinitions:
    """The definitions shipped in ``mrsched/msgs`` (read once)."""
    return MessageDefinitions.from_dir(resources.files("mrsched") / "msgs")
