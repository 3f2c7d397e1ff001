"""The kinematic executor: closed-form motion times, plan order through the dependency graph, whole runs."""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mrsched.errors import InputError
from mrsched.sim import SimConfig, Simulation, tasks_csv
from mrsched.sim.executor import ExecutorContext
from mrsched.sim.kinematic import KinematicExecutor
from mrsched.sim.kinematic_profile import KinematicParams
from mrsched.sim.state import Fleet
from mrsched.sim.view import RobotState, Tally
from mrsched.world.execution import ExecutionModel
from mrsched.world.grid import Grid

P = KinematicParams()
OPEN5 = ["....."] * 5


class _NoFaults:
    active = False

    def hold(self, want: list[int], t: int) -> None:  # pragma: no cover - never called while inactive
        raise AssertionError("no faults here")


def _executor(lines: list[str], starts: list[int], params: KinematicParams = P) -> KinematicExecutor:
    grid = Grid.from_lines(lines)
    n = len(starts)
    occ = [-1] * grid.size
    for r, c in enumerate(starts):
        occ[c] = r
    fleet = Fleet(group=[0] * n, parking=list(starts), load_cell=list(starts), group_robots=[list(range(n))],
                  pos=list(starts), goal=list(starts), path=[[c] for c in starts], pidx=[0] * n,
                  state=[RobotState.IDLE] * n, timer=[0] * n, queue=[deque() for _ in range(n)], cur_task=[-1] * n,
                  slot=[-1] * n, blocked=[0] * n, occ=occ, backlog=[0] * n, broken=[False] * n,
                  slow_every=[1] * n, next_move_t=[0] * n)
    ctx = ExecutorContext(grid=grid, fleet=fleet, execution=ExecutionModel(), rng=np.random.default_rng(0),
                          count=Tally(), gate=_NoFaults())
    ex = KinematicExecutor(ctx, params)
    ex.record_arrivals = True
    return ex


def _follow(ex: KinematicExecutor, paths: dict[int, list[int]], coordinated: bool, steps: int = 60) -> None:
    fl = ex.ctx.fleet
    for r, p in paths.items():
        fl.path[r], fl.pidx[r] = list(p), 0
    ex.planned(paths, 0, coordinated)
    for t in range(steps):
        ex.execute(t)


def _cell(row: int, col: int, width: int = 5) -> int:
    return row * width + col


def _drive_by_hand(d: float, p: KinematicParams) -> float:
    """Accelerate to v (v/a s, v²/2a m), cruise, brake (v/a s, v²/2a m); a triangle when d < v²/a."""
    v, a = p.v_max, p.a_max
    if d >= v * v / a:
        return (d - v * v / a) / v + 2 * v / a
    return 2 * math.sqrt(d / a)


def test_straight_line_takes_distance_over_v_plus_the_acceleration_terms_per_cell():
    ex = _executor(OPEN5, [_cell(2, 0)])
    _follow(ex, {0: [_cell(2, c) for c in range(5)]}, coordinated=False)
    per_cell = P.cell_m / P.v_max + P.v_max / P.a_max  # stop-and-go: every cell from rest to rest
    times = [tau for tau, _, _ in ex.arrivals]
    assert times == pytest.approx([k * per_cell for k in range(1, 5)], abs=1e-9)
    assert ex.ctx.fleet.pos[0] == _cell(2, 4)
    assert ex.poses()[0] == pytest.approx((4 * P.cell_m, 2 * P.cell_m, 0.0))


def test_a_corner_adds_a_quarter_turn_and_facing_backwards_a_half_turn():
    ex = _executor(OPEN5, [_cell(0, 0)])
    path = [_cell(0, 0), _cell(0, 1), _cell(0, 2), _cell(1, 2), _cell(2, 2)]
    _follow(ex, {0: path}, coordinated=False)
    per_cell = _drive_by_hand(P.cell_m, P)
    quarter = (math.pi / 2) / P.turn_rate
    assert ex.arrivals[-1][0] == pytest.approx(4 * per_cell + quarter, abs=1e-9)
    assert ex.poses()[0][2] == pytest.approx(math.pi / 2)  # facing down the rows
    back = _executor(OPEN5, [_cell(0, 4)])  # starts facing east, drives west: one half turn first
    _follow(back, {0: [_cell(0, 4), _cell(0, 3)]}, coordinated=False)
    assert back.arrivals[0][0] == pytest.approx(math.pi / P.turn_rate + per_cell, abs=1e-9)


