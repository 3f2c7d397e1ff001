"""Incoming ``fragment`` ops of one client: pieces of messages too large for one frame, reassembled.

Bounded every way a client could stretch it: at most ``max_fragment_sets`` incomplete messages (the oldest
dropped), each with a ``total`` of at most ``max_fragments`` pieces, all of them together holding at most
``max_message_bytes`` (a running count: each piece counts its data plus a fixed overhead, so empty pieces cost
too), and none older than ``fragment_timeout_s``. Each piece costs O(1): nothing is re-added or re-scanned.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

from mrsched.rosbridge.limits import Limits
from mrsched.rosbridge.wire import ProtocolError


@dataclass
class _Set:
    total: int
    started: float
    pieces: dict[int, str] = field(default_factory=dict)
    size: int = 0  # bytes counted for this set


class FragmentSets:
    """One connection's incomplete fragmented messages."""

    def __init__(self, limits: Limits) -> None:
        self.limits = limits
        self._sets: dict[str, _Set] = {}
        self.stored = 0  # bytes counted over every set

    def __len__(self) -> int:
        return len(self._sets)

    def _drop(self, key: str) -> None:
        s = self._sets.pop(key, None)
        if s is not None:
            self.stored -= s.size

    def expire(self, now: float) -> list[str]:
        """Drop the sets older than the timeout; their ids."""
        old = [k for k, s in self._sets.items() if now - s.started > self.limits.fragment_timeout_s]
        for k in old:
            self._drop(k)
        return old

    def add(self, msg: dict[str, Any], now: float | None = None) -> tuple[str | None, list[str]]:
        """Store one ``fragment`` op: (the joined text once every piece is in, else None; ids of sets dropped)."""
        lim = self.limits
        fid, data, num, total = msg.get("id"), msg.get("data"), msg.get("num"), msg.get("total")
        if not isinstance(fid, str | int) or isinstance(fid, bool):
            raise ProtocolError(f"fragment: id must be a string, got {fid!r}")
        if not isinstance(data, str):
            raise ProtocolError("fragment: data must be a string")
        for name, v in (("num", num), ("total", total)):
            if isinstance(v, bool) or not isinstance(v, int):
                raise ProtocolError(f"fragment: {name} must be an integer, got {v!r}")
        if not 1 <= total <= lim.max_fragments:
            raise ProtocolError(f"fragment: total {total} is outside 1..{lim.max_fragments}")
        if not 0 <= num < total:
            raise ProtocolError(f"fragment: num {num} is outside 0..{total - 1}")
        now = time.monotonic() if now is None else now
        dropped = self.expire(now)
        key = str(fid)[:256]
        s = self._sets.get(key)
        if s is None:
            if len(self._sets) >= lim.max_fragment_sets:
                oldest = next(iter(self._sets))
                self._drop(oldest)
                dropped.append(oldest)
            s = self._sets[key] = _Set(total, now)
        if s.total != total:
            self._drop(key)
            raise ProtocolError(f"fragment {key}: total changed from {s.total} to {total}")
        cost = len(data) + lim.fragment_overhead
        old = s.pieces.get(num)
        if old is not None:  # a piece sent again replaces the earlier copy
            cost -= len(old) + lim.fragment_overhead
        if self.stored + cost > lim.max_message_bytes:
            self._drop(key)
            raise ProtocolError(f"fragmented message {key} exceeds the {lim.max_message_bytes} byte limit "
                                "(with the client's other incomplete fragments)")
        s.pieces[num] = data
        s.size += cost
        self.stored += cost
        if len(s.pieces) < total:
            return None, dropped
        self._drop(key)
        return "".join(s.pieces[i] for i in range(total)), dropped
