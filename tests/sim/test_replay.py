"""``mrsched run --replay DIR`` reruns a saved run from its records and writes a byte-identical tasks.csv, with
delays and faults, from the command line and for a supervised (live) run with operator commands."""

from __future__ import annotations

import json
import subprocess
import sys

from faultkit import paper_with

from mrsched.scheduling.override import OverrideScheduler
from mrsched.sim import SimConfig, Simulation, tasks_csv, write_run
from mrsched.sim.record import run_record, write_run_record
from mrsched.sim.replay import replay, run_with_commands


def mrsched(*args, cwd):
    return subprocess.run([sys.executable, "-m", "mrsched", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=300)


def test_cli_run_with_delays_and_faults_replays_byte_identical(tmp_path):
    first = tmp_path / "first"
    sets = ["--set", "execution.delay_prob=0.1", "--set", "faults.robot_mtbf_s=900", "--set",
            "faults.robot_mttr_s=200", "--set", 'execution.transfer_time="uniform(45, 65)"']
    p = mrsched("run", "--planner", "cbs", "--scheduler", "darts", "--tasks", "40", "--seed", "3", *sets,
                "--out", str(first), "--format", "json", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    faults = json.loads((first / "faults.json").read_text())
    assert faults and all(f["kind"] == "robot" for f in faults)
    p = mrsched("run", "--replay", str(first), "--out", str(tmp_path / "again"), cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "again" / "tasks.csv").read_bytes() == (first / "tasks.csv").read_bytes()
    assert (tmp_path / "again" / "faults.json").read_bytes() == (first / "faults.json").read_bytes()


def test_replay_of_a_missing_run_is_one_line_and_exit_2(tmp_path):
    p = mrsched("run", "--replay", str(tmp_path / "nothing"), cwd=tmp_path)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and "run.json" in p.stderr


def test_supervised_commands_replay_at_the_same_simulated_second(tmp_path):
    """Pins, orders, a breakdown, a closed drop point, blocked cells and a moved task, applied between steps."""
    sc = paper_with({"delay_prob": 0.05})
    cfg = SimConfig(scenario=sc, planner="ecbs", scheduler="darts", tasks=50, seed=2)
    live = Simulation(cfg, wrap_scheduler=OverrideScheduler)
    commands = []

    def log(t, **c):
        commands.append({"t": float(t), "who": "test", **c})

    while live.t < 900:
        t = live.t
        if t == 200:
            live.scheduler.pin(0, 17, who="test", t=float(t))
            log(t, what="pin", drop=0, robot=17)
        if t == 300:
            busy = max(live.view().robots, key=lambda r: len(r.queue))
            e = live.inject_fault("robot", busy.id, True, who="test")
            log(t, what="break_robot", target=busy.id)
            assert e["what"] == "break_robot"
        if t == 350:
            live.inject_fault("drop", 1, True, who="test")
            log(t, what="close_drop", target=1)
            live.inject_fault("cells", [(12, 8), (12, 9)], True, who="test")
            log(t, what="block_cells", target=[[12, 8], [12, 9]])
        if t == 500:
            live.inject_fault("drop", 1, False, who="test")
            log(t, what="open_drop", target=1)
            live.inject_fault("robot", busy.id, False, who="test")
            log(t, what="repair_robot", target=busy.id)
            live.inject_fault("cells", [(12, 8), (12, 9)], False, who="test")
            log(t, what="unblock_cells", target=[[12, 8], [12, 9]])
        if t == 600:
            queued = [(rv.id, k) for rv in live.view().robots for k in rv.queue]
            if queued:
                r, k = queued[0]
                other = next(o for o in live.fleet.group_robots[live.fleet.group[r]] if o != r)
                live.move_task(k, other, who="test")
                log(t, what="move_task", task=k, robot=other)
        live.step()
    while live.step():
        pass
    res = live.result()
    assert res.summary["robot_faults"] == 1 and res.summary["drop_faults"] == 1 and res.summary["cell_faults"] == 1
    assert res.operator and res.overrides
    out = tmp_path / "live"
    write_run(out, res)
    write_run_record(out, run_record(scenario=str(tmp_path / "s.toml"), overrides={}, planner="ecbs",
                                     scheduler="darts", planner_options={}, scheduler_options={}, tasks=50,
                                     seed=2, supervised=True))
    from mrsched.world.scenario import scenario_to_toml

    (tmp_path / "s.toml").write_text(scenario_to_toml(sc))
    (out / "commands.json").write_text(json.dumps(commands))
    again = replay(out)
    assert tasks_csv(again.records) == tasks_csv(res.records)
    assert again.faults == res.faults and again.overrides == res.overrides

    # Applying the same commands one second late changes the run: the replay really depends on them.
    late = Simulation(cfg, wrap_scheduler=OverrideScheduler)
    shifted = run_with_commands(late, [dict(c, t=c["t"] + 1) for c in commands])
    assert tasks_csv(shifted.records) != tasks_csv(res.records)
