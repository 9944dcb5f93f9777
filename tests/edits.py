"""Editing a skill file's text in a test, and the problems the language reports for the result."""

from __future__ import annotations

from pathlib import Path

from tactile_dsl.errors import SkillFileError
from tactile_dsl.language.compiler import check_document
from tactile_dsl.language.source import parse_source_text

from .conftest import ROOT, TURNING

UNSCREW = TURNING  # the unscrew skill with offset (relative) turns
CUT = ROOT / "skills" / "cut.yaml"
LEVER = ROOT / "skills" / "lever.yaml"


def problems(text: str, *overrides: str) -> list[str]:
    """The formatted errors of ``text`` read as ``t.yaml`` (parse errors or check errors)."""
    try:
        doc = parse_source_text(text, "t.yaml")
    except SkillFileError as exc:
        return [p.format() for p in exc.problems]
    return [p.format() for p in check_document(doc, overrides).errors]


def edit(path: Path, old: str, new: str) -> str:
    """The text of ``path`` with the first ``old`` replaced by ``new`` (``old`` must occur)."""
    text = path.read_text(encoding="utf-8")
    assert old in text, old
    return text.replace(old, new, 1)
