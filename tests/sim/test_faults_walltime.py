"""benchmarks/faults_walltime.py: bad arguments are one line and exit 2 before anything runs; a run records
the machine and the load average beside its CSVs."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "faults_walltime.py"


def _module():
    spec = importlib.util.spec_from_file_location("faults_walltime_bench", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("args, where", [
    (["--repeat", "0"], "--repeat"), (["--seeds", "x"], "--seeds"), (["--seeds", "3-1"], "--seeds"),
    (["--tasks", "0"], "--tasks"), (["--scheduler", "nope"], "--scheduler"),
])
def test_bad_arguments_are_one_line_and_exit_2(tmp_path, capsys, args, where):
    out = tmp_path / "out"
    assert _module().main([*args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"faults_walltime: error: {where}:")
    assert not out.exists()


def test_a_run_records_where_it_ran(tmp_path, capsys):
    out = tmp_path / "out"
    assert _module().main(["--seeds", "1", "--tasks", "2", "--scheduler", "fcfs", "--out", str(out)]) == 0
    assert {"walltime-seeds1.csv", "walltime-seeds1-calls.csv", "walltime-seeds1.png",
            "walltime-seeds1.json"} <= {p.name for p in out.iterdir()}
    info = json.loads((out / "walltime-seeds1.json").read_text())
    assert info["cores"] and info["machine"] and len(info["load_average_start"]) == 3
    assert info["args"]["seeds"] == "1" and info["args"]["tasks"] == "2"
    assert len((out / "walltime-seeds1.csv").read_text().splitlines()) == 1 + 2 * 3  # 3 planners × 2 runs
