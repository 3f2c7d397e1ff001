"""Replay a saved run from its records: run.json (scenario, overrides, planner, scheduler, options, seed) and, for
a supervised run, commands.json (the operator's overrides and fault commands with the simulated second each was
applied at). No pacing: an observer applies the commands between the same two steps as in the original run,
through the same kernel methods the console used, so the replay's tasks.csv is byte-identical (the faults
themselves are fixed by the scenario and the seed).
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
from mrsched.sim.observe import Observer
from mrsched.tasks.override import OverrideAllocator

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
    """Apply one logged command to ``sim`` now (between two steps) through the kernel's operator methods."""
    what, who = cmd["what"], cmd.get("who", "operator")
    if what == "pin":
        sim.pin(cmd["drop"], cmd["robot"], who=who)
    elif what == "order":
        sim.set_order(cmd["drop"], cmd["kappa"], cmd.get("services"), who=who)
    elif what == "clear":
        sim.clear_overrides(cmd.get("drop"), who=who)
    elif what == "move_task":
        sim.move_task(cmd["task"], cmd["robot"], who=who)
    elif what == "assign":
        sim.assign(cmd["task"], cmd["robot"], who=who)
    elif what == "hold_arrivals":
        sim.hold_arrivals(cmd["seconds"], who=who)
    else:
        verb, kind = what.split("_", 1)
        target = cmd["target"]
        if kind == "cells":
            target = [tuple(c) for c in target]
        sim.inject_fault(kind, target, verb in ("break", "close", "block"), who=who)


class Commands(Observer):
    """Applies each logged command before the step numbered by its ``t`` (same-second commands in order)."""

    def __init__(self, commands: list[dict[str, Any]]) -> None:
        self.todo = sorted(commands, key=lambda c: float(c["t"]))  # stable: same-second commands keep their order
        self.next = 0

    def before_step(self, sim: Simulation) -> None:
        todo = self.todo
        while self.next < len(todo) and float(todo[self.next]["t"]) <= sim.t:
            apply_command(sim, todo[self.next])
            self.next += 1


def replay(run_dir: Path, progress: Callable[[int, int], None] | None = None) -> RunResult:
    """Rerun the run saved in ``run_dir``; InputError if its records are missing or unusable."""
    from mrsched.sim.record import read_run_record

    rec = read_run_record(Path(run_dir))
    cfg = config_from_record(rec)
    commands = read_commands(Path(run_dir))
    supervised = bool(rec.get("supervised")) or any(c["what"] in ("pin", "order", "clear") for c in commands)
    hand = supervised or any(c["what"] in ("assign", "hold_arrivals") for c in commands)
    sim = Simulation(cfg, wrap_scheduler=OverrideScheduler if supervised else None,
                     wrap_allocator=OverrideAllocator if hand else None)  # hand assignments, as in the console
    return run_with_commands(sim, commands, progress, until_s=rec.get("stopped_at_s"))


def run_with_commands(sim: Simulation, commands: list[dict[str, Any]],
                      progress: Callable[[int, int], None] | None = None,
                      until_s: float | None = None) -> RunResult:
    """Run ``sim`` to the end, applying each command before the step numbered by its ``t``; a run that was
    stopped (run.json's ``stopped_at_s``) is replayed to the second it stopped at, not beyond."""
    cmds = sim.add_observer(Commands(commands))
    try:
        if until_s is None:
            return sim.run(progress)
        import time

        from mrsched.sim.observe import Progress

        wall = time.perf_counter()
        watch = None if progress is None else sim.add_observer(Progress(progress))
        try:
            sim.advance(stop=lambda: sim.t >= until_s)
        finally:
            if watch is not None:
                sim.remove_observer(watch)
        return sim.result(wall_s=time.perf_counter() - wall)
    finally:
        sim.remove_observer(cmds)
