"""Writes the lund_door upload of docker/smoke.sh: ``lund_door/`` (the 12 photos) and ``model/``
(the COLMAP binary model and ``database.db`` pycolmap builds from them, cached under
``.cache/tests`` like the test suite's, tests/sfm_cache.py), zipped as the API accepts it
(README "Upload a dataset"; tests/api/conftest.py ``dataset_archive`` without the second place).

    python docker/smoke_archive.py OUT.zip        # needs pycolmap (the slimloc image has it)
"""

from __future__ import annotations

import sys
import zipfile
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO_ROOT))

from tests.sfm_cache import colmap_model, dataset_images  # noqa: E402

# Where tests/conftest.py finds them (not imported: it needs pytest, which the image lacks).
SHARED_DATASETS = REPO_ROOT.parent / "shared" / "datasets"
TEST_CACHE = REPO_ROOT / ".cache" / "tests"


def write_archive(out: Path, shared_datasets: Path = SHARED_DATASETS) -> None:
    TEST_CACHE.mkdir(parents=True, exist_ok=True)
    model = colmap_model(shared_datasets, TEST_CACHE, "lund_door")
    images = shared_datasets / "lund_door" / "images"
    with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as archive:
        for name in dataset_images(shared_datasets, "lund_door"):
            archive.write(images / name, f"lund_door/{name}")
        for path in sorted(model.iterdir()):
            if path.suffix in (".bin", ".db"):
                archive.write(path, f"model/{path.name}", zipfile.ZIP_DEFLATED)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python docker/smoke_archive.py OUT.zip")
    write_archive(Path(sys.argv[1]))
