"""benchmarks/compare_runs.py: the per-instance speed-up between two planners.runs.csv files, on tiny fake runs."""

from __future__ import annotations

import csv
import importlib.util
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "compare_runs.py"
FIELDS = ["map", "scen", "agents", "planner", "high_level", "variant", "status", "valid", "runtime_s", "sum_of_costs"]


@pytest.fixture(scope="module")
def cr():
    spec = importlib.util.spec_from_file_location("compare_runs_bench", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    yield mod
    sys.modules.pop(spec.name, None)


def _write(path: Path, rows: list[tuple]) -> Path:
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(FIELDS)
        w.writerows(rows)
    return path


def test_median_speed_up_over_instances_both_solved(cr, tmp_path: Path, capsys) -> None:
    f = _write(tmp_path / "runs.csv", [
        ("m", "1", "10", "cbs", "native", "", "solved", "True", "1.0", "50"),
        ("m", "1", "10", "cbs", "python", "", "solved", "True", "4.0", "50"),
        ("m", "2", "10", "cbs", "native", "", "solved", "True", "2.0", "60"),
        ("m", "2", "10", "cbs", "python", "", "solved", "True", "4.0", "60"),
        ("m", "3", "10", "cbs", "native", "", "solved", "True", "3.0", "70"),
        ("m", "3", "10", "cbs", "python", "", "timeout", "", "30.0", ""),  # not both solved: left out
        ("m", "1", "10", "cbs", "native", "no bypass", "solved", "True", "9.0", "50"),  # an ablation variant
    ])
    assert cr.main([f"{f}:high_level=native", f"{f}:high_level=python"]) == 0
    row = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("| cbs | all"))
    assert row == "| cbs | all | 3 | 3 / 2 | 2 | 3.00x | True |"  # ratios 4 and 2


def test_bad_input_is_one_line_and_exit_2(cr, tmp_path: Path, capsys) -> None:
    f = _write(tmp_path / "runs.csv", [])
    assert cr.main([f"{tmp_path / 'none.csv'}:high_level=native", f"{f}:high_level=python"]) == 2
    assert capsys.readouterr().err.strip() == f"error: {tmp_path / 'none.csv'}: no such file"
    assert cr.main([f"{f}:engine", f"{f}:high_level=python"]) == 2
    assert "expected FILE:COLUMN=VALUE" in capsys.readouterr().err
