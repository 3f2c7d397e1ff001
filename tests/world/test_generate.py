"""The scenario generator: valid files on several maps, same seed → same file, refusals in one line."""

from __future__ import annotations

import tomllib
from collections import deque

import pytest

from mrsched.cli import main
from mrsched.errors import InputError
from mrsched.world.generate import GenerateRequest, generate_scenario
from mrsched.world.grid import UNREACHABLE
from mrsched.world.scenario import load_scenario_file, scenario_from_dict


def _through_connected(sc) -> bool:
    """Free cells that are no station and no parking cell, on the warehouse floor, form one 4-connected region."""
    g = sc.grid
    used = {c for pk in sc.pickups for c in pk.cells} | {c for d in sc.drops for c in d.bay}
    used |= {c for grp in sc.groups for c in grp.parking}
    floor = g.dist(sc.pickups[0].cells[0])
    cells = {c for c in range(g.size) if g.free[c] and c not in used and floor[c] != UNREACHABLE}
    start = min(cells)
    seen, dq = {start}, deque([start])
    while dq:
        u = dq.popleft()
        for v in g.neighbors[u]:
            if v in cells and v not in seen:
                seen.add(v)
                dq.append(v)
    return seen == cells


@pytest.mark.parametrize("name,robots,k,m", [
    ("warehouse-10-20-10-2-1", 200, 5, 3), ("random-32-32-20", 40, 4, 2), ("room-32-32-4", 30, 3, 3),
    ("maze-32-32-2", 20, 2, 2), ("empty-16-16", 24, 3, 2),
])
def test_generated_scenarios_are_valid(movingai, tmp_path, name, robots, k, m):
    out = tmp_path / f"{name}.toml"
    assert main(["scenario", "generate", "--map", str(movingai / f"{name}.map"), "--robots", str(robots),
                 "--pickups", str(k), "--drops", str(m), "--seed", "3", "--out", str(out)]) == 0
    assert main(["scenario", "check", str(out)]) == 0
    sc = load_scenario_file(out)
    assert sc.n_robots == robots and len(sc.pickups) == k and len(sc.drops) == m
    assert _through_connected(sc)
    # the busiest drop point is loaded to the requested utilisation (0.8 by default)
    pd = [sum(sc.p[i] * sc.drop_table[i][j] for i in range(k)) for j in range(m)]
    assert max(pd) * sc.arrival_rate_per_s * sc.service_time_s == pytest.approx(0.8, rel=1e-4)
    # stations are spread: no two stations' first cells are within 3 steps of each other
    firsts = [pk.cells[0] for pk in sc.pickups] + [d.bay[0] for d in sc.drops]
    assert all(sc.grid.distance(a, b) > 3 for a in firsts for b in firsts if a != b)


def test_same_seed_same_file_and_different_seed_differs(movingai, tmp_path):
    req = GenerateRequest(map_file=movingai / "warehouse-20-40-10-2-1.map", robots=300, pickups=10, drops=10, seed=5)
    a = generate_scenario(req)
    assert a == generate_scenario(req)
    req.seed = 6
    assert generate_scenario(req) != a


def test_file_is_compact_and_given_demand_is_used(movingai, tmp_path):
    req = GenerateRequest(map_file=movingai / "warehouse-10-20-10-2-1.map", robots=200, pickups=2, drops=2,
                          demand="0.25,0.75", drop_table="0.5,0.5;0.1,0.9", utilisation=0.5)
    text = generate_scenario(req)
    assert "{from = [" in text  # runs and rectangles instead of one pair per cell
    sc = scenario_from_dict(tomllib.loads(text))
    assert sc.p == (0.25, 0.75) and sc.drop_table == ((0.5, 0.5), (0.1, 0.9))
    assert [g.size for g in sc.groups] == [51, 149]  # 1 each, then 198 by p (a tie goes to P1)
    # busiest drop point D2: P(D2) = 0.25*0.5 + 0.75*0.9 = 0.8
    assert sc.arrival_rate_per_s == pytest.approx(0.5 / (0.8 * 55), rel=1e-5)


def test_load_by_fleet_scales_the_rate_with_the_robots_and_closed_is_written(movingai):
    """--load-by fleet: rate = utilisation × robots / mean nominal cycle, so twice the robots on the same
    stations (nearly) twice the rate; by the busiest drop point the rate ignores the fleet."""
    def rate(robots: int, load_by: str, arrival: str = "poisson") -> tuple[float, str]:
        req = GenerateRequest(map_file=movingai / "warehouse-10-20-10-2-1.map", robots=robots, pickups=2, drops=2,
                              demand="0.25,0.75", drop_table="0.5,0.5;0.1,0.9", load_by=load_by, arrival=arrival)
        sc = scenario_from_dict(tomllib.loads(generate_scenario(req)))
        return sc.arrival_rate_per_s, sc.arrival

    assert rate(50, "drop")[0] == rate(100, "drop")[0]
    r50, r100 = rate(50, "fleet")[0], rate(100, "fleet")[0]
    assert 1.6 < r100 / r50 < 2.4
    assert rate(50, "fleet", "closed")[1] == "closed" and rate(50, "fleet")[1] == "poisson"


@pytest.mark.parametrize("args,where", [
    (["--map", "empty-8-8.map", "--robots", "60", "--pickups", "2", "--drops", "2"], "--robots"),
    (["--map", "empty-16-16.map", "--robots", "2", "--pickups", "3", "--drops", "1"], "--robots"),
    (["--map", "empty-16-16.map", "--robots", "10", "--pickups", "2", "--drops", "1", "--demand", "0.5,0.6"],
     "--demand"),
    (["--map", "empty-16-16.map", "--robots", "10", "--pickups", "2", "--drops", "1", "--bay", "0"], "--bay"),
    (["--map", "empty-16-16.map", "--robots", "10", "--pickups", "2", "--drops", "1", "--hold", "queue"],
     "--queue-cells"),
    (["--map", "empty-16-16.map", "--robots", "10", "--pickups", "2", "--drops", "1", "--hold", "aisle"], "--hold"),
    (["--map", "empty-16-16.map", "--robots", "10", "--pickups", "2", "--drops", "1", "--load-by", "robot"],
     "--load-by"),
    (["--map", "empty-16-16.map", "--robots", "10", "--pickups", "2", "--drops", "1", "--arrival", "open"],
     "--arrival"),
])
def test_impossible_requests_are_refused_in_one_line(movingai, tmp_path, capsys, args, where):
    out = tmp_path / "x.toml"
    args = [a if not a.endswith(".map") else str(movingai / a) for a in args]
    assert main(["scenario", "generate", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and where in err and "Traceback" not in err
    assert not out.exists()  # nothing half-written


def test_rectangles_in_scenario_files_are_checked(movingai, tmp_path):
    text = generate_scenario(GenerateRequest(map_file=movingai / "empty-16-16.map", robots=6, pickups=2, drops=1))
    data = tomllib.loads(text)
    data["groups"][0]["parking"] = [{"from": [3, 3], "to": [1, 1]}]
    with pytest.raises(InputError, match="left of or above"):
        scenario_from_dict(data)
    data["groups"][0]["parking"] = [{"from": [3, 3]}]
    with pytest.raises(InputError, match="a rectangle is"):
        scenario_from_dict(data)
