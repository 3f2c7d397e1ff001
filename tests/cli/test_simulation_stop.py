"""A run the simulator stops (an invariant broke, or the time limit passed) ends in one line and exit 1, not a
traceback: it is not bad input (exit 2), and the message names the unfinished tasks."""

from __future__ import annotations

from mrsched.cli import main
from mrsched.sim import Simulation
from mrsched.sim.errors import SimulationError


def test_a_stopped_simulation_is_one_line_and_exit_1(tmp_path, monkeypatch, capsys) -> None:
    def stop(self, *args, **kwargs):
        raise SimulationError("1 tasks not done after 10 s: task 0 waiting for a bay cell at D1")

    monkeypatch.setattr(Simulation, "run", stop)
    monkeypatch.setattr(Simulation, "advance", stop)  # mrsched run steps through advance (stopped by Ctrl-C)
    code = main(["run", "--tasks", "1", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1
    assert err[-1] == "mrsched: simulation stopped: 1 tasks not done after 10 s: task 0 waiting for a bay cell at D1"
    assert not any("Traceback" in line for line in err)
