"""Shared fixtures: where the real sample data lives (../shared/data, or $PCSS_SHARED_DATA)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def shared_data_dir() -> Path:
    return Path(os.environ.get("PCSS_SHARED_DATA", REPO.parent / "shared" / "data")).resolve()


# The library's own default for the samples is inside the working directory; where the team's
# folder is beside the checkout, the tests (and the workflows they start) read it from there.
if (shared_data_dir() / "README.md").is_file():
    os.environ.setdefault("PCSS_SHARED_DATA", str(shared_data_dir()))


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The folder of real labelled samples; tests that need it skip with the reason when absent."""
    root = shared_data_dir()
    if not (root / "README.md").is_file():
        pytest.skip(f"real sample data not found at {root} (set PCSS_SHARED_DATA to its folder)")
    return root
