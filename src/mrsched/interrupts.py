"""Ctrl-C and ``kill`` (SIGINT, SIGTERM) for the long commands: exit 130 or 143 with one line saying what was kept.

Two ways to be stopped. :func:`stop_between_steps` defers the signal: the first one sets a flag that a loop checks
between two steps (so the state it keeps is whole), a second one stops at once. :func:`signals_raise` makes
SIGTERM raise like SIGINT does (:class:`Interrupted`), for code whose work is kept as it goes (a benchmark's
finished runs). Outside the main thread both leave the handlers alone.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

#: Exit codes of a command stopped by a signal: 128 + the signal's number, as a shell reports it.
EXIT_CODES = {signal.SIGINT: 130, signal.SIGTERM: 143}
NAMES = {signal.SIGINT: "SIGINT", signal.SIGTERM: "SIGTERM"}


class Interrupted(BaseException):
    """The command was stopped by ``signum``; ``code`` is its exit code (130 for SIGINT, 143 for SIGTERM).

    A BaseException, as KeyboardInterrupt is: ``except Exception`` (a run that failed) does not swallow it."""

    def __init__(self, signum: int) -> None:
        self.signum = signum
        self.code = EXIT_CODES.get(signum, 128 + int(signum))
        super().__init__(f"interrupted by {NAMES.get(signum, f'signal {signum}')}")


def interrupted_from(exc: BaseException) -> Interrupted:
    """A KeyboardInterrupt as the SIGINT :class:`Interrupted` (an Interrupted as itself)."""
    return exc if isinstance(exc, Interrupted) else Interrupted(signal.SIGINT)


@dataclass
class StopFlag:
    """Set by the first SIGINT/SIGTERM inside :func:`stop_between_steps`; ``signum`` says which."""

    signum: int | None = None

    @property
    def stopped(self) -> bool:
        return self.signum is not None


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@contextmanager
def stop_between_steps() -> Iterator[StopFlag]:
    """Inside: the first SIGINT/SIGTERM sets the flag (the loop stops after its current step), a second one
    raises :class:`Interrupted` at once."""
    flag = StopFlag()
    if not _main_thread():
        yield flag
        return

    def handler(signum, frame):  # type: ignore[no-untyped-def]
        if flag.signum is not None:
            raise Interrupted(signum)
        flag.signum = signum

    old = {s: signal.signal(s, handler) for s in EXIT_CODES}
    try:
        yield flag
    finally:
        for s, h in old.items():
            signal.signal(s, h)


@contextmanager
def signals_raise() -> Iterator[None]:
    """Inside: SIGINT and SIGTERM raise :class:`Interrupted` wherever the main thread is."""
    if not _main_thread():
        yield
        return

    def handler(signum, frame):  # type: ignore[no-untyped-def]
        raise Interrupted(signum)

    old = {s: signal.signal(s, handler) for s in EXIT_CODES}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def ignore_in_worker() -> None:
    """ProcessPool initializer: a worker leaves SIGINT to its parent, which stops it (no traceback per worker)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
