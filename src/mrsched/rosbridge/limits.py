"""What one client may cost the hub: the bounds of :class:`Limits`, a token bucket, and the ``Origin`` rule.

Every bound is per connection unless its name says otherwise, so one client that floods, never reads or sends
endless fragments hurts only itself (docs/rosbridge.md, "Limits"). A bound that is hit is said to the client
in a ``status`` message and logged, at most a few lines a second per connection.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from urllib.parse import urlsplit

MIB = 1024 * 1024


@dataclass(frozen=True)
class Limits:
    """The hub's bounds; the defaults are what ``mrsched serve`` runs with."""

    max_connections: int = 256  # WebSocket clients at once; more are refused at the handshake (HTTP 403)
    max_message_bytes: int = 4 * MIB  # one incoming message, whole or reassembled from fragments
    max_queue: int = 256  # payloads waiting to be sent to one client (non-latched messages dropped first)
    max_queue_bytes: int = 16 * MIB  # bytes waiting to be sent to one client
    max_queue_frames: int = 16_384  # frames waiting to be sent to one client (fragments count one each)
    min_fragment_size: int = 512  # a smaller fragment_size a client asks for is raised to this
    max_fragment_sets: int = 16  # incomplete incoming fragmented messages per client (oldest dropped)
    max_fragments: int = 16_384  # pieces of one incoming fragmented message (its ``total``)
    fragment_timeout_s: float = 30.0  # an incomplete fragmented message older than this is dropped
    fragment_overhead: int = 64  # bytes each stored piece counts for besides its data (empty pieces cost too)
    # incoming frames per second per client (a reply it gets counts max(its frames, its KiB / 2) more): past it,
    # its socket is not read for a while
    frame_rate: float = 2000.0
    frame_burst: float = 2000.0
    publish_rate: float = 1000.0  # publish ops per second per client (a token bucket; excess dropped)
    publish_burst: float = 1000.0
    call_rate: float = 200.0  # call_service and send_action_goal ops per second per client
    call_burst: float = 200.0
    max_params: int = 1024  # params on the server
    max_param_bytes: int = 64 * 1024  # one param's JSON text
    max_name_chars: int = 1024  # a topic, service, action or param name
    reports_per_s: float = 5.0  # status messages and log lines about refused ops, per client (the rest counted)
    slice_s: float = 0.002  # a client's reader or writer yields to the others after this much loop time

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if isinstance(value, bool) or not isinstance(value, int | float) or value <= 0:
                raise ValueError(f"Limits.{name} must be a positive number, got {value!r}")


class TokenBucket:
    """``rate`` events a second on average, ``burst`` at once; :meth:`take` says whether one more fits."""

    __slots__ = ("burst", "level", "rate", "stamp")

    def __init__(self, rate: float, burst: float) -> None:
        self.rate, self.burst = rate, burst
        self.level = burst
        self.stamp = time.monotonic()

    def charge(self, n: float) -> None:
        """Count ``n`` events more (the level may go below zero: :meth:`wait` then waits them off)."""
        self.level -= n

    def wait(self, now: float | None = None) -> float:
        """Take one event, waiting for it: the seconds to wait first (0 when one is at hand)."""
        now = time.monotonic() if now is None else now
        self.level = min(self.burst, self.level + (now - self.stamp) * self.rate) - 1.0
        self.stamp = now
        return 0.0 if self.level >= 0 else -self.level / self.rate

    def take(self, now: float | None = None) -> bool:
        now = time.monotonic() if now is None else now
        self.level = min(self.burst, self.level + (now - self.stamp) * self.rate)
        self.stamp = now
        if self.level >= 1.0:
            self.level -= 1.0
            return True
        return False


LOOPBACK_HOSTS = frozenset(("localhost", "127.0.0.1", "::1", "[::1]"))


def _host_port(origin: str) -> tuple[str, str, int | None] | None:
    try:
        parts = urlsplit(origin)
        port = parts.port
    except ValueError:
        return None
    if parts.scheme not in ("http", "https") or not parts.hostname:
        return None
    return parts.scheme, parts.hostname.lower(), port


class OriginPolicy:
    """Which browser pages may open a WebSocket to the hub.

    Allowed: no ``Origin`` header (roslibpy, ROS#, Foxglove desktop and other non-browser clients send none),
    the server's own origin (the page's host and port are the ``Host`` the socket was opened to), any loopback
    origin (``localhost``, ``127.0.0.0/8``, ``[::1]``, any port), and the origins added with :meth:`allow`
    (``mrsched serve --allow-origin``). Anything else, ``null`` included, is refused: a web page the user
    happens to visit must not read the topics or flood the server from the user's browser.
    """

    def __init__(self, extra: tuple[str, ...] = ()) -> None:
        self.extra: set[str] = set()
        for origin in extra:
            self.allow(origin)

    @staticmethod
    def canonical(origin: str) -> str:
        """``scheme://host[:port]``, lower-case, without a default port; ValueError for anything else."""
        hp = _host_port(origin.strip().rstrip("/"))
        if hp is None or urlsplit(origin.strip()).path not in ("", "/"):
            raise ValueError(f"not an origin (scheme://host[:port]): {origin!r}")
        scheme, host, port = hp
        host = f"[{host}]" if ":" in host else host
        default = {"http": 80, "https": 443}[scheme]
        return f"{scheme}://{host}" + (f":{port}" if port not in (None, default) else "")

    def allow(self, origin: str) -> None:
        self.extra.add(self.canonical(origin))

    def allowed(self, origin: str | None, host: str | None = None) -> bool:
        """Whether a handshake with this ``Origin`` (None: the header is absent) to this ``Host`` may proceed."""
        if origin is None:
            return True
        hp = _host_port(origin)
        if hp is None:
            return False
        scheme, name, port = hp
        if name in LOOPBACK_HOSTS or name.startswith("127.") and name.replace(".", "").isdigit():
            return True
        try:
            if self.canonical(origin) in self.extra:
                return True
        except ValueError:
            return False
        if not host:
            return False
        default = {"http": 80, "https": 443}[scheme]
        h = host.strip().lower()
        if h.startswith("["):  # [v6]:port
            hname, _, rest = h[1:].partition("]")
            hport = rest[1:] if rest.startswith(":") else ""
        else:
            hname, _, hport = h.partition(":")
        try:
            own_port = int(hport) if hport else default
        except ValueError:
            return False
        return hname == name and own_port == (port or default)
