"""The corpus of wrong skill files: each exits 1 and prints exactly its golden problem lines.

Golden files sit beside each case as NAME.expected. After a deliberate change of a message,
regenerate them with ``TSKILL_UPDATE_GOLDEN=1 python -m pytest tests/test_corpus.py`` and
review the diff.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from tactile_dsl.cli.app import app
from typer.testing import CliRunner

from tactile_dsl.language.source import MAX_SKILL_FILE_BYTES

from .conftest import CORPUS

CASES = sorted(CORPUS.glob("*.yaml"))
runner = CliRunner()


def test_corpus_covers_the_listed_mistakes() -> None:
    names = {p.stem for p in CASES}
    assert {
        "yaml_syntax",
        "tab_indent",
        "duplicate_key",
        "wrong_types",
        "unknown_field",
        "unknown_kind",
        "undefined_param",
        "wrong_order",
        "empty",
        "binary",
        "not_utf8",
    } <= names


@pytest.mark.parametrize("case", CASES, ids=[p.stem for p in CASES])
def test_wrong_file_prints_its_golden_problems(case: Path, in_repo: Path) -> None:
    rel = case.relative_to(in_repo)
    result = runner.invoke(app, ["validate", "--quiet", str(rel)])
    assert result.exit_code == 1, result.output
    assert "Traceback" not in result.output
    golden = case.with_suffix(".expected")
    if os.environ.get("TSKILL_UPDATE_GOLDEN"):
        golden.write_text(result.output, encoding="utf-8")
    expected = golden.read_text(encoding="utf-8")
    assert result.output == expected
    # every problem line has the position form path:line:col:
    for line in result.output.splitlines():
        assert line.startswith(f"{rel}:"), line
        where = line[len(str(rel)) + 1 :].split(":")
        assert where[0].isdigit() and where[1].isdigit(), line


def test_missing_file(in_repo: Path) -> None:
    result = runner.invoke(app, ["validate", "--quiet", "skills/no_such_skill.yaml"])
    assert result.exit_code == 1
    assert result.output == "skills/no_such_skill.yaml: no such file\n"


def test_file_of_several_megabytes(tmp_path: Path) -> None:
    big = tmp_path / "big.yaml"
    line = "# " + "x" * 98 + "\n"
    big.write_text("skill: big\n" + line * (5 * 1024 * 1024 // len(line)), encoding="utf-8")
    result = runner.invoke(app, ["validate", "--quiet", str(big)])
    assert result.exit_code == 1
    assert result.output == (
        f"{big}: file is {big.stat().st_size / 1e6:.1f} MB; skill files are limited to "
        f"{MAX_SKILL_FILE_BYTES // 1024} KiB (is this really a skill file?)\n"
    )


def test_directory_instead_of_file(tmp_path: Path) -> None:
    result = runner.invoke(app, ["validate", "--quiet", str(tmp_path)])
    assert result.exit_code == 1
    assert result.output == f"{tmp_path}: is a directory, not a skill file\n"
