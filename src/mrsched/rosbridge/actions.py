"""ROS 2 actions over rosbridge: goals, feedback, results and cancellation, served in Python or by a client.

The ops (as roslibpy's ``ActionClient`` and roslibjs's ``Action`` send them):

* ``send_action_goal`` ``{id, action, action_type, args, feedback}`` — the caller starts a goal; ``id`` names
  it in every later message;
* ``action_feedback`` ``{id, action, values}`` and ``action_result`` ``{id, action, values, status, result}`` —
  what the caller gets back (``status`` is ``action_msgs/GoalStatus``: 4 succeeded, 5 canceled, 6 aborted;
  ``result: false`` with an error text in ``values`` when the goal failed);
* ``cancel_action_goal`` ``{id, action}`` — the caller asks to stop its goal;
* ``advertise_action`` ``{action, type}`` / ``unadvertise_action`` ``{action}`` — a client becomes the action
  server: goals are forwarded to it (with a hub-made id) and its feedback and result relayed back.

Server-side code registers with ``hub.advertise_action(name, type, handler)``; ``handler(args, goal)`` runs in
a worker thread, reports progress with ``goal.feedback(values)``, polls ``goal.cancel_requested`` and returns
the result values (raising :class:`ServiceError` aborts the goal with its text). :class:`Actions` holds the
actions and the running goals; the hub composes it.
"""

from __future__ import annotations

import asyncio
import itertools
import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from mrsched.rosbridge.clients import Clients
from mrsched.rosbridge.connection import Connection
from mrsched.rosbridge.ops import msg_id, reply_options
from mrsched.rosbridge.wire import SERVER, JsonDict, ProtocolError, ServiceError, norm_name, norm_type, render

log = logging.getLogger("mrsched.rosbridge.hub")

SUCCEEDED, CANCELED, ABORTED = 4, 5, 6
_goal_ids = itertools.count(1)


class GoalHandle:
    """One goal of a server-side action, as its handler sees it (thread-safe)."""

    def __init__(self, actions: Actions, goal: _Goal, args: JsonDict) -> None:
        self._actions = actions
        self.action = goal.action
        self.args = args
        self.client = goal.caller
        self._goal = goal
        self._cancel = threading.Event()

    @property
    def cancel_requested(self) -> bool:
        """True once the caller asked to cancel (or disconnected)."""
        return self._cancel.is_set()

    def request_cancel(self) -> None:
        """Ask the handler to stop (the caller cancelled or went away, the server shuts down)."""
        self._cancel.set()

    def wait_cancel(self, timeout: float) -> bool:
        """Sleep up to ``timeout`` s, waking early on a cancel request; returns whether one came."""
        return self._cancel.wait(timeout)

    def feedback(self, values: JsonDict) -> None:
        """Send ``values`` to the caller as ``action_feedback`` (from any thread)."""
        self._actions.call_soon(self._actions.send_feedback, self._goal, values)


ActionHandler = Callable[[JsonDict, GoalHandle], JsonDict | None]


@dataclass
class _Action:
    name: str
    type: str | None
    provider: str  # SERVER or a connection id
    spelling: str
    handler: ActionHandler | None = None


@dataclass
class _Goal:
    key: str  # hub-wide id: what a client provider sees as the goal id
    action: str  # canonical action name
    caller: str  # connection id
    caller_id: Any  # the caller's id of the goal
    spelling: str  # the caller's spelling of the action name
    provider: str
    feedback: bool = True
    compression: str = "none"
    fragment_size: int | None = None
    handle: GoalHandle | None = None


