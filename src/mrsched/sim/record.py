"""run.json: what a run was made of (scenario, ``--set`` overrides, planner, scheduler, options, allocator, tasks,
seed).

Written beside tasks.csv and summary.json so that a run can be told apart from another and replayed: building
``SimConfig`` from these fields (the scenario through ``load_scenario(scenario, overrides)``) reruns it.
The format is documented in docs/scenarios.md ("Overriding fields").
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from mrsched.errors import InputError

RUN_JSON = "run.json"
RUN_JSON_VERSION = 1


def run_record(*, scenario: str, overrides: dict[str, Any], planner: str, scheduler: str,
               planner_options: dict[str, Any], scheduler_options: dict[str, Any], tasks: int, seed: int,
               allocator: str = "auction", command: str | None = None, **extra: Any) -> dict[str, Any]:
    """The run.json dict. ``scenario`` is a built-in name or a scenario file (made absolute, to rerun anywhere).

    ``extra`` holds any further field a rerun needs (JSON values), written as given.
    """
    from mrsched import __version__
    from mrsched.world.builtin import BUILTIN

    scen = scenario if scenario in BUILTIN else str(Path(scenario).resolve())
    rec: dict[str, Any] = {
        "version": RUN_JSON_VERSION,
        "mrsched": __version__,
        "scenario": scen,
        "overrides": dict(overrides),
        "planner": planner,
        "scheduler": scheduler,
        "options": {"planner": dict(planner_options), "scheduler": dict(scheduler_options)},
        "allocator": allocator,
        "tasks": tasks,
        "seed": seed,
        **extra,
    }
    if command:
        rec["command"] = command
    return rec


def write_run_record(out: Path, record: dict[str, Any]) -> Path:
    """Write ``record`` as ``out``/run.json."""
    path = Path(out) / RUN_JSON
    path.write_text(json.dumps(record, indent=2, ensure_ascii=False) + "\n")
    return path


def read_run_record(run_dir: Path) -> dict[str, Any]:
    """run.json of a run directory, checked for the fields a rerun needs (InputError otherwise)."""
    path = Path(run_dir) / RUN_JSON
    try:
        rec = json.loads(path.read_text())
    except OSError as e:
        raise InputError(f"cannot read: {e.strerror}", where=str(path)) from None
    except json.JSONDecodeError as e:
        raise InputError(f"not valid JSON: {e.msg} (line {e.lineno})", where=str(path)) from None
    if not isinstance(rec, dict):
        raise InputError("expected a JSON object", where=str(path))
    for key in ("scenario", "overrides", "planner", "scheduler", "options", "tasks", "seed"):
        if key not in rec:
            raise InputError(f"missing field {key!r}", where=str(path))
    return rec
