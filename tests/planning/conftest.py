"""Fixtures: the shared MovingAI instances (skipped when /work/shared is absent)."""

from pathlib import Path

import pytest

from mrsched.world.movingai import read_map, read_scen

DATA = Path("/work/shared/data/movingai")


@pytest.fixture
def movingai():
    def load(name: str, scen: int, agents: int):
        m = DATA / f"{name}.map"
        if not m.exists():
            pytest.skip(f"{m} not available")
        grid = read_map(m)
        return grid, read_scen(DATA / f"{name}-random-{scen}.scen", grid, agents)

    return load