def test_short_cells_give_a_triangular_profile():
    slow = KinematicParams(a_max=0.1)  # v²/a = 0.484 m > one cell: never reaches top speed
    ex = _executor(OPEN5, [_cell(2, 0)], slow)
    _follow(ex, {0: [_cell(2, 0), _cell(2, 1)]}, coordinated=False)
    assert ex.arrivals[0][0] == pytest.approx(2 * math.sqrt(slow.cell_m / slow.a_max), abs=1e-9)


def test_the_kernel_sees_the_arrival_in_the_step_it_happens():
    ex = _executor(OPEN5, [_cell(2, 0)])
    fl = ex.ctx.fleet
    fl.path[0] = [_cell(2, 0), _cell(2, 1)]
    ex.planned([0], 0, False)
    ex.execute(0)
    assert fl.pos[0] == _cell(2, 0) and fl.occ[_cell(2, 1)] == 0  # driving: holds both cells
    ex.execute(1)  # arrives at 1.58 s; the cell it left is released at the end of this step
    assert fl.pos[0] == _cell(2, 1) and fl.pidx[0] == 1 and fl.occ[_cell(2, 0)] == -1


def test_a_robot_whose_plan_is_withdrawn_mid_cell_brakes_and_backs_into_its_cell():
    ex = _executor(OPEN5, [_cell(2, 0)])
    fl = ex.ctx.fleet
    fl.path[0] = [_cell(2, 0), _cell(2, 1)]
    ex.planned([0], 0, False)
    ex.execute(0)  # at t = 1 s it cruises at v, 0.5·v·(v/a) + v·(1 - v/a) m out
    fl.stand(0)
    for t in range(1, 5):
        ex.execute(t)
    v, a = P.v_max, P.a_max
    s = 0.5 * v * (v / a) + v * (1 - v / a)
    assert ex.free_at[0] == pytest.approx(1 + v / a + _drive_by_hand(s + v * v / (2 * a), P), abs=1e-9)
    assert fl.pos[0] == _cell(2, 0) and fl.occ[_cell(2, 1)] == -1
    assert ex.poses()[0] == pytest.approx((0.0, 2 * P.cell_m, 0.0))


def test_two_robots_crossing_keep_the_joint_plans_order():
    # Robot 0 goes first through the centre in the plan, but it starts facing the wrong way (a half turn), so
    # robot 1 would get there first; the dependency graph makes robot 1 wait until robot 0 is through.
    ex = _executor(OPEN5, [_cell(2, 0), _cell(0, 2)])
    ex.th[0], ex.th[1] = math.pi, math.pi / 2  # robot 1 already faces its way
    centre = _cell(2, 2)
    p0 = [_cell(2, c) for c in range(5)]
    p1 = [_cell(0, 2), _cell(1, 2), _cell(1, 2), centre, _cell(3, 2), _cell(4, 2)]
    _follow(ex, {0: p0, 1: p1}, coordinated=True)
    at = {(r, c): tau for tau, r, c in ex.arrivals}
    assert at[(0, _cell(2, 3))] < at[(1, centre)]  # robot 1 entered only after robot 0 had left it
    assert ex.ctx.count.adg_waits > 0
    assert ex.min_distance >= 2 * P.radius_m
    assert ex.ctx.fleet.pos == [_cell(2, 4), _cell(4, 2)]
    # Without the graph (uncoordinated plans) robot 1 goes first: the order above was the graph's doing.
    free = _executor(OPEN5, [_cell(2, 0), _cell(0, 2)])
    free.th[0], free.th[1] = math.pi, math.pi / 2
    _follow(free, {0: p0, 1: p1}, coordinated=False)
    at = {(r, c): tau for tau, r, c in free.arrivals}
    assert at[(1, centre)] < at[(0, centre)]
    assert free.min_distance >= 2 * P.radius_m


