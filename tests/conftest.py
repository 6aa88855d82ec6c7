"""Shared fixtures: paths to the third-party data in tests/data and hypothesis profiles."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

DATA = Path(__file__).parent / 'data'

settings.register_profile(
    'ci',
    derandomize=True,
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile('dev', max_examples=30, deadline=None)
settings.load_profile('ci' if os.environ.get('CI') else 'dev')


def data_path(*parts: str) -> Path:
    """Return a path inside tests/data."""
    return DATA.joinpath(*parts)


@pytest.fixture
def data_dir() -> Path:
    return DATA
