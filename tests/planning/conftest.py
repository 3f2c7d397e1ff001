"""Fixtures: MovingAI instances from the shared data beside the repo (through the ``movingai`` fixture)."""

import pytest

from mrsched.world.movingai import read_map, read_scen


@pytest.fixture
def mapf_instance(movingai):
    """``load(map_name, scen_number, agents) -> (grid, entries)``."""

    def load(name: str, scen: int, agents: int):
        grid = read_map(movingai / f"{name}.map")
        return grid, read_scen(movingai / f"{name}-random-{scen}.scen", grid, agents)

    return load
