"""The executor interface: how the kernel's robots follow their plans, one step at a time.

The kernel hands an executor its :class:`ExecutorContext` (the fleet, the grid, the execution model, the
executor's random stream, the counters and the fault gate) and, every step, calls :meth:`Executor.execute`.
The planning phase tells it about every new plan (:meth:`Executor.planned`) and asks it whether the fleet has
fallen so far behind its plan that everyone should re-plan (:meth:`Executor.behind`). An executor moves the
robots (``fleet.pos``, ``fleet.occ``, ``fleet.pidx``), reports robots blocked too long in ``fleet.stuck`` and
checks its own invariants (raising :class:`~mrsched.sim.errors.SimulationError`).

Executors are chosen by name (``SimConfig.executor``, or the scenario's ``[execution] model``; default ``"grid"``:
:mod:`mrsched.sim.grid_executor`; ``"kinematic"``: :mod:`mrsched.sim.kinematic`).
A new one lives in its own module and registers itself with :func:`register_executor`; the kernel needs no
change. A continuous-pose executor keeps its poses itself and reports the cell each robot occupies in
``fleet.pos`` (the planners and the read model speak cells).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from mrsched.errors import InputError
from mrsched.sim.state import Fleet
from mrsched.sim.view import Tally
from mrsched.world.execution import ExecutionModel
from mrsched.world.grid import Grid


class MoveGate(Protocol):
    """What faults allow: ``active`` (some fault is on now) and ``hold(want, t)``, which cancels the wanted
    moves (``want[r]``: the cell robot ``r`` steps into, -1: none) of robots a fault stops this step."""

    @property
    def active(self) -> bool: ...

    def hold(self, want: list[int], t: int) -> None: ...


@dataclass(frozen=True)
class ExecutorContext:
    """Everything an executor may read or change."""

    grid: Grid
    fleet: Fleet
    execution: ExecutionModel
    rng: np.random.Generator  # the execution model's stream (delays; the robots phase draws load times from it too)
    count: Tally
    gate: MoveGate


class Executor(Protocol):
    """Moves the robots along their plans; the kernel's only way to move them."""

    name: str

    def planned(self, robots: Iterable[int], t: int, coordinated: bool) -> None:
        """``fleet.path`` of ``robots`` was just replaced at ``t`` (``coordinated``: one joint plan)."""
        ...

    def behind(self, t: int) -> bool:
        """Whether the fleet is so far behind its last joint plan that everyone moving should re-plan."""
        ...

    def execute(self, t: int) -> None:
        """The execute phase of second ``t``: move the robots one step and check the invariants."""
        ...

    def moving_into(self, robots: Iterable[int]) -> dict[int, int]:
        """Of ``robots``, those caught between two cells, each with the cell it is entering
        (``PlanRequest.moving_into``); a discrete executor, whose robots are always in a cell, returns ``{}``."""
        ...


ExecutorFactory = Callable[[ExecutorContext], Executor]
EXECUTORS: dict[str, ExecutorFactory] = {}


def register_executor(name: str, factory: ExecutorFactory) -> ExecutorFactory:
    """Make ``factory`` the executor called ``name`` (a later registration of the same name replaces it)."""
    EXECUTORS[name] = factory
    return factory


def check_executor(name: str, where: str, what: str = "executor") -> str:
    """``name`` if an executor is registered under it, else InputError at ``where`` naming the known ones."""
    if name not in EXECUTORS:
        raise InputError(f"unknown {what} {name!r}; known: {', '.join(sorted(EXECUTORS))}", where=where)
    return name


def make_executor(name: str, ctx: ExecutorContext) -> Executor:
    """The executor called ``name`` on ``ctx``; InputError naming the known ones otherwise."""
    return EXECUTORS[check_executor(name, "executor")](ctx)
