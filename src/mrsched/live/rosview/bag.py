"""Runs that ROS tools open: an MCAP bag of ROS 2 CDR messages, one per topic per simulated second.

The topics and messages are the ROS view of :mod:`mrsched.live.rosview.mapping` under ``/mrsched/ros``: poses
(``geometry_msgs/PoseArray``), plans, markers (``visualization_msgs/MarkerArray``), drop-point state and
metrics, every simulated second ``t = 0, 1, …, T`` (the state at the end of that second), and the occupancy
grid and static markers once at ``t = 0``. Log times are simulated time (nanoseconds from the run's start).
The file is written with ``mcap`` and ``mcap-ros2-support``; Foxglove and ``ros2 bag play`` open it.

:class:`BagRecorder` is an observer of the simulation (:mod:`mrsched.sim.observe`): it records after every
step, so it records ``mrsched run`` (:func:`record_run`) and a live run (:func:`attach_bag`) alike.
The bag is written to a temporary file beside
the target and moved in place by :meth:`BagRecorder.close`: a failed run leaves nothing half-written.
"""

from __future__ import annotations

import logging
import os
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mrsched.errors import InputError
from mrsched.live.rosview.mapping import PER_SECOND, PREFIX, ROS_TYPES, static_messages, view_messages
from mrsched.rosbridge.msgdefs import MessageDefinitions, packaged
from mrsched.sim.observe import Observer

log = logging.getLogger(__name__)
NS = 1_000_000_000


def check_bag_path(path: Path, field: str = "bag") -> Path:
    """Refuse, before any run, a bag path that could not be written (one line naming ``field``; the CLI passes
    its flag)."""
    path = Path(path)
    if path.suffix != ".mcap":
        raise InputError(f"must end in .mcap, got {str(path)!r}", where=field)
    if path.is_dir():
        raise InputError("is a directory", where=f"{field} {path}")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"directory {parent} does not exist", where=f"{field} {path}")
    if not os.access(parent, os.W_OK):
        raise InputError(f"cannot write in {parent}", where=f"{field} {path}")
    return path


class BagRecorder(Observer):
    """Records ``sim`` into ``path``: the static topics and the state now at once, then after every step it
    observes (attach it with ``sim.add_observer``)."""

    def __init__(self, sim: Any, path: Path | str, *, prefix: str = PREFIX,
                 definitions: MessageDefinitions | None = None) -> None:
        from mcap_ros2.writer import Writer

        self.sim = sim
        self.path = check_bag_path(Path(path), field="path")
        self.prefix = "/" + prefix.strip("/")
        self.defs = definitions or packaged()
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".part", dir=self.path.parent)
        self._tmp = Path(tmp)
        self._file = os.fdopen(fd, "wb")
        self._writer = Writer(self._file)
        self._schemas = {name: self._writer.register_msgdef(type_, self.defs.full_text(type_))
                         for name, type_ in ROS_TYPES.items()}
        self._lock = threading.Lock()
        self._pending: tuple[int, dict[str, Any]] | None = None  # the latest state of the second not yet written
        self.messages = 0
        self.seconds = 0
        self.closed = False
        for name, msg in static_messages(sim).items():
            self._write(name, msg, 0)
        self.observe()

    def after_step(self, sim: Any, more: bool) -> None:
        self.observe()

    def topic(self, name: str) -> str:
        return f"{self.prefix}/{name}"

    def _write(self, name: str, msg: dict[str, Any], t: int) -> None:
        schema = self._schemas[name]
        # mcap-ros2-support encodes the dict with the schema; built to the definition, it needs no check here
        self._writer.write_message(self.topic(name), schema, msg, log_time=t * NS, publish_time=t * NS,
                                   sequence=self.messages)
        self.messages += 1

    def observe(self) -> None:
        """Note the simulation's state now; a second is written once the run has moved past it (or ends)."""
        if self.closed:
            return
        view = self.sim.view()
        msgs = view_messages(self.sim, view)  # now: plans and records belong to this moment
        with self._lock:
            if self._pending is not None and self._pending[0] != view.t:
                self._flush()
            self._pending = (view.t, msgs)

    def _flush(self) -> None:
        assert self._pending is not None
        t, msgs = self._pending
        for name in PER_SECOND:
            self._write(name, msgs[name], t)
        self.seconds += 1
        self._pending = None

    def close(self) -> Path:
        """Write the last second, finish the file and move it to ``path``."""
        with self._lock:
            if self.closed:
                return self.path
            if self._pending is not None:
                self._flush()
            self._writer.finish()
            self._file.close()
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(self._tmp, 0o666 & ~umask)  # as a plain open() would have made it, not mkstemp's 0600
            os.replace(self._tmp, self.path)
            self.closed = True
        log.info("bag %s: %d messages, %d seconds", self.path, self.messages, self.seconds)
        return self.path

    def abort(self) -> None:
        """Drop the unfinished file (a run that failed)."""
        with self._lock:
            if not self.closed:
                self.closed = True
                self._file.close()
                self._tmp.unlink(missing_ok=True)


def record_run(sim: Any, path: Path | str, progress: Callable[[int, int], None] | None = None) -> Any:
    """Run ``sim`` to the end as ``Simulation.run`` does, recording it into the bag ``path``; its RunResult."""
    rec = sim.add_observer(BagRecorder(sim, path))
    try:
        result = sim.run(progress)
    except BaseException:
        rec.abort()
        raise
    finally:
        sim.remove_observer(rec)
    rec.close()
    return result


def attach_bag(run: Any, path: Path | str) -> BagRecorder:
    """Record a live run (a :class:`~mrsched.live.app.LiveRun`): the recorder observes its simulation.

    Call before the run starts; close the recorder (``.close()``) when the run has ended or been stopped.
    """
    return run.sim.add_observer(BagRecorder(run.sim, path))
