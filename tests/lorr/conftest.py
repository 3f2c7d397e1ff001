"""Fixtures of the LoRR tests."""

from __future__ import annotations

from pathlib import Path

import pytest
from lorr_problems import SMALL


@pytest.fixture
def small() -> Path:
    return SMALL
