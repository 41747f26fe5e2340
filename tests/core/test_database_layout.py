"""Place names of index folders: the folder's name, or its parent's for ``<place>/images``."""

from __future__ import annotations

from pathlib import Path

from app.core.database import _place_name


def test_place_is_named_after_the_folder_or_its_parent(tmp_path: Path) -> None:
    (tmp_path / "lund_door" / "images").mkdir(parents=True)
    (tmp_path / "sacre_coeur").mkdir()
    assert _place_name(tmp_path / "lund_door" / "images") == "lund_door"
    assert _place_name(tmp_path / "lund_door" / "images" / ".." / "images") == "lund_door"
    assert _place_name(tmp_path / "sacre_coeur") == "sacre_coeur"
