"""What every op handler reads from a client message: its id, numeric fields, and the reply options asked for.

The handlers themselves are objects that hold their own state: :class:`~mrsched.rosbridge.topics.Topics`,
:class:`~mrsched.rosbridge.services.Services`, :class:`~mrsched.rosbridge.actions.Actions`, and each
connection's :class:`~mrsched.rosbridge.fragments.FragmentSets`; :class:`~mrsched.rosbridge.hub.Hub` composes them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from mrsched.rosbridge.wire import JsonDict, ProtocolError, check_compression, check_fragment_size

if TYPE_CHECKING:
    from mrsched.rosbridge.clients import Clients
    from mrsched.rosbridge.connection import Connection


def msg_id(msg: JsonDict) -> Any:
    """The message's ``id`` if it is a usable one (``null``, booleans and objects count as no id)."""
    mid = msg.get("id")
    return mid if isinstance(mid, str | int | float) and not isinstance(mid, bool) else None


def number(msg: JsonDict, field: str, integer: bool = False) -> float:
    v = msg.get(field)
    if v is None:
        return 0
    if isinstance(v, bool) or not isinstance(v, int | float) or v < 0 or (integer and v != int(v)):
        kind = "a non-negative integer" if integer else "a non-negative number"
        raise ProtocolError(f"{field} must be {kind}, got {v!r}")
    return int(v) if integer else float(v)


def sub_fragment_size(clients: Clients, conn: Connection, msg: JsonDict) -> int | None:
    """The ``fragment_size`` asked for, raised to the hub's floor (a warning status says so)."""
    size = check_fragment_size(msg.get("fragment_size"))
    floor = clients.limits.min_fragment_size
    if size is not None and size < floor:
        clients.status(conn, "warning", f"{msg.get('op')}: fragment_size {size} is below the server's "
                       f"{floor}; {floor} is used", msg_id(msg))
        size = floor
    return size


def reply_options(clients: Clients, conn: Connection, msg: JsonDict) -> tuple[str, int | None]:
    """``compression`` and ``fragment_size`` a caller asked for its replies (call_service, send_action_goal)."""
    return check_compression(msg.get("compression")), sub_fragment_size(clients, conn, msg)