def test_bad_parameters_and_names_are_refused():
    with pytest.raises(InputError, match="two radii"):
        KinematicParams(cell_m=0.2).check()
    with pytest.raises(InputError, match="positive"):
        KinematicParams(v_max=0.0).check()
    with pytest.raises(InputError, match="kinematic"):
        Simulation(SimConfig(tasks=2, executor="kinematics"))


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 10_000), tasks=st.integers(1, 12), planner=st.sampled_from(["astar", "cbs"]))
def test_random_runs_finish_keep_their_distance_and_rerun_identically(seed, tasks, planner):
    cfg = SimConfig(tasks=tasks, seed=seed, planner=planner, executor="kinematic")
    sim = Simulation(cfg)
    res = sim.run()
    assert res.summary["tasks_done"] == tasks
    ex = sim.executor
    assert isinstance(ex, KinematicExecutor)
    assert ex.min_distance >= 2 * ex.params.radius_m
    again = Simulation(cfg)
    assert tasks_csv(again.run().records) == tasks_csv(res.records)
    assert again.executor.poses() == ex.poses()


def test_the_scenario_selects_the_model_and_keeps_it_through_its_dict():
    from faultkit import paper_with

    from mrsched.world.scenario import scenario_from_dict, scenario_to_dict

    sc = paper_with({"model": "kinematic"})
    assert isinstance(Simulation(SimConfig(scenario=sc, tasks=2)).executor, KinematicExecutor)
    assert scenario_from_dict(scenario_to_dict(sc), source="again").execution.model == "kinematic"
    assert Simulation(SimConfig(scenario=sc, tasks=2, executor="grid")).executor.name == "grid"  # config wins
    assert "model" not in scenario_to_dict(paper_with({"delay_prob": 0.1})).get("execution", {})
    with pytest.raises(InputError, match="execution.model"):
        Simulation(SimConfig(scenario=paper_with({"model": "hover"}), tasks=2))
    with pytest.raises(InputError, match="execution.model"):
        paper_with({"model": 3})


def test_delays_and_a_breakdown_under_the_kinematic_model():
    from faultkit import paper_with

    sc = paper_with({"model": "kinematic", "delay_prob": 0.1},
                    {"events": [{"t_s": 200, "kind": "robot", "target": "M3", "duration_s": 300}]})
    for planner in ("astar", "cbs"):
        sim = Simulation(SimConfig(scenario=sc, tasks=25, seed=4, planner=planner))
        res = sim.run()
        assert res.summary["tasks_done"] == 25 and res.summary["delayed_moves"] > 0
        assert sim.executor.min_distance >= 2 * P.radius_m


def _mrsched(cwd, *args):
    """``python -m mrsched ARGS`` in ``cwd``, its output captured."""
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "mrsched", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=300)


def test_cli_kinematic_run_replays_byte_identical(tmp_path):
    def mrsched(*args):
        return _mrsched(tmp_path, *args)

    first, again = tmp_path / "first", tmp_path / "again"
    p = mrsched("run", "--planner", "cbs", "--tasks", "15", "--seed", "2", "--set", 'execution.model="kinematic"',
                "--set", "execution.delay_prob=0.1", "--out", str(first))
    assert p.returncode == 0, p.stderr
    assert "kinematic" in (first / "run.json").read_text()
    p = mrsched("run", "--replay", str(first), "--out", str(again))
    assert p.returncode == 0, p.stderr
    assert (again / "tasks.csv").read_bytes() == (first / "tasks.csv").read_bytes()
    grid = mrsched("run", "--planner", "cbs", "--tasks", "15", "--seed", "2", "--set", "execution.delay_prob=0.1",
                   "--out", str(tmp_path / "grid"))
    assert grid.returncode == 0, grid.stderr
    assert (tmp_path / "grid" / "tasks.csv").read_bytes() != (first / "tasks.csv").read_bytes()
    bad = mrsched("run", "--tasks", "2", "--set", 'execution.model="hover"', "--out", str(tmp_path / "bad"))
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and "model" in bad.stderr
    assert not (tmp_path / "bad").exists()


# --- the [kinematics] table and its factor switches ------------------------------------------------------------
def _paper_dict(**tables):
    from mrsched.world.builtin import load_scenario
    from mrsched.world.scenario import scenario_to_dict

    d = scenario_to_dict(load_scenario("paper", {}))
    d.update(tables)
    return d


