"""The rosapi services rosbridge clients call on connect (roslibjs, roslibpy, ROS#, Foxglove), served from the hub.

Params hold JSON strings on the wire, as in rosapi: ``set_param`` takes ``value`` as a JSON text and
``get_param`` answers one (``default`` too is a JSON text; a missing param with no default is ``"null"``).
``/rosout`` is reported with its ROS 2 type ``rcl_interfaces/msg/Log`` (Foxglove tells ROS 2 from ROS 1 by it).
Params writes (``set_param``, ``delete_param``) need the operator token (field ``token``) when rosapi is installed
with a guard, as ``mrsched serve`` does; without one they are refused unless ``open_params`` (a plain
rosbridge with no operator, as roslibpy's own tests expect). The store is bounded in count and size
(:class:`~mrsched.rosbridge.params.Params`). ``/rosapi/topics_and_raw_types`` lists the typed topics (see
:meth:`Hub.advertise`; every topic the apps publish is typed) that are not hidden: a client topic whose
messages follow no definition could not be decoded by one, so it is left out there (``/rosapi/topics`` lists
every visible topic).
"""

from __future__ import annotations

import json
import time
from typing import Any

from mrsched.rosbridge.auth import TokenGuard
from mrsched.rosbridge.hub import CallContext, Hub, JsonDict, ServiceError, norm_name

ROSOUT = ("/rosout", "rcl_interfaces/msg/Log")
NODES = ["/rosapi", "/rosbridge_websocket", "/mrsched"]


def _name(args: JsonDict, field: str = "name") -> str:
    try:
        return norm_name(args.get(field), field)
    except Exception as e:
        raise ServiceError(str(e)) from None


def _json_arg(args: JsonDict, field: str) -> Any:
    raw = args.get(field, "")
    if raw is None or raw == "":
        return None
    if not isinstance(raw, str):
        raise ServiceError(f"{field} must be a JSON string")
    try:
        return json.loads(raw)
    except json.JSONDecodeError as e:
        raise ServiceError(f"{field} is not valid JSON: {e}") from None


def install_rosapi(hub: Hub, guard: TokenGuard | None = None, *, open_params: bool = False) -> None:
    """Register ``/rosapi/*`` services on ``hub``; params writes need ``guard``'s token (or ``open_params``)."""

    def topics(args: JsonDict, ctx: CallContext) -> JsonDict:
        pairs = dict(hub.topic_names())
        pairs.setdefault(*ROSOUT)
        names = sorted(pairs)
        return {"topics": names, "types": [pairs[n] for n in names]}

    def topics_for_type(args: JsonDict, ctx: CallContext) -> JsonDict:
        from mrsched.rosbridge.hub import norm_type

        want = norm_type(args.get("type"))
        pairs = dict(hub.topic_names())
        pairs.setdefault(*ROSOUT)
        return {"topics": [n for n, t in sorted(pairs.items()) if norm_type(t) == want]}

    def services(args: JsonDict, ctx: CallContext) -> JsonDict:
        return {"services": [n for n, _ in hub.service_names()]}

    def topic_type(args: JsonDict, ctx: CallContext) -> JsonDict:
        name = _name(args, "topic")
        return {"type": ROSOUT[1] if name == ROSOUT[0] else hub.topic_type(name)}

    def service_type(args: JsonDict, ctx: CallContext) -> JsonDict:
        return {"type": hub.service_type(_name(args, "service"))}

    def action_servers(args: JsonDict, ctx: CallContext) -> JsonDict:
        return {"action_servers": [n for n, _ in hub.action_names()]}

    def ros2_type(type_: str) -> str:
        d = hub.definitions.get(type_)
        return d.ros2_name if d is not None else type_

    full_texts: dict[str, str] = {}  # type -> its definition with every dependency (definitions never change)

    def full_text(type_: str) -> str:
        text = full_texts.get(type_)
        if text is None:
            text = full_texts[type_] = hub.definitions.full_text(type_)
        return text

    def topics_and_raw_types(args: JsonDict, ctx: CallContext) -> JsonDict:
        pairs = dict(hub.typed_topic_names())
        pairs.setdefault(*ROSOUT)
        names = sorted(pairs)
        return {"topics": names, "types": [ros2_type(pairs[n]) for n in names],
                "typedefs_full_text": [full_text(pairs[n]) for n in names]}

    def message_details(args: JsonDict, ctx: CallContext) -> JsonDict:
        type_ = args.get("type")
        if not isinstance(type_, str) or type_ not in hub.definitions:
            raise ServiceError(f"unknown message type {type_!r}")
        return {"typedefs": hub.definitions.details(type_)}

    def nodes(args: JsonDict, ctx: CallContext) -> JsonDict:
        return {"nodes": list(NODES)}

    def get_time(args: JsonDict, ctx: CallContext) -> JsonDict:
        ns = time.time_ns()
        secs, nsecs = divmod(ns, 1_000_000_000)
        return {"time": {"secs": secs, "nsecs": nsecs, "sec": secs, "nanosec": nsecs}}

    def get_param(args: JsonDict, ctx: CallContext) -> JsonDict:
        name = _name(args)
        if name in hub.params:
            return {"value": json.dumps(hub.params[name]), "successful": True, "reason": ""}
        return {"value": json.dumps(_json_arg(args, "default")), "successful": True, "reason": ""}

    def set_param(args: JsonDict, ctx: CallContext) -> JsonDict:
        name = _name(args)
        if "value" not in args:
            raise ServiceError("value (a JSON string) is required")
        if isinstance(args["value"], str):
            hub.params.check_size(name, args["value"])
        hub.params.set(name, _json_arg(args, "value"))
        return {}

    def delete_param(args: JsonDict, ctx: CallContext) -> JsonDict:
        hub.params.delete(_name(args))
        return {}

    def read_only(args: JsonDict, ctx: CallContext) -> JsonDict:
        raise ServiceError("params are read-only on this server (it has no operator token)")

    if guard is not None:
        set_param, delete_param = guard.require(set_param), guard.require(delete_param)
    elif not open_params:
        set_param = delete_param = read_only

    def has_param(args: JsonDict, ctx: CallContext) -> JsonDict:
        return {"exists": _name(args) in hub.params}

    def get_param_names(args: JsonDict, ctx: CallContext) -> JsonDict:
        return {"names": sorted(hub.params)}

    table = {
        "topics": (topics, "rosapi/Topics"),
        "topics_for_type": (topics_for_type, "rosapi/TopicsForType"),
        "services": (services, "rosapi/Services"),
        "topic_type": (topic_type, "rosapi/TopicType"),
        "service_type": (service_type, "rosapi/ServiceType"),
        "nodes": (nodes, "rosapi/Nodes"),
        "action_servers": (action_servers, "rosapi/GetActionServers"),
        "topics_and_raw_types": (topics_and_raw_types, "rosapi/TopicsAndRawTypes"),
        "message_details": (message_details, "rosapi/MessageDetails"),
        "get_time": (get_time, "rosapi/GetTime"),
        "get_param": (get_param, "rosapi/GetParam"),
        "set_param": (set_param, "rosapi/SetParam"),
        "delete_param": (delete_param, "rosapi/DeleteParam"),
        "has_param": (has_param, "rosapi/HasParam"),
        "get_param_names": (get_param_names, "rosapi/GetParamNames"),
    }
    for short, (fn, type_) in table.items():
        hub.advertise_service(f"/rosapi/{short}", type_, fn)
