"""Fixtures: every planning test runs on both engines (native and pure Python); MovingAI instances from tests/data.

The native engine must be built (``pip install -e .`` builds it); with ``MRSCHED_PURE_PYTHON=1`` only the
pure-Python engine is tested. A module that compares the two engines itself sets ``COMPARES_ENGINES = True``
and runs once.
"""

import os

import pytest

from mrsched.planning import engine
from mrsched.world.movingai import read_map, read_scen


@pytest.fixture(params=engine.ENGINES, autouse=True)
def planning_engine(request, monkeypatch):
    """Plan on ``request.param`` in this process and in the ``mrsched`` subprocesses the test starts."""
    name = request.param
    pure_only = os.environ.get(engine.ENV) == "1"
    if getattr(request.module, "COMPARES_ENGINES", False):
        if name == "native":
            pytest.skip("this module compares both engines itself")
        name = None
    elif name == "native" and pure_only:
        pytest.skip(f"{engine.ENV}=1: the pure-Python engine only")
    elif name == "native" and not engine.available():
        pytest.fail(f"the native planning engine is not built (pip install -e .); set {engine.ENV}=1 to test "
                    "the pure-Python engine only")
    if name is not None:
        engine.use(name)
        if name == "python":
            monkeypatch.setenv(engine.ENV, "1")
        else:
            monkeypatch.delenv(engine.ENV, raising=False)
    yield name
    engine.reset()


@pytest.fixture
def mapf_instance(movingai):
    """``load(map_name, scen_number, agents) -> (grid, entries)``."""

    def load(name: str, scen: int, agents: int):
        grid = read_map(movingai / f"{name}.map")
        return grid, read_scen(movingai / f"{name}-random-{scen}.scen", grid, agents)

    return load
