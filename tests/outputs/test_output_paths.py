"""Output paths are checked before any work (one line, exit 2), and --out onto an earlier run needs --force."""

from __future__ import annotations

import json

import pytest

from mrsched.cli import main

DATA = __import__("pathlib").Path(__file__).resolve().parents[1] / "data" / "movingai"


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("mrsched: error:"), err
    return err[0]


@pytest.mark.parametrize("args,flag", [
    (["run", "--tasks", "3", "--out", "/proc/x"], "--out /proc/x"),
    (["run", "--tasks", "3", "--bag", "/proc/x.mcap"], "--bag /proc/x.mcap"),
    (["bench", "--planners", "astar", "--schedulers", "fcfs", "--seeds", "0", "--tasks", "3", "--out", "/proc/x"],
     "--out /proc/x"),
    (["plan", "--map", str(DATA / "random-32-32-20.map"), "--scen", str(DATA / "random-32-32-20-random-1.scen"),
      "--agents", "2", "--out", "/proc/x.txt"], "--out /proc/x.txt"),
])
def test_an_unwritable_output_is_refused_before_the_work(args, flag, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(args) == 2
    line = one_line_error(capsys)
    assert flag in line and "cannot write" in line
    assert not (tmp_path / "runs").exists()


def test_plot_refuses_an_unwritable_png_before_drawing(tmp_path, capsys):
    assert main(["run", "--tasks", "3", "--trace", "--out", str(tmp_path / "r")]) == 0
    capsys.readouterr()
    assert main(["plot", "trajectories", str(tmp_path / "r"), "--out", "/proc/x.png"]) == 2
    assert "cannot write" in one_line_error(capsys)


def test_out_onto_an_earlier_run_is_refused_and_force_clears_it(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["run", "--tasks", "3", "--out", str(out)]) == 0
    (out / "faults.json").write_text("[]\n")  # a file of the earlier run the new one would not write
    capsys.readouterr()
    assert main(["run", "--tasks", "4", "--out", str(out)]) == 2
    assert "is not empty" in one_line_error(capsys)
    assert json.loads((out / "run.json").read_text())["tasks"] == 3  # untouched
    assert main(["run", "--tasks", "4", "--out", str(out), "--force"]) == 0
    assert json.loads((out / "run.json").read_text())["tasks"] == 4
    assert not (out / "faults.json").exists()


def test_force_never_clears_a_directory_that_holds_no_results(tmp_path, capsys):
    (tmp_path / "mine.txt").write_text("keep me")
    assert main(["run", "--tasks", "3", "--out", str(tmp_path), "--force"]) == 2
    assert "holds no mrsched results" in one_line_error(capsys)
    assert (tmp_path / "mine.txt").read_text() == "keep me"


@pytest.mark.parametrize("cmd", [["run"], ["bench", "--planners", "astar", "--seeds", "0"]])
def test_tasks_has_an_upper_bound(cmd, capsys, tmp_path):
    assert main([*cmd, "--tasks", "10000000", "--out", str(tmp_path / "o")]) == 2
    line = one_line_error(capsys)
    assert "--tasks" in line and "100,000" in line
