"""Shared fixtures: short scenarios keep the Python suite fast."""

import pytest

import cdrl
from cdrl import scenarios


@pytest.fixture
def short_train() -> cdrl.Scenario:
    """The train scenario with 50-slot episodes."""
    return scenarios.load("train", time={"episode_slots": 50})
