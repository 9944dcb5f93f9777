"""The command line through typer's CliRunner: exit codes and what is printed."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from tactile_dsl.cli import language as language_commands
from tactile_dsl.cli.app import EXIT_INTERNAL, app
from typer.testing import CliRunner

import tactile_dsl
from tactile_dsl.language.schema import json_schema_text

from ..conftest import SKILLS

runner = CliRunner()


def test_version() -> None:
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert result.output == f"tskill {tactile_dsl.__version__}\n"


def test_help_lists_the_commands() -> None:
    result = runner.invoke(app, ["-h"])
    assert result.exit_code == 0
    for command in ("validate", "show", "schema"):
        assert command in result.output


def test_validate_shipped_skills_exits_0(in_repo: Path) -> None:
    result = runner.invoke(app, ["validate", *[str(p.relative_to(in_repo)) for p in SKILLS]])
    assert result.exit_code == 0, result.output
    assert result.output.splitlines()[-1] == f"{len(SKILLS)} files valid"


def test_validate_with_one_bad_file_exits_1_and_names_it(in_repo: Path) -> None:
    result = runner.invoke(
        app, ["validate", "skills/unscrew.yaml", "tests/corpus/unknown_kind.yaml"]
    )
    assert result.exit_code == 1
    lines = result.output.splitlines()
    assert lines[0] == "skills/unscrew.yaml: valid"
    assert lines[1].startswith("tests/corpus/unknown_kind.yaml:58:11: primitives.1.kind: ")
    assert lines[-1] == "1 of 2 files invalid"


def test_validate_applies_overrides(in_repo: Path) -> None:
    result = runner.invoke(
        app, ["validate", "-q", "skills/unscrew.yaml", "--set", "params.press_force=30"]
    )
    assert result.exit_code == 1
    assert "the desired force 30 N must be below limits.max_contact_force (15 N)" in result.output


def test_strict_counts_warnings(tmp_path: Path, unscrew_text: str) -> None:
    f = tmp_path / "w.yaml"
    f.write_text(unscrew_text.replace("params:", "params:\n  unused_one: 1.0", 1))
    relaxed = runner.invoke(app, ["validate", str(f)])
    assert (
        relaxed.exit_code == 0 and "warning: parameter 'unused_one' is never used" in relaxed.output
    )
    strict = runner.invoke(app, ["validate", "--strict", str(f)])
    assert strict.exit_code == 1


def test_validate_without_files_is_a_usage_error() -> None:
    result = runner.invoke(app, ["validate"])
    assert result.exit_code == 2
    assert "Missing argument" in result.output


def test_show_tree(in_repo: Path) -> None:
    result = runner.invoke(app, ["show", "skills/unscrew.yaml", "--set", "params.press_force=6"])
    assert result.exit_code == 0, result.output
    out = result.output
    for text in (
        "unscrew 1.0.0",
        "engage: P1 establish_contact",
        "turn: P2 apply_force",
        "release: P3 break_contact",
        "press_force = 6",
        "(set on the command line)",
        "contact lost",
        "-> engage",
        "screw_turns ≥ 3 turns",
    ):
        assert text in out, text


def test_show_json_is_the_compiled_policy(in_repo: Path) -> None:
    result = runner.invoke(app, ["show", "skills/unscrew.yaml", "--format", "json"])
    assert result.exit_code == 0
    data = json.loads(result.stdout)
    assert [p["id"] for p in data["primitives"]] == ["engage", "turn", "release"]
    assert [p["symbol"] for p in data["primitives"]] == ["P1", "P2", "P3"]
    turn = data["primitives"][1]
    assert turn["force"]["wrench"] == [0, 0, -5.0, 0, 0, 0]
    # no `success` in the turn: the stroke that senses the rise turns on to its end
    assert {t["when"] for t in turn["transitions"]} == {"completed", "contact_lost", "timeout"}
    lost = next(t for t in turn["transitions"] if t["when"] == "contact_lost")
    assert lost["target"] == {"kind": "primitive", "index": 0, "id": "engage"}
    assert data["repeat"] == {"first": 0, "last": 2, "max_count": 12, "after_success": 2}


def test_show_mermaid_is_the_blending_state_machine(in_repo: Path) -> None:
    result = runner.invoke(app, ["show", "skills/unscrew.yaml", "-f", "mermaid"])
    assert result.exit_code == 0
    lines = result.output.splitlines()
    assert lines[0] == "stateDiagram-v2"
    assert '    state "engage (P1 establish_contact)" as p0' in lines
    assert "    [*] --> p0" in lines
    assert (
        "    p1 --> p0: contact lost (below 1 N for 20 ms) / μ=0, g = last pose in contact" in lines
    )
    assert "    p2 --> repeat_decision: arrived within 8 mm, 0.05 rad" in lines
    assert "    repeat_decision --> p0: not yet, fewer than 12 blocks" in lines


def test_mermaid_state_ids_do_not_clash_with_keywords(tmp_path: Path, unscrew_text: str) -> None:
    f = tmp_path / "note.yaml"
    f.write_text(unscrew_text.replace("release", "note").replace("engage", "failed"))
    result = runner.invoke(app, ["show", str(f), "-f", "mermaid"])
    assert result.exit_code == 0, result.output
    assert '    state "note (P3 break_contact)" as p2' in result.output
    assert "    note -->" not in result.output and "    failed --> p" not in result.output


def test_show_invalid_file_prints_problems(in_repo: Path) -> None:
    result = runner.invoke(app, ["show", "tests/corpus/undefined_param.yaml"])
    assert result.exit_code == 1
    assert result.output.startswith("tests/corpus/undefined_param.yaml:62:44: ")


def test_show_unknown_format_is_a_usage_error(in_repo: Path) -> None:
    result = runner.invoke(app, ["show", "skills/unscrew.yaml", "--format", "dot"])
    assert result.exit_code == 2


def test_schema_to_stdout_and_file(tmp_path: Path) -> None:
    result = runner.invoke(app, ["schema"])
    assert result.exit_code == 0 and result.output == json_schema_text()
    out = tmp_path / "s.json"
    result = runner.invoke(app, ["schema", "-o", str(out)])
    assert result.exit_code == 0
    assert out.read_text() == json_schema_text()


def test_schema_to_unwritable_place_is_a_clear_error(tmp_path: Path) -> None:
    result = runner.invoke(app, ["schema", "-o", str(tmp_path / "no" / "such" / "dir.json")])
    assert result.exit_code == 1
    assert "cannot write" in result.output and "Traceback" not in result.output


def test_internal_error_is_reported_distinctly(
    monkeypatch: pytest.MonkeyPatch, in_repo: Path
) -> None:
    def broken(*_: object, **__: object) -> None:
        raise RuntimeError("boom")

    monkeypatch.setattr(language_commands, "check_skill", broken)
    result = runner.invoke(app, ["validate", "skills/unscrew.yaml"])
    assert result.exit_code == EXIT_INTERNAL
    assert "internal error (a bug in tskill, not in your skill file)" in result.output
    assert "Traceback" in result.output and "RuntimeError: boom" in result.output
