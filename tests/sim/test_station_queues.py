"""Station congestion: shared loading cells and drop-point queue cells; queues form and every task completes."""

from __future__ import annotations

import tomllib

import pytest

from mrsched.errors import InputError
from mrsched.sim.config import SimConfig
from mrsched.sim.engine import Simulation
from mrsched.world.generate import GenerateRequest, generate_scenario
from mrsched.world.scenario import scenario_from_dict


def _queue_scenario(movingai, hold: str = "queue"):
    text = generate_scenario(GenerateRequest(
        map_file=movingai / "warehouse-10-20-10-2-1.map", robots=60, pickups=4, drops=3, loading_cells=3, bay=2,
        utilisation=0.95, seed=2, hold=hold, queue_cells=4 if hold == "queue" else 0))
    return text, scenario_from_dict(tomllib.loads(text))


@pytest.mark.parametrize("planner", ["pibt", "wecbs:window=8:h=4"])
def test_queues_form_and_every_task_completes(movingai, planner):
    _text, sc = _queue_scenario(movingai)
    assert sc.hold == "queue" and all(d.queue for d in sc.drops)
    assert all(len(pk.cells) < g.size for pk, g in zip(sc.pickups, sc.groups, strict=True))
    sim = Simulation(SimConfig(scenario=sc, planner=planner, tasks=120, seed=0))
    res = sim.run()
    assert res.summary["tasks_done"] == 120 and res.summary["collisions"] == 0
    st = sim.stations
    assert st is not None and st.waits_for_cell > 0 and st.queued > 0  # both queues formed
    # every shared loading cell and queue cell is free again at the end, none handed out twice
    for gi, pk in enumerate(sc.pickups):
        assert sorted(st.free_cells[gi]) == sorted(pk.cells)
    for j, d in enumerate(sc.drops):
        assert sorted(st.queue_free[j]) == sorted(d.queue)
    # bay cells are still granted first come, first served per drop point
    for j in range(len(sc.drops)):
        recs = sorted((r for r in res.records if r.drop == j), key=lambda r: (r.loaded_s, r.id))
        grants = [r.bay_granted_s for r in recs]
        assert grants == sorted(grants)


def test_without_congestion_options_no_station_helper_is_built(movingai):
    text = generate_scenario(GenerateRequest(map_file=movingai / "warehouse-10-20-10-2-1.map", robots=20,
                                             pickups=3, drops=2))
    sim = Simulation(SimConfig(scenario=scenario_from_dict(tomllib.loads(text)), planner="pibt", tasks=5))
    assert sim.stations is None
    sim_paper = Simulation(SimConfig(tasks=5))
    assert sim_paper.stations is None


def test_bad_station_options_are_refused(movingai):
    text, _sc = _queue_scenario(movingai)
    data = tomllib.loads(text)
    data["stations"]["hold"] = "somewhere"
    with pytest.raises(InputError, match="stations.hold"):
        scenario_from_dict(data)
    data = tomllib.loads(text)
    for d in data["drops"]:
        d.pop("queue")
    with pytest.raises(InputError, match="no drop point has queue cells"):
        scenario_from_dict(data)
    data = tomllib.loads(text)
    data["stations"]["wait"] = 1
    with pytest.raises(InputError, match="wait"):
        scenario_from_dict(data)
