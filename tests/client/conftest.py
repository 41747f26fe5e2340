"""Fixtures of the generated client's tests: the upload archive of tests/api (lund_door with
its cached COLMAP model, and four Sacré-Cœur photos)."""

from tests.api.conftest import dataset_archive

__all__ = ["dataset_archive"]
