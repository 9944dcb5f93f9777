"""Output files written whole or not at all: an earlier file is kept as it was when the new one
cannot be written, no temporary file is left, and the new file has open()'s permissions."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from tactile_dsl.errors import TskillError
from tactile_dsl.writing import check_directory, write_whole

from .faults import NO_SPACE, fill_disk


def test_a_file_is_replaced_whole(tmp_path: Path) -> None:
    path = tmp_path / "summary.json"
    path.write_text("earlier")
    write_whole(path, "{}\n", "summary")
    assert path.read_text() == "{}\n"
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]


def test_a_full_disk_keeps_the_earlier_file_and_leaves_nothing_torn(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "skill.yaml"
    path.write_text("earlier")
    fill_disk(monkeypatch, 0, whole_files_room=3)
    with pytest.raises(TskillError, match=f"{path}: cannot write the skill file: {NO_SPACE}"):
        write_whole(path, "x" * 100_000, "skill file")
    assert path.read_text() == "earlier"
    assert [p.name for p in tmp_path.iterdir()] == ["skill.yaml"]


def test_a_directory_in_the_way_and_a_path_through_a_file(tmp_path: Path) -> None:
    (tmp_path / "summary.json").mkdir()
    with pytest.raises(TskillError, match=r"json: cannot write the summary: Is a directory"):
        write_whole(tmp_path / "summary.json", "{}", "summary")
    (tmp_path / "file").write_text("")
    with pytest.raises(TskillError, match="cannot write into this directory: Not a directory"):
        check_directory(tmp_path / "file" / "sub")
    with pytest.raises(TskillError, match="file: is not a directory"):
        check_directory(tmp_path / "file")
