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
