"""Watching a run: observers the simulation calls around every step and for every event.

An observer subclasses :class:`Observer` and overrides what it needs. :meth:`Simulation.add_observer
<mrsched.sim.engine.Simulation.add_observer>` attaches one (``attached`` is called then, between two steps);
``before_step`` runs at the start of every step that will advance the run, ``after_step`` at its end (``more``
is False for the step that finished the last task), and ``on_event`` for every operator command and every
fault that starts or ends. Observers only watch, except where they are the operator (replay applies its
commands in ``before_step``). The progress bar, ``--trace``, ``--bag``, the live ROS view and the
``/mrsched/run`` action's feedback are observers; :meth:`Simulation.advance` is the one loop that steps a run.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from mrsched.sim.engine import Simulation


class Observer:
    """Does nothing; subclasses override the callbacks they need."""

    def attached(self, sim: Simulation) -> None:
        """Attached to ``sim`` between two steps (record the state so far here)."""

    def before_step(self, sim: Simulation) -> None:
        """Second ``sim.t`` is about to be simulated."""

    def after_step(self, sim: Simulation, more: bool) -> None:
        """A step ended (``more``: the run goes on; False: every task is done)."""

    def on_event(self, sim: Simulation, event: dict[str, Any]) -> None:
        """Something happened between or inside steps: an operator command or a fault starting or ending."""


class Progress(Observer):
    """Calls ``report(done, total)`` each time tasks complete."""

    def __init__(self, report: Callable[[int, int], None]) -> None:
        self.report = report
        self.last = -1

    def after_step(self, sim: Simulation, more: bool) -> None:
        if sim.done != self.last:
            self.last = sim.done
            self.report(sim.done, len(sim.tasks))
