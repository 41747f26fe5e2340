"""Fixtures shared by every test package.

Real data lives in ``../shared/datasets`` beside the checkout; tests that need it use the
``shared_datasets`` fixture and are skipped only when that folder is absent (a user's clone).
"""

from __future__ import annotations

from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
SHARED_DATASETS = REPO_ROOT.parent / "shared" / "datasets"
# Models built from the shared photos are expensive (pycolmap SfM); they are cached here,
# keyed by their inputs, so a second run of the suite reuses them.
TEST_CACHE = REPO_ROOT / ".cache" / "tests"


@pytest.fixture(scope="session")
def shared_datasets() -> Path:
    if not SHARED_DATASETS.is_dir():
        pytest.skip("../shared/datasets is absent")
    return SHARED_DATASETS


@pytest.fixture(scope="session")
def test_cache() -> Path:
    TEST_CACHE.mkdir(parents=True, exist_ok=True)
    return TEST_CACHE