def test_the_kinematics_table_sets_the_robot_and_round_trips():
    from mrsched.world.scenario import scenario_from_dict, scenario_to_dict

    sc = scenario_from_dict(_paper_dict(kinematics={"v_max": 0.3, "a_max": math.inf, "turn_rate": 0}), "w.toml")
    kp = sc.execution.kinematics
    assert (kp.v_max, kp.a_max, kp.turn_rate, kp.radius_m) == (0.3, math.inf, math.inf, P.radius_m)
    out = scenario_to_dict(sc)
    assert out["kinematics"] == {"v_max": 0.3, "a_max": 0.0, "turn_rate": 0.0}  # off as 0: JSON can carry it
    assert scenario_from_dict(out, "again").execution.kinematics == kp
    assert "kinematics" not in scenario_to_dict(scenario_from_dict(_paper_dict(), "plain"))
    assert sc.execution.perfect  # a robot's parameters are no imperfection
    ex = Simulation(SimConfig(scenario=scenario_from_dict(
        _paper_dict(kinematics={"v_max": 0.3}, execution={"model": "kinematic"}), "k"), tasks=2)).executor
    assert isinstance(ex, KinematicExecutor) and ex.params.v_max == 0.3


@pytest.mark.parametrize(("table", "field", "value"), [
    ({"v_max": 0}, "kinematics.v_max", "0"), ({"v_max": math.inf}, "kinematics.v_max", "inf"),
    ({"radius_m": -0.1}, "kinematics.radius_m", "-0.1"), ({"a_max": -1}, "kinematics.a_max", "-1"),
    ({"turn_rate": "fast"}, "kinematics.turn_rate", "'fast'"), ({"cell_m": 0.2}, "kinematics.cell_m", "0.2"),
    ({"speed": 1}, "kinematics.speed", "speed"), ({"v_max": True}, "kinematics.v_max", "True")])
def test_bad_kinematics_are_one_line_naming_file_field_and_value(table, field, value):
    from mrsched.world.scenario import scenario_from_dict

    with pytest.raises(InputError) as e:
        scenario_from_dict(_paper_dict(kinematics=table), "w.toml")
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(f"w.toml: {field}") and value in msg


def test_switching_acceleration_and_turning_off_leaves_distance_over_speed():
    flat = KinematicParams(a_max=math.inf, turn_rate=math.inf)
    ex = _executor(OPEN5, [_cell(0, 0)], flat)
    _follow(ex, {0: [_cell(0, 0), _cell(0, 1), _cell(0, 2), _cell(1, 2), _cell(2, 2)]}, coordinated=False)
    per_cell = flat.cell_m / flat.v_max
    assert [tau for tau, _, _ in ex.arrivals] == pytest.approx([k * per_cell for k in range(1, 5)], abs=1e-9)
    assert ex.poses()[0] == pytest.approx((2 * flat.cell_m, 2 * flat.cell_m, math.pi / 2))
    turns_only = KinematicParams(a_max=math.inf)  # the corner's quarter turn is all that is left on top
    ex = _executor(OPEN5, [_cell(0, 0)], turns_only)
    _follow(ex, {0: [_cell(0, 0), _cell(0, 1), _cell(1, 1)]}, coordinated=False)
    assert ex.arrivals[-1][0] == pytest.approx(2 * per_cell + (math.pi / 2) / turns_only.turn_rate, abs=1e-9)
    from mrsched.world.scenario import scenario_from_dict

    sc = scenario_from_dict(_paper_dict(kinematics={"a_max": 0, "turn_rate": 0}), "flat")
    sim = Simulation(SimConfig(scenario=sc, tasks=6, seed=1, planner="cbs", executor="kinematic"))
    assert sim.executor.params == flat  # a whole run with both factors off still keeps its distance
    assert sim.run().summary["tasks_done"] == 6 and sim.executor.min_distance >= 2 * flat.radius_m


