"""Record a live run from the console: operator services that start and stop an MCAP bag of the run.

``/mrsched/bag/start`` ``{token, name?}`` starts a bag ``<run-out>/<name>.mcap`` (default: the run's scenario,
scheduler, seed and the time); it records from the next simulated second on, one message per topic per second,
as ``mrsched run --bag`` does (:mod:`mrsched.live.rosview.bag`). ``/mrsched/bag/stop`` ``{token}`` finishes the file and
answers its path, seconds and messages; ``/mrsched/bag/status`` ``{}`` tells whether a bag is being recorded.
Bags go only into the server's ``--run-out`` directory: a client names a file, never a path.

The recorder runs on the run's own thread: :class:`LiveBag` observes the run's simulation and starts or feeds
the recorder after a step, between two steps, so every second in the bag is one consistent moment.
"""

from __future__ import annotations

import logging
import re
import threading
import time
from pathlib import Path
from typing import Any

from mrsched.live.rosview.bag import BagRecorder, check_bag_path
from mrsched.rosbridge.auth import TokenGuard
from mrsched.rosbridge.hub import CallContext, Hub, JsonDict, ServiceError
from mrsched.sim.observe import Observer

log = logging.getLogger(__name__)
SERVICE_TYPE = "mrsched_msgs/BagControl"
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,80}$")


class LiveBag(Observer):
    """Observes a live run's simulation and records it into a bag while started."""

    def __init__(self, sim: Any, directory: Path | None, label: str = "run") -> None:
        self.sim = sim
        self.directory = None if directory is None else Path(directory)
        self.label = label
        self._lock = threading.Lock()
        self._want: Path | None = None  # a bag asked for, started at the next step
        self.recorder: BagRecorder | None = None
        self.last: JsonDict | None = None

    # ---------------------------------------------------------------- run thread
    def after_step(self, sim: Any, more: bool) -> None:
        with self._lock:
            if self._want is not None:
                self.recorder = BagRecorder(self.sim, self._want)
                self._want = None
            elif self.recorder is not None:
                self.recorder.observe()

    # ---------------------------------------------------------------- any thread
    def start(self, name: str | None = None) -> Path:
        if self.directory is None:
            raise ServiceError("no directory for bags: start the server with --run-out DIR")
        if name is None or name == "":
            name = f"{self.label}-{time.strftime('%Y%m%d-%H%M%S')}"
        if not isinstance(name, str) or not _NAME.match(name.removesuffix(".mcap")):
            raise ServiceError(f"name must be letters, digits, '_', '-' or '.', got {name!r}")
        path = self.directory / f"{name.removesuffix('.mcap')}.mcap"
        with self._lock:
            if self.recorder is not None or self._want is not None:
                raise ServiceError("a bag is already being recorded; stop it first")
            if path.exists():
                raise ServiceError(f"{path.name} exists already in {self.directory}")
            try:
                self.directory.mkdir(parents=True, exist_ok=True)
                check_bag_path(path, field="name")
            except Exception as e:
                raise ServiceError(str(e)) from None
            self._want = path
        return path

    def stop(self) -> JsonDict:
        with self._lock:
            if self._want is not None:  # asked for, but the run has not stepped since (paused)
                path, self._want = self._want, None
                raise ServiceError(f"the run has not moved since the bag was asked for; nothing recorded in {path}")
            rec, self.recorder = self.recorder, None
        if rec is None:
            raise ServiceError("no bag is being recorded")
        path = rec.close()
        self.last = {"path": str(path), "seconds": rec.seconds, "messages": rec.messages}
        return dict(self.last)

    def status(self) -> JsonDict:
        with self._lock:
            rec = self.recorder
            return {"recording": rec is not None or self._want is not None,
                    "path": str(rec.path if rec else self._want or ""), "seconds": rec.seconds if rec else 0,
                    "last": self.last or {}}

    def close(self) -> JsonDict | None:
        """Finish a bag still open (the server is stopping)."""
        try:
            return self.stop()
        except ServiceError:
            return None


def install_bag_control(run: Any, guard: TokenGuard, directory: Path | None, *,
                        prefix: str = "/mrsched/bag") -> LiveBag:
    """Let a :class:`LiveBag` observe a live run and serve its start/stop/status services on the run's hub."""
    sim = run.sim
    label = f"{sim.scenario.name}-{sim.cfg.scheduler}-seed{sim.cfg.seed}"
    bag = sim.add_observer(LiveBag(sim, directory, label))
    hub: Hub = run.hub

    def start(args: JsonDict, ctx: CallContext) -> JsonDict:
        path = bag.start(args.get("name"))
        log.info("bag %s started by client %s", path, ctx.client)
        return {"path": str(path), "recording": True}

    def stop(args: JsonDict, ctx: CallContext) -> JsonDict:
        return bag.stop()

    def status(args: JsonDict, ctx: CallContext) -> JsonDict:
        return bag.status()

    hub.advertise_service(f"{prefix}/start", SERVICE_TYPE, guard.require(start))
    hub.advertise_service(f"{prefix}/stop", SERVICE_TYPE, guard.require(stop), threaded=True)
    hub.advertise_service(f"{prefix}/status", SERVICE_TYPE, status)
    return bag
