"""Shared fixtures: the public MovingAI data and the paper's figures in ../shared (present locally and in CI)."""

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
SHARED = REPO.parent / "shared"
MOVINGAI = SHARED / "data" / "movingai"
PAPER_FACTS = SHARED / "paper" / "paper_facts.json"


@pytest.fixture
def movingai() -> Path:
    if not MOVINGAI.is_dir():
        pytest.fail(f"MovingAI data not found at {MOVINGAI} (CI copies ../shared beside the repo)")
    return MOVINGAI


@pytest.fixture
def paper_facts() -> dict:
    """The paper's figures as recorded beside the repository (to check mrsched.bench.paper_facts against)."""
    import json

    if not PAPER_FACTS.is_file():
        pytest.fail(f"paper facts not found at {PAPER_FACTS} (CI copies ../shared beside the repo)")
    return json.loads(PAPER_FACTS.read_text())