def test_cli_executor_flag_is_the_model_override_and_inf_is_recorded_as_off(tmp_path):
    import json

    def mrsched(*args):
        return _mrsched(tmp_path, *args)

    first, again = tmp_path / "first", tmp_path / "again"
    p = mrsched("run", "--tasks", "8", "--seed", "1", "--executor", "kinematic", "--set", "kinematics.a_max=inf",
                "--set", "kinematics.v_max=0.3", "--out", str(first))
    assert p.returncode == 0, p.stderr
    rec = json.loads((first / "run.json").read_text())  # strict JSON: no Infinity
    assert rec["overrides"] == {"kinematics.a_max": 0.0, "kinematics.v_max": 0.3, "execution.model": "kinematic"}
    p = mrsched("run", "--replay", str(first), "--out", str(again))
    assert p.returncode == 0, p.stderr
    assert (again / "tasks.csv").read_bytes() == (first / "tasks.csv").read_bytes()
    bad = mrsched("run", "--tasks", "2", "--executor", "hover", "--out", str(tmp_path / "bad"))
    assert bad.returncode == 2 and bad.stderr.strip() == ("mrsched: error: --executor: unknown executor 'hover'; "
                                                          "known: grid, kinematic")
    assert not (tmp_path / "bad").exists()


# --- blocking planning ------------------------------------------------------------------------------------------
def test_a_held_robot_stands_for_the_planners_seconds_then_drives():
    ex = _executor(OPEN5, [_cell(2, 0)])
    fl = ex.ctx.fleet
    fl.path[0], fl.pidx[0] = [_cell(2, 0), _cell(2, 1), _cell(2, 2)], 0
    ex.planned([0], 0, False)
    ex.hold_planned([0], 0, 2.5)  # 2.5 s of planning: not a whole number of steps
    start = ex.poses()[0]
    for t in range(2):
        ex.execute(t)
        assert ex.poses()[0] == start and fl.pidx[0] == 0 and fl.occ[_cell(2, 1)] == -1
    for t in range(2, 10):
        ex.execute(t)
    per_cell = _drive_by_hand(P.cell_m, P)
    assert [tau for tau, _, _ in ex.arrivals] == pytest.approx([2.5 + per_cell, 2.5 + 2 * per_cell], abs=1e-9)


@pytest.mark.parametrize("planner", ["astar", "cbs"])
def test_blocking_planning_holds_replanned_robots_still_and_costs_time(planner):
    from faultkit import paper_with

    from mrsched.sim.kinematic import REST, WAIT
    from mrsched.sim.observe import Observer

    class Watch(Observer):
        def __init__(self) -> None:
            self.rows: list[tuple[int, list, list, list]] = []

        def after_step(self, sim, more):
            ex = sim.executor
            self.rows.append((sim.t, ex.poses(), list(ex.hold_until), list(ex.mode)))

    out = {}
    for lat in (0.0, 60.0):
        sc = paper_with({"model": "kinematic", "planning_latency_s_per_kexp": lat})
        sim = Simulation(SimConfig(scenario=sc, tasks=12, seed=5, planner=planner))
        watch = sim.add_observer(Watch())
        res = sim.run()
        assert res.summary["tasks_done"] == 12 and sim.executor.min_distance >= 2 * P.radius_m
        out[lat] = (res.summary["completion_s"], tasks_csv(res.records), watch.rows)
    assert out[60.0][0] > out[0.0][0]  # robots that stand while the planner computes finish later
    held = 0
    rows = out[60.0][2]
    for (_, poses0, _, mode0), (t1, poses1, hold1, _) in zip(rows, rows[1:], strict=False):
        for r, until in enumerate(hold1):
            if until >= t1 and mode0[r] in (REST, WAIT):  # held for all of the step that just ended
                held += 1
                assert poses1[r] == poses0[r]
    assert held > 0
    again = Simulation(SimConfig(scenario=paper_with({"model": "kinematic", "planning_latency_s_per_kexp": 60.0}),
                                 tasks=12, seed=5, planner=planner))
    assert tasks_csv(again.run().records) == out[60.0][1]  # modelled time, never the wall clock


# --- physical queues ----------------------------------------------------------------------------------------------
#: Aisle cells in front of each drop point's bay (x = 22, one column west of the lane along the bays): with
#: hold = "queue" the robots queue where the traffic to and along the bays passes.
AISLE_QUEUES = {f"drops[{j}].queue": [[22, r] for r in rows]
                for j, rows in enumerate((range(3, 9), range(11, 17), range(19, 25)))}


