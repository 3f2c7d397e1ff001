"""Replay a saved run from its records: run.json (scenario, overrides, planner, scheduler, options, seed) and, for
a supervised run, commands.json (the operator's overrides and fault commands with the simulated second each was
applied at). No pacing: the commands are applied between the same two steps as in the original run, so the
replay's tasks.csv is byte-identical (the faults themselves are fixed by the scenario and the seed).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mrsched.errors import InputError
from mrsched.scheduling.override import OverrideScheduler
from mrsched.sim.config import SimConfig
from mrsched.sim.engine import Simulation
from mrsched.sim.metrics import RunResult
from mrsched.tasks.override import OverrideAllocator, assign_task

COMMANDS_JSON = "commands.json"
#: Commands that change what happens (pause/resume/speed only change the pacing, which changes nothing).
ACTING = ("pin", "order", "clear", "break_robot", "repair_robot", "close_drop", "open_drop", "block_cells",
          "unblock_cells", "move_task", "assign", "hold_arrivals")


def config_from_record(rec: dict[str, Any]) -> SimConfig:
    """The SimConfig that run.json describes (the scenario with its overrides, checked as on the command line)."""
    from mrsched.world.builtin import load_scenario

    opts = rec.get("options") or {}
    return SimConfig(scenario=load_scenario(rec["scenario"], rec.get("overrides") or {}), planner=rec["planner"],
                     scheduler=rec["scheduler"], tasks=int(rec["tasks"]), seed=int(rec["seed"]),
                     planner_options=dict(opts.get("planner") or {}),
                     scheduler_options=dict(opts.get("scheduler") or {}),
                     allocator=rec.get("allocator", "auction"))


def read_commands(run_dir: Path) -> list[dict[str, Any]]:
    """commands.json of a run directory (empty if the run had none), only the commands that act."""
    path = Path(run_dir) / COMMANDS_JSON
    if not path.exists():
        return []
    try:
        cmds = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise InputError(f"cannot read the commands: {e}", where=str(path)) from None
    if not isinstance(cmds, list) or not all(isinstance(c, dict) and "t" in c and "what" in c for c in cmds):
        raise InputError("expected a list of commands with 't' and 'what'", where=str(path))
    return [c for c in cmds if c["what"] in ACTING]


def apply_command(sim: Simulation, cmd: dict[str, Any]) -> None:
    """Apply one logged command to ``sim`` now (between two steps), as the supervisor did."""
    what, who = cmd["what"], cmd.get("who", "operator")
    ov = sim.scheduler
    if what in ("pin", "order", "clear") and not isinstance(ov, OverrideScheduler):
        raise InputError(f"command {what!r} needs a run with the override wrapper (a supervised run)")
    if what == "pin":
        ov.pin(cmd["drop"], cmd["robot"], who=who, t=float(sim.t))  # type: ignore[attr-defined]
    elif what == "order":
        ov.set_order(cmd["drop"], cmd["kappa"], cmd.get("services"), who=who, t=float(sim.t))  # type: ignore[attr-defined]
    elif what == "clear":
        ov.clear(cmd.get("drop"), who=who, t=float(sim.t))  # type: ignore[attr-defined]
    elif what == "move_task":
        sim.move_task(cmd["task"], cmd["robot"], who=who)
    elif what == "assign":
        assign_task(sim, cmd["task"], cmd["robot"], who=who)
    elif what == "hold_arrivals":
        if not isinstance(sim.auction, OverrideAllocator):
            raise InputError("command 'hold_arrivals' needs a run with the allocation override (a supervised run)")
        sim.auction.set_hold(cmd["seconds"])
    else:
        verb, kind = what.split("_", 1)
        target = cmd["target"]
        if kind == "cells":
            target = [tuple(c) for c in target]
        sim.inject_fault(kind, target, verb in ("break", "close", "block"), who=who)


def replay(run_dir: Path, progress: Callable[[int, int], None] | None = None) -> RunResult:
    """Rerun the run saved in ``run_dir``; InputError if its records are missing or unusable."""
    from mrsched.sim.record import read_run_record

    rec = read_run_record(Path(run_dir))
    cfg = config_from_record(rec)
    commands = read_commands(Path(run_dir))
    supervised = bool(rec.get("supervised")) or any(c["what"] in ("pin", "order", "clear") for c in commands)
    sim = Simulation(cfg, wrap_scheduler=OverrideScheduler if supervised else None)
    if supervised or any(c["what"] in ("assign", "hold_arrivals") for c in commands):
        sim.auction = OverrideAllocator(sim.auction)  # hand assignments, as in the live console
    return run_with_commands(sim, commands, progress)


def run_with_commands(sim: Simulation, commands: list[dict[str, Any]],
                      progress: Callable[[int, int], None] | None = None) -> RunResult:
    """Step ``sim`` to the end, applying each command before the step numbered by its ``t``."""
    todo = sorted(commands, key=lambda c: float(c["t"]))  # stable: same-second commands keep their order
    i, last = 0, -1
    while True:
        while i < len(todo) and float(todo[i]["t"]) <= sim.t:
            apply_command(sim, todo[i])
            i += 1
        if not sim.step():
            break
        if progress is not None and sim.done != last:
            last = sim.done
            progress(sim.done, len(sim.tasks))
    return sim.result()
