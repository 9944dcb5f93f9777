"""The tuned copy: the file byte for byte but for the tuned values and the comment on top."""

from __future__ import annotations

from pathlib import Path

import pytest

from tactile_dsl.errors import TskillError
from tactile_dsl.language.compiler import load_skill
from tactile_dsl.tune.tuned_file import tuned_text, write_tuned

from ..conftest import ROOT


def test_values_are_written_where_the_file_writes_them(tmp_path: Path) -> None:
    src = ROOT / "skills" / "lever.yaml"
    out = write_tuned(
        src.read_text(), str(src), tmp_path / "lever.tuned.yaml", {"lift_force": 7.25}, ["x" * 30]
    )
    old, new = src.read_text().splitlines(), out.read_text().splitlines()
    assert new[0] == old[0] and new[0].startswith("# yaml-language-server")
    head = [line for line in new[1:] if line not in old]
    assert all(len(line) <= 100 and line.startswith("#") for line in head[:-1])
    changed = [line for line in head if not line.startswith("#")]
    assert changed == [
        "  lift_force: 7.25                  # force the hook lifts the lid with [N]"
    ]
    # the trailing comment stays in its column
    before = next(line for line in old if line.startswith("  lift_force:"))
    assert changed[0].index("#") == before.index("#")
    assert load_skill(out).params["lift_force"] == 7.25
    assert len(new) - len(old) == len(head) - 1


def test_a_value_under_value_is_replaced() -> None:
    text = (ROOT / "skills" / "unscrew.yaml").read_text()
    new = tuned_text(text, "u.yaml", {"press_force": 7.5}, ["x"])
    assert "    value: 7.5\n" in new and "    value: 5.0\n" not in new


def test_a_byte_order_mark_stays_first() -> None:
    text = "\ufeff" + (ROOT / "skills" / "lever.yaml").read_text()
    new = tuned_text(text, "l.yaml", {"lift_force": 3.0}, ["tuned"])
    assert new.startswith("\ufeff# yaml-language-server") and new.count("\ufeff") == 1
    assert new.splitlines()[1] == "# tuned"


def test_a_vector_is_not_tuned() -> None:
    text = (ROOT / "skills" / "unscrew.yaml").read_text()
    with pytest.raises(TskillError, match="not written as one number"):
        tuned_text(text, "u.yaml", {"bit_turned": 1.0}, [])
