"""The checker: our outputs pass it; hand-made bad outputs (conflict, wall, bad action, wrong events, wrong
count, a task never revealed) are refused; unreadable files are bad input."""

from __future__ import annotations

import copy
import json
import subprocess
import sys

import pytest
from lorr_problems import write_problem

from mrsched.errors import InputError
from mrsched.lorr.check import check_output, read_output
from mrsched.lorr.problem import read_problem
from mrsched.lorr.run import LorrRun


@pytest.fixture(scope="module")
def ours(small_problem=None):
    from lorr_problems import SMALL

    p = read_problem(SMALL)
    return p, LorrRun(p, assign="greedy").run(80)


def hand(tmp_path, rows, starts, paths, schedule=None, tasks=((3,),)):
    p = read_problem(write_problem(tmp_path, rows, list(starts), [list(t) for t in tasks]))
    data = {"teamSize": len(starts), "start": [[c // len(rows[0]), c % len(rows[0]), "E"] for c in starts],
            "actualPaths": paths, "actualSchedule": schedule or [""] * len(starts)}
    return data, p


def test_our_output_passes_and_the_count_is_recomputed(ours) -> None:
    p, out = ours
    report = check_output(out, p)
    assert report.ok, report.problems
    assert report.steps == 80 and report.finished == out["numTaskFinished"] > 0


def test_vertex_conflict(tmp_path) -> None:
    data, p = hand(tmp_path, ["...."], [0, 1], ["F", "W"])
    r = check_output(data, p)
    assert not r.ok and r.problems[0] == "timestep 1: vertex conflict (robots 1 and 0)"


def test_edge_conflict(tmp_path) -> None:
    data, p = hand(tmp_path, ["...."], [1, 2], ["F,F", "R,R"])
    data["start"][1][2] = "W"  # robot 1 faces west: both step into each other's cell at timestep 1
    data["actualPaths"] = ["F", "F"]
    r = check_output(data, p)
    assert not r.ok and r.problems[0].startswith("timestep 1: edge conflict")


def test_move_into_a_wall(tmp_path) -> None:
    data, p = hand(tmp_path, ["..@."], [0], ["F,F"])
    r = check_output(data, p)
    assert not r.ok and r.problems[0] == "timestep 2: unallowed move (robot 0)"


def test_unknown_action_and_ragged_paths(tmp_path) -> None:
    data, p = hand(tmp_path, ["...."], [0, 2], ["F,X", "W,W"])
    assert check_output(data, p).problems[0].startswith("robot 0: unknown action 'X'")
    data["actualPaths"] = ["F,,W", "W,W,W"]
    assert check_output(data, p).problems[0].startswith("robot 0: unknown action ''")
    data["actualPaths"] = ["F", "W,W"]
    assert "differ in length" in check_output(data, p).problems[0]


def test_wrong_event_and_wrong_count(ours) -> None:
    p, out = ours
    bad = copy.deepcopy(out)
    bad["events"][3][0] += 1
    r = check_output(bad, p)
    assert not r.ok and r.problems[0].startswith("events differ from the replay at event 3")
    bad = copy.deepcopy(out)
    bad["numTaskFinished"] += 1
    assert check_output(bad, p).problems[0].startswith("numTaskFinished says")


def test_a_task_that_was_never_revealed(tmp_path) -> None:
    data, p = hand(tmp_path, ["...."], [0], ["F,F"], schedule=["1:5"])
    r = check_output(data, p)
    assert not r.ok and "task 5 to robot 0: task already finished" in r.problems[0]


def test_tasks_list_must_match_the_tasks_file(ours) -> None:
    p, out = ours
    bad = copy.deepcopy(out)
    bad["tasks"][0][2] = [0, 0]
    assert "are not line 0 of the tasks file" in check_output(bad, p).problems[0]


def test_unreadable_output_is_bad_input(tmp_path) -> None:
    f = tmp_path / "o.json"
    f.write_text("{not json")
    with pytest.raises(InputError, match="not JSON"):
        read_output(f)
    f.write_text(json.dumps({"teamSize": 1, "start": []}))
    with pytest.raises(InputError, match="missing key 'actualPaths'"):
        read_output(f)


def test_cli_exit_codes(tmp_path, ours) -> None:
    from lorr_problems import SMALL

    p, out = ours
    good, bad = tmp_path / "good.json", tmp_path / "bad.json"
    good.write_text(json.dumps(out))
    worse = copy.deepcopy(out)
    worse["numTaskFinished"] += 2
    bad.write_text(json.dumps(worse))
    cmd = [sys.executable, "-m", "mrsched", "lorr", "check"]
    r = subprocess.run([*cmd, str(good), str(SMALL)], capture_output=True, text=True)
    assert r.returncode == 0 and f"{out['numTaskFinished']} tasks finished" in r.stdout
    r = subprocess.run([*cmd, str(bad), str(SMALL)], capture_output=True, text=True)
    assert r.returncode == 1 and "INVALID: numTaskFinished says" in r.stdout
    (tmp_path / "junk.json").write_text("[]")
    r = subprocess.run([*cmd, str(tmp_path / "junk.json"), str(SMALL)], capture_output=True, text=True)
    assert r.returncode == 2 and "expected a JSON object" in r.stderr and "Traceback" not in r.stderr
