"""Problems and their one-line form; the did-you-mean hint."""

from __future__ import annotations

from tactile_dsl.errors import Problem, SkillFileError, did_you_mean


def test_problem_formats_as_path_line_col_location_message() -> None:
    p = Problem("s.yaml", 14, 9, ("primitives", 1, "force"), "bad")
    assert p.format() == "s.yaml:14:9: primitives.1.force: bad"
    assert Problem("s.yaml", 0, 0, (), "no such file").format() == "s.yaml: no such file"
    w = Problem("s.yaml", 3, 1, ("params", "x"), "never used", "warning")
    assert w.format() == "s.yaml:3:1: params.x: warning: never used"


def test_skill_file_error_keeps_every_problem() -> None:
    a, b = Problem("f", 1, 1, ("a",), "one"), Problem("f", 2, 1, ("b",), "two", "warning")
    err = SkillFileError([a, b])
    assert err.problems == (a, b) and err.errors == (a,)
    assert str(err) == "f:1:1: a: one\nf:2:1: b: warning: two"


def test_did_you_mean() -> None:
    assert did_you_mean("stifness", ["stiffness", "damping"]) == (
        "did you mean 'stiffness'? (valid: damping, stiffness)"
    )
    assert did_you_mean("zzz", ["a", "b"]) == "(valid: a, b)"
    assert did_you_mean("x", []) == "(none are defined)"
    many = [f"name{i}" for i in range(30)]
    assert did_you_mean("name_3", many).startswith("did you mean 'name3'")
    assert "valid" not in did_you_mean("name_3", many)
    assert did_you_mean("zzz", many) == "(`tskill schema` lists the valid names)"
