"""The supervisor's rosbridge services: argument checks and the calls into a :class:`~mrsched.live.app.LiveRun`.

Every service needs the operator ``token`` (checked by the guard before a handler runs). A handler turns the
wire arguments (0-based indices, cells as ``[x, y]``) into one LiveRun command; bad arguments become a
``ServiceError`` whose text the caller sees.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from mrsched.errors import InputError
from mrsched.live.topics import SERVICE_TYPE
from mrsched.rosbridge.auth import TokenGuard
from mrsched.rosbridge.hub import CallContext, Hub, JsonDict, ServiceError

if TYPE_CHECKING:
    from mrsched.live.app import LiveRun

Handler = Callable[[JsonDict, CallContext], JsonDict]
#: The fault services under ``fault/``: (kind, on); the kind names the request field with the target.
FAULT_SERVICES = {"break_robot": ("robot", True), "repair_robot": ("robot", False), "close_drop": ("drop", True),
                  "open_drop": ("drop", False), "block_cells": ("cells", True), "unblock_cells": ("cells", False)}


def who(args: JsonDict, ctx: CallContext) -> str:
    """Who sent a command: the ``who`` field (default ``operator``) at the client's address."""
    name = args.get("who")
    if not isinstance(name, str) or not name.strip():
        name = "operator"
    return f"{name.strip()[:64]}@{ctx.client or 'server'}"


def int_arg(args: JsonDict, key: str, *, optional: bool = False) -> int | None:
    """An integer field (floats with an integer value accepted, booleans not)."""
    v = args.get(key)
    if v is None and optional:
        return None
    if isinstance(v, bool) or not isinstance(v, int | float) or int(v) != v:
        raise ServiceError(f"field {key!r} must be an integer, got {v!r}")
    return int(v)


def cells_arg(args: JsonDict, key: str = "cells") -> list[tuple[int, int]]:
    """A list of ``[x, y]`` cells."""
    v = args.get(key)
    if not isinstance(v, list) or not v:
        raise ServiceError(f"field {key!r} must be a non-empty list of [x, y] cells, got {v!r}")
    out = []
    for c in v:
        if (not isinstance(c, list | tuple) or len(c) != 2
                or any(isinstance(a, bool) or not isinstance(a, int | float) or int(a) != a for a in c)):
            raise ServiceError(f"field {key!r}: each cell must be [x, y] integers, got {c!r}")
        out.append((int(c[0]), int(c[1])))
    return out


class SupervisorServices:
    """The handlers of one LiveRun's services, installed on a hub under the run's prefix."""

    def __init__(self, run: LiveRun) -> None:
        self.run = run

    def handlers(self) -> dict[str, Handler]:
        return {
            "override/pin": self.pin,
            "override/set_order": self.set_order,
            "override/clear": self.clear,
            "override/assign": self.assign,
            "override/hold_arrivals": self.hold_arrivals,
            "pause": self.pause,
            "resume": self.resume,
            "set_speed": self.set_speed,
            "save": self.save,
            **{f"fault/{name}": self.fault_handler(kind, on) for name, (kind, on) in FAULT_SERVICES.items()},
            "fault/move_task": self.move_task,
        }

    def install(self, hub: Hub, guard: TokenGuard, topic: Callable[[str], str]) -> None:
        for name, handler in self.handlers().items():
            # save writes files under the run lock: a worker thread, so the loop never waits for it
            hub.advertise_service(topic(name), SERVICE_TYPE, guard.require(handler), threaded=name == "save")

    def _call(self, fn: Callable[..., Any], *a: Any, **kw: Any) -> Any:
        if self.run.finished:
            raise ServiceError("the run has finished")
        try:
            out = fn(*a, **kw)
        except InputError as e:
            raise ServiceError(str(e)) from None
        self.run.mark_dirty()
        return out

    def _ok(self, **extra: Any) -> JsonDict:
        return {"ok": True, "t": float(self.run.sim.t), **extra}

    # -- overrides ----------------------------------------------------------------------------------
    def pin(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        drop, robot = int_arg(args, "drop"), int_arg(args, "robot")
        self._call(self.run.pin, drop, robot, who=who(args, ctx))
        return self._ok(pending=self.run.override.pending(drop))

    def set_order(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        drop = int_arg(args, "drop")
        kappa = args.get("kappa")
        if not isinstance(kappa, list):
            raise ServiceError(f"field 'kappa' must be a list of group indices, got {kappa!r}")
        services = int_arg(args, "services", optional=True)
        if services == 0:
            services = None  # 0 = until cleared (ROS messages have no null)
        self._call(self.run.set_order, drop, kappa, services, who=who(args, ctx))
        return self._ok(pending=self.run.override.pending(drop))

    def clear(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        drop = int_arg(args, "drop", optional=True)
        if drop is not None and drop < 0:
            drop = None  # -1 = every drop point
        self._call(self.run.clear, drop, who=who(args, ctx))
        return self._ok()

    def assign(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        task, robot = int_arg(args, "task"), int_arg(args, "robot")
        entry = self._call(self.run.assign, task, robot, who=who(args, ctx))
        return self._ok(task=entry["task"], robot=entry["robot"], previous=entry["from"])

    def hold_arrivals(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        s = self._call(self.run.hold_arrivals, args.get("seconds"), who=who(args, ctx))
        return self._ok(hold_s=s)

    # -- run control --------------------------------------------------------------------------------
    def pause(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        self._call(self.run.pause, who=who(args, ctx))
        return self._ok(paused=True)

    def resume(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        self._call(self.run.resume, who=who(args, ctx))
        return self._ok(paused=False)

    def set_speed(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        s = self._call(self.run.set_speed, args.get("speed"), who=who(args, ctx))
        return self._ok(speed=s)

    def save(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        try:
            path = self.run.save()
        except (InputError, OSError) as e:
            raise ServiceError(str(e)) from None
        return {"ok": True, "path": str(path)}

    # -- faults (issue 10) --------------------------------------------------------------------------
    def fault_handler(self, kind: str, on: bool) -> Handler:
        """The service of one fault command: its target is the ``robot``, the ``drop`` or the ``cells`` field.
        It answers ``changed: false`` (and a note) when it changed nothing, e.g. closing a closed drop point."""

        def handle(args: JsonDict, ctx: CallContext) -> JsonDict:
            target = cells_arg(args) if kind == "cells" else int_arg(args, kind)
            entry = self._call(self.run.operator_fault, kind, target, on, who=who(args, ctx))
            if entry["changed"]:
                return self._ok(changed=True)
            return self._ok(changed=False, note=f"{entry['what']} changed nothing: it was so already")

        return handle

    def move_task(self, args: JsonDict, ctx: CallContext) -> JsonDict:
        task, robot = int_arg(args, "task"), int_arg(args, "robot")
        self._call(self.run.move_task, task, robot, who=who(args, ctx))
        return self._ok()
