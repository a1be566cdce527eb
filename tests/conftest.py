"""Shared pytest fixtures.

Third-party data lives outside the repository, in ``../shared/data`` beside the clone (or where
``SIEVEMCL_SHARED_DATA`` points); tests that need it skip with the reason when it is missing.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import pytest

SHARED_DATA = Path(
    os.environ.get("SIEVEMCL_SHARED_DATA", Path(__file__).resolve().parents[2] / "shared" / "data")
)


@pytest.fixture
def shared_data() -> Path:
    """The shared data folder; skips the test when it is missing."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"shared test data not found at {SHARED_DATA} (set SIEVEMCL_SHARED_DATA)")
    return SHARED_DATA


@pytest.fixture
def shared_file(shared_data: Path) -> Callable[[str], Path]:
    """``get(rel)``: the file ``rel`` of the shared data folder; skips the test when it is
    missing."""

    def get(rel: str) -> Path:
        p = shared_data / rel
        if not p.is_file():
            pytest.skip(f"shared data file {rel} not found in {shared_data}")
        return p

    return get
