"""Reading LoRR problems: the shipped one, and bad input as one line naming file, field and value."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from lorr_problems import write_problem

from mrsched.errors import InputError
from mrsched.lorr.problem import read_problem


def test_reads_the_small_problem(small) -> None:
    p = read_problem(small)
    assert (p.rows, p.cols, p.team_size, len(p.tasks)) == (10, 12, 8, 40)
    assert p.pool_size == 12  # int(1.5 * 8)
    assert p.version == "2024 LoRR"
    assert {len(t) for t in p.tasks} == {1, 2, 3}
    assert all(p.passable[c] for t in p.tasks for c in t)
    assert p.errands(40) == p.tasks[0]  # ids run past the file and wrap


@pytest.mark.parametrize(("change", "words"), [
    ({"teamSize": 0}, "teamSize must be a positive integer"),
    ({"teamSize": 5}, "teamSize 5 but the agents file has 2"),
    ({"mapFile": "nope.map"}, "nope.map: cannot read it"),
    ({"numTasksReveal": "x"}, "numTasksReveal must be a positive number"),
    ({"version": "2023 LoRR"}, "not supported"),
])
def test_bad_problem_fields(tmp_path, change, words) -> None:
    path = write_problem(tmp_path, ["...", "..."], [0, 1], [[2], [3]], **change)
    with pytest.raises(InputError, match=words):
        read_problem(path)


def test_a_start_on_an_obstacle_names_the_line(tmp_path) -> None:
    path = write_problem(tmp_path, [".@.", "..."], [0, 1], [[2]])
    with pytest.raises(InputError, match=r"p\.agents: line 3: cell 1 is outside the map or an obstacle"):
        read_problem(path)


def test_a_task_line_that_is_not_cells(tmp_path) -> None:
    path = write_problem(tmp_path, ["...", "..."], [0, 1], [[2]])
    (tmp_path / "p.tasks").write_text("1\n2;3\n")
    with pytest.raises(InputError, match=r"p\.tasks: line 2: expected integer cells, got '2;3'"):
        read_problem(path)


def test_cli_bad_input_is_one_line_and_exit_2(tmp_path) -> None:
    path = write_problem(tmp_path, ["...", "..."], [0, 1], [[2]])
    data = json.loads(path.read_text())
    del data["taskFile"]
    path.write_text(json.dumps(data))
    out = tmp_path / "out.json"
    r = subprocess.run([sys.executable, "-m", "mrsched", "lorr", "run", str(path), "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "missing field 'taskFile'" in r.stderr
    assert "Traceback" not in r.stderr
    assert not out.exists()
