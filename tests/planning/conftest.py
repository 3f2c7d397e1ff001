"""Fixtures: MovingAI instances from the shared data beside the repo (see tests/conftest.py)."""

from pathlib import Path

import pytest

from mrsched.world.movingai import read_map, read_scen

DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "movingai"


@pytest.fixture
def mapf_instance():
    """``load(map_name, scen_number, agents) -> (grid, entries)``."""

    def load(name: str, scen: int, agents: int):
        m = DATA / f"{name}.map"
        if not m.exists():
            pytest.fail(f"MovingAI data not found at {DATA}")
        grid = read_map(m)
        return grid, read_scen(DATA / f"{name}-random-{scen}.scen", grid, agents)

    return load
