"""Runs that ROS tools open: an MCAP bag of ROS 2 CDR messages, one per topic per simulated second.

The topics and messages are the ROS view of :mod:`mrsched.live.rosview.mapping` under ``/mrsched/ros``: poses
(``geometry_msgs/PoseArray``), plans, markers (``visualization_msgs/MarkerArray``), drop-point state,
metrics and each robot's frame (``tf2_msgs/TFMessage``), every simulated second ``t = 0, 1, …, T`` (the state
at the end of that second), and the occupancy grid and static markers once at ``t = 0``. Log times are
simulated time (nanoseconds from the run's start).
The file is written with ``mcap`` and ``mcap-ros2-support``; Foxglove and ``ros2 bag play`` open it.

:class:`BagRecorder` is an observer of the simulation (:mod:`mrsched.sim.observe`): it records after every
step, so it records ``mrsched run`` (:func:`record_run`) and a live run (:func:`attach_bag`) alike.
The bag is written to a temporary file beside
the target (``X.mcap.<random>.part``) and moved in place by :meth:`BagRecorder.close`: a failed run leaves
nothing half-written at ``X.mcap``.

Crash-safe: the messages go out in chunks, and the chunk is closed and handed to the OS (flushed, not fsync'd)
at least every :data:`FLUSH_EVERY_S` simulated seconds, each time followed by a provisional end of file (a
``DataEnd`` and a ``Footer`` with no summary) that the next chunk overwrites. After ``kill -9`` the ``.part``
file is therefore a valid MCAP without a summary: ``mcap.reader.make_reader(f).iter_messages()`` reads every
message up to the last flush (with no summary the seeking reader reads the file linearly), and ``mrsched bag
recover`` (:mod:`mrsched.live.rosview.recover`) turns it into a complete, indexed file.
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
#: The longest stretch of simulated time whose messages a crash can lose: the chunk is closed this often.
FLUSH_EVERY_S = 10


def _provisional_end() -> bytes:
    """A ``DataEnd``, a ``Footer`` without summary and the closing magic: what makes a file that stops here a
    complete MCAP (no summary, so readers read it linearly)."""
    from mcap.data_stream import RecordBuilder
    from mcap.records import DataEnd, Footer
    from mcap.writer import MCAP0_MAGIC

    b = RecordBuilder()
    DataEnd(data_section_crc=0).write(b)
    Footer(summary_start=0, summary_offset_start=0, summary_crc=0).write(b)
    return b.end() + MCAP0_MAGIC


class _CrashSafeStream:
    """The stream the mcap writer writes to: it holds the bytes until :meth:`flush`, then writes them with the
    provisional end of file in one call and steps back over that end, which the next flush overwrites."""

    def __init__(self, file: Any) -> None:
        self._file = file  # unbuffered (FileIO): one write call per flush
        self._held: list[bytes] = []
        self._pos = 0  # where the bytes written so far end (the provisional end starts here)
        self._held_len = 0
        self._end = _provisional_end()

    def write(self, data: bytes) -> int:
        self._held.append(bytes(data))
        self._held_len += len(data)
        return len(data)

    def tell(self) -> int:
        return self._pos + self._held_len

    def flush(self, *, final: bool = False) -> None:
        data = b"".join(self._held) + (b"" if final else self._end)
        view = memoryview(data)
        while view:
            view = view[self._file.write(view):]
        self._pos += self._held_len
        self._held, self._held_len = [], 0
        self._file.seek(self._pos)
        if final:
            self._file.truncate(self._pos)

    def close(self) -> None:
        self._file.close()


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


def _chunked_writer(*args: Any, **kwargs: Any) -> Any:
    """mcap-ros2-support's writer with a ``flush()`` that closes the chunk in progress and flushes the stream
    (its mcap writer's flush; mcap-ros2-support does not expose it)."""
    from mcap_ros2.writer import Writer

    class ChunkedWriter(Writer):
        def flush(self) -> None:
            self._writer.flush()

    return ChunkedWriter(*args, **kwargs)


class BagRecorder(Observer):
    """Records ``sim`` into ``path``: the static topics and the state now at once, then after every step it
    observes (attach it with ``sim.add_observer``)."""

    def __init__(self, sim: Any, path: Path | str, *, prefix: str = PREFIX,
                 definitions: MessageDefinitions | None = None) -> None:
        self.sim = sim
        self.path = check_bag_path(Path(path), field="path")
        self.prefix = "/" + prefix.strip("/")
        self.defs = definitions or packaged()
        fd, tmp = tempfile.mkstemp(prefix=f"{self.path.name}.", suffix=".part", dir=self.path.parent)
        self._tmp = Path(tmp)
        self._file = _CrashSafeStream(os.fdopen(fd, "wb", buffering=0))
        # chunks close when flushed (below) or when they pass 1 MiB, whichever comes first
        self._writer = _chunked_writer(self._file, chunk_size=1024 * 1024)
        self._file.flush()  # from here on the file is a valid (empty) MCAP
        self._schemas = {name: self._writer.register_msgdef(type_, self.defs.full_text(type_))
                         for name, type_ in ROS_TYPES.items()}
        self._flushed_t: int | None = None  # the simulated second of the last flush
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
        if self._flushed_t is None or t - self._flushed_t >= FLUSH_EVERY_S:
            self._writer.flush()  # close the chunk, hand it to the OS with the provisional end
            self._flushed_t = t

    def close(self) -> Path:
        """Write the last second, finish the file and move it to ``path``."""
        with self._lock:
            if self.closed:
                return self.path
            if self._pending is not None:
                self._flush()
            self._writer.finish()
            self._file.flush(final=True)
            self._file.close()
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(self._tmp, 0o666 & ~umask)  # as a plain open() would have made it, not mkstemp's 0600
            os.replace(self._tmp, self.path)
            self.closed = True
        log.info("bag %s: %d messages, %d seconds", self.path, self.messages, self.seconds)
        return self.path

    @property
    def part(self) -> Path:
        """The file being recorded (``X.mcap.<random>.part``) until :meth:`close` moves it to ``path``."""
        return self._tmp

    def keep_part(self) -> Path:
        """Stop recording but keep what was recorded (an interrupted run): flush the seconds written so far
        with the provisional end and leave the ``.part`` file, which ``mrsched bag recover`` completes. The
        second still pending is dropped (the interrupt may have come while it was being written)."""
        with self._lock:
            if not self.closed:
                self.closed = True
                self._pending = None
                self._writer.flush()
                self._file.close()
                log.info("bag %s not finished: %d messages kept in %s", self.path, self.messages, self._tmp)
        return self._tmp

    def abort(self) -> None:
        """Drop the unfinished file (a run that failed)."""
        with self._lock:
            if not self.closed:
                self.closed = True
                self._file.close()
                self._tmp.unlink(missing_ok=True)


def record_run(sim: Any, path: Path | str, progress: Callable[[int, int], None] | None = None) -> Any:
    """Run ``sim`` to the end as ``Simulation.run`` does, recording it into the bag ``path``; its RunResult.

    A run that fails leaves no bag; an interrupted one (KeyboardInterrupt or another BaseException) leaves its
    ``.part`` file, readable up to the interrupt (:meth:`BagRecorder.keep_part`)."""
    rec = sim.add_observer(BagRecorder(sim, path))
    try:
        result = sim.run(progress)
    except Exception:  # the run failed: nothing half-written
        rec.abort()
        raise
    except BaseException:  # interrupted (Ctrl-C, SIGTERM): the .part file keeps what was recorded
        rec.keep_part()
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
