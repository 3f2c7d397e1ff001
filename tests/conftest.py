"""Shared fixtures: the public MovingAI maps the tests use and the paper's figures, shipped in tests/data.

The maps and scenario files are copies of the public MovingAI MAPF benchmarks (https://movingai.com/benchmarks/mapf.html);
the suite needs nothing outside the repository.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import settings

# Property tests draw their examples from a fixed seed: a run is reproducible, and CI never turns red on a draw
# nobody else can repeat. (Run with --hypothesis-profile=explore to look further.)
settings.register_profile("repeatable", derandomize=True)
settings.register_profile("explore", derandomize=False, max_examples=200)
settings.load_profile("repeatable")

pytest_plugins = ["server_fixtures"]  # the live-server fixtures of tests/rosbridge, study and live


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addini("xdist_workers", "pytest-xdist workers when -n is not given (0: one process)", default="2")
    parser.addini("xdist_dist", "pytest-xdist distribution mode when --dist is not given", default="loadfile")


@pytest.hookimpl(tryfirst=True)
def pytest_cmdline_main(config: pytest.Config) -> None:
    """Run on ``xdist_workers`` processes (pyproject.toml) when pytest-xdist is there and -n was not given.

    The defaults are set here rather than as ``-n`` in addopts, so the same ``python -m pytest`` also runs where
    pytest-xdist is missing or disabled (``-p no:xdist``), in one process. ``-n 0`` runs in one process too.
    Called before xdist's own hook (a conftest registers after the plugin), which turns -n into workers.
    """
    if not config.pluginmanager.hasplugin("xdist") or hasattr(config, "workerinput") or config.option.usepdb:
        return  # no xdist, one of its workers, or --pdb (which needs one process)
    if config.option.numprocesses is None:
        workers = str(config.getini("xdist_workers")).strip()
        config.option.numprocesses = int(workers) if workers.isdigit() else workers  # or "auto", "logical"
    if config.option.numprocesses and config.option.dist == "no":
        config.option.dist = config.getini("xdist_dist")


REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "tests" / "data"
MOVINGAI = DATA / "movingai"
PAPER_FACTS = DATA / "paper_facts.json"


@pytest.fixture
def movingai() -> Path:
    if not MOVINGAI.is_dir():
        pytest.fail(f"MovingAI test maps not found at {MOVINGAI} (they ship with the repository)")
    return MOVINGAI


@pytest.fixture
def paper_facts() -> dict:
    """The paper's figures as recorded in tests/data (to check mrsched.bench.paper_facts against)."""
    import json

    if not PAPER_FACTS.is_file():
        pytest.fail(f"paper facts not found at {PAPER_FACTS} (they ship with the repository)")
    return json.loads(PAPER_FACTS.read_text())
