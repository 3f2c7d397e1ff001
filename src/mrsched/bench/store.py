"""A benchmark's runs kept as they finish, so that an interrupted or killed ``mrsched bench`` loses none of them.

``OUT/bench.json`` holds the arguments that define the grid; ``OUT/runs/NNNNN.json`` holds run ``NNNNN`` of the
grid (its summary row, its task rows, the bandit's estimates, or the reason it failed), written whole (a temp file
renamed) the moment it ends. ``mrsched bench --resume OUT`` rebuilds the grid from bench.json, keeps every run
whose file matches its spec, and runs only the others; the tables come out as from an uninterrupted bench.
"""

from __future__ import annotations

import dataclasses
import json
import os
import tempfile
from pathlib import Path
from typing import Any

from mrsched.bench.grid import RunSpec
from mrsched.errors import InputError
from mrsched.records import read_json_file

BENCH_JSON = "bench.json"
RUNS_DIR = "runs"
VERSION = 1
#: make_grid's arguments that bench.json records (everything that defines the grid; not how it is executed).
GRID_ARGS = ("scenario", "planners", "schedulers", "seeds", "tasks", "time_limit_s", "w", "sets", "sweeps",
             "allocator", "model")
#: The bench's table options, recorded beside them so that a resumed bench writes the same tables.
TABLE_ARGS = ("equivalence_margin", "pair")


def _plain(v: Any) -> Any:
    """NumPy scalars as Python numbers (JSON has no int64)."""
    if hasattr(v, "item") and not isinstance(v, list | dict | str):
        return v.item()
    raise TypeError(f"cannot store {type(v).__name__}")


def _write_atomic(path: Path, doc: Any) -> None:
    text = json.dumps(doc, ensure_ascii=False, default=_plain, allow_nan=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text + "\n")
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def spec_key(spec: RunSpec) -> Any:
    """The run's identity as JSON (everything it was made of): a stored run is kept only for the same spec."""
    return json.loads(json.dumps(dataclasses.asdict(spec), default=_plain))


def write_bench_json(out: Path, args: dict[str, Any], n_runs: int) -> None:
    _write_atomic(Path(out) / BENCH_JSON, {"version": VERSION, "runs": n_runs, "grid": args})


def read_bench_json(out: Path) -> dict[str, Any]:
    """The grid arguments of the bench in ``out``; InputError naming the flag if it is not a bench directory."""
    path = Path(out) / BENCH_JSON
    if not path.is_file():
        raise InputError(f"no {BENCH_JSON} here (not a benchmark directory written by mrsched bench)",
                         where=f"--resume {out}")
    doc = read_json_file(path, BENCH_JSON)
    if not isinstance(doc, dict) or doc.get("version") != VERSION or not isinstance(doc.get("grid"), dict):
        raise InputError(f"expected version {VERSION} with a 'grid' object", where=str(path))
    grid = doc["grid"]
    unknown = sorted(set(grid) - set(GRID_ARGS) - set(TABLE_ARGS))
    if unknown:
        raise InputError(f"unknown grid argument {unknown[0]!r}", where=str(path))
    return grid


class RunStore:
    """The runs of one grid in ``out/runs``: :meth:`save` as each finishes, :meth:`load` to resume."""

    def __init__(self, out: Path, specs: list[RunSpec]) -> None:
        self.dir = Path(out) / RUNS_DIR
        self.specs = specs
        self._index = {id(s): i for i, s in enumerate(specs)}

    def path(self, i: int) -> Path:
        return self.dir / f"{i:05d}.json"

    def save(self, spec: RunSpec, result: dict[str, Any]) -> None:
        i = self._index[id(spec)]
        self.dir.mkdir(parents=True, exist_ok=True)
        _write_atomic(self.path(i), {"index": i, "spec": spec_key(spec), **result})

    def load(self, i: int) -> dict[str, Any] | None:
        """Run ``i``'s stored result (a run dict or ``{"failed": reason}``), None if missing or for another spec."""
        path = self.path(i)
        if not path.is_file():
            return None
        try:
            doc = read_json_file(path, "a stored run", allow_nan=True)
        except InputError:
            return None  # cut short by a crash before the rename cannot happen; anything else: run it again
        if not isinstance(doc, dict) or doc.get("spec") != spec_key(self.specs[i]):
            return None
        if "failed" in doc:
            return {"failed": str(doc["failed"])}
        if not all(isinstance(doc.get(k), t) for k, t in (("summary", dict), ("tasks", list),
                                                             ("estimates", list))):
            return None
        return {k: doc[k] for k in ("summary", "tasks", "estimates")}

    def loaded(self) -> dict[int, dict[str, Any]]:
        """Every run already stored for this grid."""
        found = {}
        for i in range(len(self.specs)):
            r = self.load(i)
            if r is not None:
                found[i] = r
        return found