@pytest.mark.parametrize("planner", ["astar", "cbs"])
def test_a_robot_queued_in_the_aisle_blocks_its_cell_and_traffic_goes_round(planner):
    from mrsched.sim.observe import Observer
    from mrsched.world.builtin import load_scenario

    sc = load_scenario("paper", {"stations.hold": "queue", **AISLE_QUEUES, "execution.model": "kinematic",
                                 "task.arrival_rate_per_s": 0.06})
    queue_cells = {c for d in sc.drops for c in d.queue}

    class Watch(Observer):
        queued_steps = passers = 0

        def after_step(self, sim, more):
            fl, st, ex = sim.fleet, sim.stations, sim.executor
            half = ex.params.cell_m / 2 - 1e-9
            for r in range(fl.n):
                c = st.queue_of[r]
                if c < 0 or fl.pos[r] != c:
                    continue
                self.queued_steps += 1  # r stands in its queue cell: it holds it, nobody's centre is inside it
                assert fl.occ[c] == r
                cx, cy = ex.centre[c]
                for o, (x, y, _) in enumerate(ex.poses()):
                    assert o == r or abs(x - cx) >= half or abs(y - cy) >= half, (sim.t, r, o)
            self.passers += sum(1 for r in range(fl.n) if fl.pos[r] in queue_cells and st.queue_of[r] != fl.pos[r])

    sim = Simulation(SimConfig(scenario=sc, tasks=40, seed=1, planner=planner))
    watch = sim.add_observer(Watch())
    res = sim.run()
    assert res.summary["tasks_done"] == 40 and sim.stations.queued > 0 and watch.queued_steps > 0
    assert watch.passers > 0  # the queue cells are aisle cells other robots drive through when they are free
    assert sim.executor.min_distance >= 2 * sim.executor.params.radius_m


def test_queued_robots_move_up_the_line_when_the_one_ahead_leaves_for_the_bay():
    """Under the kinematic model a drop point's queue is a line: its robots hold the first queue cells in the
    order they came (the first listed cell is the head), and when one leaves for the bay those behind it
    drive up a cell. The grid model keeps its queue cells as they were given out."""
    from mrsched.sim.observe import Observer
    from mrsched.world.builtin import load_scenario

    overrides = {"stations.hold": "queue", **AISLE_QUEUES, "task.arrival_rate_per_s": 0.06}

    class Watch(Observer):
        moved_up = 0

        def __init__(self) -> None:
            self.at: dict[int, int] = {}  # queued robot -> the line position of the cell it stood in

        def after_step(self, sim, more):
            fl, st = sim.fleet, sim.stations
            for j, line in enumerate(st.line):
                cells = st.queue_cells[j]
                assert [st.queue_of[r] for r in line] == cells[:len(line)]  # a line without gaps, head first
                assert len(line) <= len(cells) and len(set(line)) == len(line)
                for i, r in enumerate(line):
                    if fl.pos[r] == cells[i]:
                        self.moved_up += self.at.get(r, i) == i + 1  # it stood a cell further back before
                        self.at[r] = i
            self.at = {r: i for r, i in self.at.items() if st.queue_of[r] >= 0}

    sc = load_scenario("paper", {**overrides, "execution.model": "kinematic"})
    sim = Simulation(SimConfig(scenario=sc, tasks=40, seed=1, planner="astar"))
    watch = sim.add_observer(Watch())
    assert sim.run().summary["tasks_done"] == 40
    assert sim.stations.moved_up > 0 and watch.moved_up > 0  # robots were sent up, and drove up
    grid = Simulation(SimConfig(scenario=load_scenario("paper", overrides), tasks=40, seed=1, planner="astar"))
    assert grid.run().summary["tasks_done"] == 40 and grid.stations.moved_up == 0 and not any(grid.stations.line)


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 10_000), tasks=st.integers(1, 10), planner=st.sampled_from(["astar", "cbs", "ecbs"]),
       v_max=st.sampled_from([0.22, 0.4]), a_max=st.sampled_from([0.5, 2.0, 0]),
       turn_rate=st.sampled_from([2.84, 1.0, 0]), latency=st.sampled_from([0.0, 5.0]),
       delay=st.sampled_from([0.0, 0.05]), queues=st.booleans())