class Actions:
    """Every action of the hub and every running goal; the server-side API and the client ops."""

    def __init__(self, clients: Clients, call_soon: Callable[..., None]) -> None:
        self.clients = clients
        self.call_soon = call_soon  # runs a function on the hub's loop (from any thread)
        self._actions: dict[str, _Action] = {}
        self._goals: dict[str, _Goal] = {}
        self._goal_tasks: set[asyncio.Task] = set()

    def ops(self) -> dict[str, Callable[[Connection, JsonDict], None]]:
        return {"send_action_goal": self.op_send_action_goal, "cancel_action_goal": self.op_cancel_action_goal,
                "advertise_action": self.op_advertise_action, "unadvertise_action": self.op_unadvertise_action,
                "action_feedback": self.op_action_feedback, "action_result": self.op_action_result}

    def __len__(self) -> int:
        return len(self._actions)

    # ---------------------------------------------------------------- server side (loop thread)
    def add(self, name: str, type_: str | None, handler: ActionHandler) -> None:
        self._actions[name] = _Action(name, type_, SERVER, name, handler)

    def cancel_all_goals(self) -> int:
        """Ask every running server-side goal to stop (the server is shutting down); how many were asked."""
        n = 0
        for goal in list(self._goals.values()):
            if goal.handle is not None and not goal.handle.cancel_requested:
                goal.handle.request_cancel()
                n += 1
        return n

    def names(self) -> list[tuple[str, str]]:
        """``(name, type)`` of every action served, sorted."""
        return sorted((a.name, a.type or "") for a in self._actions.values())

    # ---------------------------------------------------------------- client ops
    def refuse_goal(self, conn: Connection, msg: JsonDict, why: str) -> None:
        """Answer a goal that is not started (the rate limit) with an aborted ``action_result``."""
        goal = _Goal("", norm_name(msg.get("action"), "action"), conn.id, msg_id(msg), msg.get("action"), "")
        self._send_result(goal, why, ABORTED, False)

    def op_send_action_goal(self, conn: Connection, msg: JsonDict) -> None:
        spelling = msg.get("action")
        caller_id = msg_id(msg)
        compression, fragment_size = reply_options(self.clients, conn, msg)
        name = norm_name(spelling, "action")
        goal = _Goal(f"goal:{name}:{next(_goal_ids)}", name, conn.id, caller_id, spelling, "",
                     feedback=msg.get("feedback", True) is not False, compression=compression,
                     fragment_size=fragment_size)
        act = self._actions.get(name)
        if act is None:
            self._send_result(goal, f"unknown action {name}", ABORTED, False)
            return
        want = msg.get("action_type")
        if want and act.type and norm_type(want) != norm_type(act.type):
            self._send_result(goal, f"action {name} has type {act.type}, not {want}", ABORTED, False)
            return
        args = msg.get("args", {})
        if args is None or args == []:
            args = {}
        if not isinstance(args, dict):
            self._send_result(goal, "args must be an object", ABORTED, False)
            return
        goal.provider = act.provider
        self._goals[goal.key] = goal
        if act.handler is None:
            provider = self.clients.get(act.provider)
            if provider is None:
                self._finish(goal, "action server disconnected", ABORTED, False)
                return
            provider.push(render({"op": "send_action_goal", "id": goal.key, "action": act.spelling,
                                  "action_type": act.type or want or "", "args": args, "feedback": True}))
            return
        goal.handle = GoalHandle(self, goal, args)
        task = asyncio.get_running_loop().create_task(self._run_goal(act, goal))
        self._goal_tasks.add(task)
        task.add_done_callback(self._goal_tasks.discard)

    def op_cancel_action_goal(self, conn: Connection, msg: JsonDict) -> None:
        name = norm_name(msg.get("action"), "action")
        caller_id = msg_id(msg)
        goal = next((g for g in self._goals.values()
                     if g.caller == conn.id and g.action == name and g.caller_id == caller_id), None)
        if goal is None:
            raise ProtocolError(f"cancel_action_goal: no goal {caller_id!r} of {name} from this client")
        self._cancel_goal(goal)

    def op_advertise_action(self, conn: Connection, msg: JsonDict) -> None:
        spelling = msg.get("action")
        name = norm_name(spelling, "action")
        old = self._actions.get(name)
        if old is not None and old.provider == SERVER:
            raise ProtocolError(f"action {name} is provided by the server and cannot be replaced")
        if old is not None and old.provider != conn.id:
            log.warning("action %s: client %s replaces client %s", name, conn.id, old.provider)
            self.drop(name, "action server was replaced")
        type_ = msg.get("type") or msg.get("action_type")
        norm_type(type_)
        self._actions[name] = _Action(name, type_, conn.id, spelling)
        conn.actions.add(name)

    def op_unadvertise_action(self, conn: Connection, msg: JsonDict) -> None:
        name = norm_name(msg.get("action"), "action")
        act = self._actions.get(name)
        if act is None or act.provider != conn.id:
            raise ProtocolError(f"unadvertise_action {name}: not advertised by this client")
        self.drop(name, "action was unadvertised")

    def _provider_goal(self, conn: Connection, msg: JsonDict, op: str) -> _Goal:
        gid = msg.get("id")
        goal = self._goals.get(gid) if isinstance(gid, str) else None
        if goal is None or goal.provider != conn.id:
            raise ProtocolError(f"{op} with unknown goal id {gid!r}")
        return goal

    def op_action_feedback(self, conn: Connection, msg: JsonDict) -> None:
        goal = self._provider_goal(conn, msg, "action_feedback")
        values = msg.get("values", {})
        if not isinstance(values, dict):
            raise ProtocolError("action_feedback: values must be an object")
        self.send_feedback(goal, values)

    def op_action_result(self, conn: Connection, msg: JsonDict) -> None:
        goal = self._provider_goal(conn, msg, "action_result")
        status = msg.get("status", SUCCEEDED)
        if isinstance(status, bool) or not isinstance(status, int):
            raise ProtocolError(f"action_result: status must be an integer, got {status!r}")
        ok = msg.get("result", True) is not False
        values = msg.get("values")
        if ok:
            values = values if isinstance(values, dict) else {}
        elif not isinstance(values, str):
            values = "action failed" if values is None else str(values)
        self._finish(goal, values, status, ok)

    # ---------------------------------------------------------------- internals (loop thread)
    async def _run_goal(self, act: _Action, goal: _Goal) -> None:
        handle = goal.handle
        assert handle is not None and act.handler is not None
        try:
            values = await asyncio.to_thread(act.handler, handle.args, handle)
            values = {} if values is None else values
            if not isinstance(values, dict):
                raise TypeError(f"handler returned {type(values).__name__}, not a dict")
            status = CANCELED if handle.cancel_requested else SUCCEEDED
            self._finish(goal, values, status, True)
        except ServiceError as e:
            self._finish(goal, str(e), ABORTED, False)
        except Exception as e:
            log.exception("action %s failed", act.name)
            self._finish(goal, f"action {act.name} failed: {type(e).__name__}: {e}", ABORTED, False)

    def _cancel_goal(self, goal: _Goal) -> None:
        if goal.handle is not None:
            goal.handle.request_cancel()
            return
        provider = self.clients.get(goal.provider)
        if provider is not None:
            spelling = self._actions[goal.action].spelling if goal.action in self._actions else goal.action
            provider.push(render({"op": "cancel_action_goal", "id": goal.key, "action": spelling}))

    def send_feedback(self, goal: _Goal, values: JsonDict) -> None:
        if goal.key not in self._goals or not goal.feedback:
            return
        conn = self.clients.get(goal.caller)
        if conn is None:
            return
        out: JsonDict = {"op": "action_feedback", "action": goal.spelling, "values": values}
        if goal.caller_id is not None:
            out["id"] = goal.caller_id
        conn.push(render(out, goal.compression, goal.fragment_size), ("pub", f"feedback:{goal.key}"))

    def _send_result(self, goal: _Goal, values: Any, status: int, ok: bool) -> None:
        conn = self.clients.get(goal.caller)
        if conn is None:
            return
        out: JsonDict = {"op": "action_result", "action": goal.spelling, "values": values, "status": status,
                         "result": ok}
        if goal.caller_id is not None:
            out["id"] = goal.caller_id
        conn.push(render(out, goal.compression, goal.fragment_size))

    def _finish(self, goal: _Goal, values: Any, status: int, ok: bool) -> None:
        if self._goals.pop(goal.key, None) is None:
            return
        self._send_result(goal, values, status, ok)

    def drop(self, name: str, why: str) -> None:
        act = self._actions.pop(name, None)
        if act is None:
            return
        prov = self.clients.get(act.provider)
        if prov is not None:
            prov.actions.discard(name)
        for goal in list(self._goals.values()):
            if goal.action == name:
                if goal.handle is not None:
                    goal.handle.request_cancel()
                else:
                    self._finish(goal, why, ABORTED, False)

    def forget(self, conn: Connection) -> None:
        """A disconnecting client: its actions go, its goals are cancelled."""
        for name in list(conn.actions):
            act = self._actions.get(name)
            if act is not None and act.provider == conn.id:
                self.drop(name, "action server disconnected")
        for goal in list(self._goals.values()):
            if goal.caller == conn.id:
                self._cancel_goal(goal)
                if goal.handle is None:
                    self._goals.pop(goal.key, None)
