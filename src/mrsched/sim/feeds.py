"""What the simulator's public view tells an allocator or a scheduler that looks ahead (docs/design.md §4–5).

Read from ``Simulation.view()`` and grid distances only, at the moment they are asked: the load at a drop point
(for the demand-aware auction) and the robots on their way to it with a bay cell granted (for
``darts:lookahead``). Expected arrival times are the remaining grid distance at one cell per second.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from mrsched.scheduling.base import WaitingRobot
from mrsched.sim.view import RobotState
from mrsched.tasks.allocation import ALLOCATORS, Allocator, DropLoad, check_allocator

if TYPE_CHECKING:
    from mrsched.sim.engine import Simulation

_CARRYING = (RobotState.TO_PICKUP, RobotState.LOADING, RobotState.HOLDING, RobotState.TO_DROP)


def expected_arrivals(sim: Simulation) -> Callable[[int], Sequence[WaitingRobot]]:
    """``incoming(drop)``: robots driving to a granted bay cell of ``drop``, ``arrival_s`` = expected arrival.

    Robots still loading or holding for a bay cell are left out: the bay may be full, and idling for a robot
    that can only come once someone is served would stall the drop point.
    """

    def incoming(drop: int) -> list[WaitingRobot]:
        view = sim.view()
        out = []
        for rv in view.robots:
            if rv.state == RobotState.TO_DROP and rv.drop == drop:
                eta = view.t + int(sim.grid.dist(rv.goal)[rv.cell])
                out.append(WaitingRobot(robot=rv.id, group=rv.group, arrival_s=float(eta), task=rv.task))
        return out

    return incoming


def drop_loads(sim: Simulation) -> Callable[[int], DropLoad]:
    """``load(drop)``: the current transfer's end and every robot in the bay or carrying its current task there."""
    sc = sim.scenario

    def load(drop: int) -> DropLoad:
        view = sim.view()
        d = view.drops[drop]
        free_at = float(view.t) if d.serving is None else max(float(view.t), d.serving.end_s)
        queue = [(w.group, float(w.arrival_s)) for w in d.waiting]
        anchor = sim.grid.dist(sc.drops[drop].bay[0])
        for rv in view.robots:
            if rv.drop != drop or rv.state not in _CARRYING:
                continue
            if rv.state == RobotState.TO_PICKUP:
                to_load = int(sim.grid.dist(rv.goal)[rv.cell])
                eta = to_load + sc.load_time_s + int(anchor[rv.goal])
            elif rv.state == RobotState.TO_DROP:
                eta = int(sim.grid.dist(rv.goal)[rv.cell])
            else:  # loading or holding at its loading cell
                eta = (sc.load_time_s if rv.state == RobotState.LOADING else 0) + int(anchor[rv.cell])
            queue.append((rv.group, float(view.t + eta)))
        return DropLoad(free_at_s=free_at, queue=tuple(queue))

    return load


def make_allocator(name: str, sim: Simulation) -> Allocator:
    """The allocator called ``name`` wired to ``sim``: ``auction`` (default) or ``demand``."""
    key = check_allocator(name)
    sc = sim.scenario
    if key == "auction":
        return ALLOCATORS[key](sim._travel, sc.load_time_s, sc.service_time_s)

    def kappa(drop: int) -> list[int] | None:
        snap = sim.scheduler.snapshot()
        if "kappa_by_drop" in snap:
            return [int(g) for g in snap["kappa_by_drop"][drop]]
        return [int(g) for g in snap["kappa"]] if "kappa" in snap else None

    return ALLOCATORS[key](sim._travel, sc.load_time_s, sc.service_time_s, n_groups=len(sc.groups),
                           drop_load=drop_loads(sim), kappa=kappa)