def test_random_kinematic_scenarios_finish_keep_apart_repeat_and_replay_identically(
        seed, tasks, planner, v_max, a_max, turn_rate, latency, delay, queues):
    """Random robots (factors on and off), planning latency, delays and aisle queues on the paper map, with
    astar, cbs and ecbs: every task done, centres never closer than two radii, the trace (poses included)
    identical when rerun, and the run replayed from its run.json gives the same tasks.csv."""
    import tempfile
    from pathlib import Path

    from mrsched.sim.record import run_record, write_run_record
    from mrsched.sim.replay import replay
    from mrsched.sim.trace import run_traced
    from mrsched.world.builtin import load_scenario

    overrides = {"execution.model": "kinematic", "kinematics.v_max": v_max, "kinematics.a_max": a_max,
                 "kinematics.turn_rate": turn_rate, "execution.planning_latency_s_per_kexp": latency,
                 "execution.delay_prob": delay}
    if queues:
        overrides.update({"stations.hold": "queue", **AISLE_QUEUES, "task.arrival_rate_per_s": 0.05})
    cfg = SimConfig(scenario=load_scenario("paper", overrides), tasks=tasks, seed=seed, planner=planner)
    sim = Simulation(cfg)
    res, trace = run_traced(sim)
    assert res.summary["tasks_done"] == tasks
    assert sim.executor.min_distance >= 2 * sim.executor.params.radius_m
    again, trace2 = run_traced(Simulation(cfg))
    assert tasks_csv(again.records) == tasks_csv(res.records) and trace2.equals(trace)
    with tempfile.TemporaryDirectory() as d:
        write_run_record(Path(d), run_record(scenario="paper", overrides=overrides, planner=planner, scheduler="fcfs",
                                             planner_options={}, scheduler_options={}, tasks=tasks, seed=seed))
        assert tasks_csv(replay(Path(d)).records) == tasks_csv(res.records)


def test_a_robot_asked_to_replan_while_it_drives_replans_once_it_has_arrived():
    """The planning phase plans from ``fleet.pos``, the cell a driving robot left; asked before it arrives, the
    new plan would take it back. The executor holds the request (re-plan or re-route) until the arrival."""
    slow = KinematicParams(a_max=math.inf, turn_rate=math.inf)  # 1.136 s a cell: the sidestep outlasts its step
    ex = _executor(OPEN5, [_cell(0, 0), _cell(4, 4)], slow)
    fl = ex.ctx.fleet
    fl.path[0], fl.pidx[0] = [_cell(0, 0), _cell(0, 1)], 0  # a sidestep, as the deadlock recovery gives one
    ex.planned({0: fl.path[0]}, 0, coordinated=False)
    fl.changed.add(0)
    fl.stuck.add(0)
    ex.execute(0)
    assert ex.mode[0] == 1 and fl.pos[0] == _cell(0, 0)  # still driving at the step's end …
    assert 0 not in fl.changed and 0 not in fl.stuck  # … so the planning phase of t = 1 leaves it alone
    ex.execute(1)
    assert fl.pos[0] == _cell(0, 1) and 0 in fl.changed and 0 in fl.stuck  # arrived: it plans from its new cell


def test_two_robots_facing_each_other_in_a_bay_sidestep_and_every_task_finishes():
    """The stand-off found by the planner-gap runs (docs/results/paper-tables/README.md): astar + FCFS, seed 29,
    acceleration and turn cost off; robots 0 and 3 faced each other in drop point M1's bay from t = 1142, each
    sidestep undone by the next step's re-plan, and 4 tasks never finished."""
    from mrsched.world.builtin import load_scenario

    sc = load_scenario("paper", {"execution.model": "kinematic", "kinematics.a_max": 0, "kinematics.turn_rate": 0})
    sim = Simulation(SimConfig(scenario=sc, tasks=200, seed=29, planner="astar", max_time_s=20_000))
    res = sim.run()
    assert res.summary["tasks_done"] == 200 and sim.count.deadlock_replans > 0
    assert sim.executor.min_distance >= 2 * sim.executor.params.radius_m
