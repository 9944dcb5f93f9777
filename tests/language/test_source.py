"""The positional YAML loader: positions of every node, duplicates, merges, reading failures."""

from __future__ import annotations

import pytest

from tactile_dsl.errors import SkillFileError
from tactile_dsl.language.compiler import check_document
from tactile_dsl.language.source import parse_source_bytes, parse_source_text

from ..edits import UNSCREW, edit, problems

TEXT = """\
skill: demo
tool:
  name: t
  tip: [0, 0, 0.1]
primitives:
  - id: a
    motion: {goal: {position: [1, 2, 3]}, duration: 2}
"""


def test_records_line_and_column_of_values_and_keys() -> None:
    doc = parse_source_text(TEXT, "x.yaml")
    assert doc.position(("skill",)) == (1, 8)
    assert doc.position(("tool", "tip")) == (4, 8)
    assert doc.position(("tool", "tip"), key=True) == (4, 3)
    assert doc.position(("tool", "tip", 2)) == (4, 15)
    assert doc.position(("primitives", 0, "motion", "duration")) == (7, 53)


def test_location_of_a_missing_field_falls_back_to_its_parent() -> None:
    doc = parse_source_text(TEXT, "x.yaml")
    assert doc.data_path(("tool", "mass")) == ("tool", "mass")
    assert doc.position(("tool", "mass")) == (3, 3)


def test_union_tags_in_pydantic_locations_are_skipped() -> None:
    doc = parse_source_text(TEXT, "x.yaml")
    loc = ("primitives", 0, "establish_contact", "motion", "duration")
    assert doc.data_path(loc) == ("primitives", 0, "motion", "duration")


def test_duplicate_keys_are_errors_with_both_lines() -> None:
    with pytest.raises(SkillFileError) as info:
        parse_source_text("a: 1\nb: 2\na: 3\n", "d.yaml")
    (p,) = info.value.problems
    assert (p.line, p.column, p.loc) == (3, 1, ("a",))
    assert "first defined at line 1" in p.message


def test_merge_keys_are_supported_and_explicit_keys_win() -> None:
    doc = parse_source_text("base: &b {x: 1, y: 2}\nother:\n  <<: *b\n  y: 5\n")
    assert doc.data["other"] == {"y": 5, "x": 1}


def test_alias_bomb_is_refused() -> None:
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]" for i in range(1, 7)]
    with pytest.raises(SkillFileError, match="more than"):
        parse_source_text("\n".join(lines) + "\n")


@pytest.mark.parametrize(
    ("raw", "message", "line", "col"),
    [
        (b"a: 1\n\x00\x01", "binary file", 2, 1),
        (b"a: 1\nb: caf\xe9\n", "not valid UTF-8 (byte 0xe9)", 2, 7),
        (b"", "file is empty", 1, 1),
        (b"# only a comment\n", "file is empty", 1, 1),
        (b"a:\n\tb: 1\n", "tab character", 2, 1),
        (b"a: [1, 2\n", "YAML syntax error", 2, 1),
        (b"a: 1\n---\nb: 2\n", "YAML syntax error", 2, 1),
    ],
)
def test_reading_failures_are_positioned(raw: bytes, message: str, line: int, col: int) -> None:
    with pytest.raises(SkillFileError) as info:
        parse_source_bytes(raw, "f.yaml")
    (p,) = info.value.problems
    assert message in p.message
    assert (p.line, p.column) == (line, col)


def test_byte_order_mark_is_accepted() -> None:
    doc = parse_source_bytes("\ufeffa: 1\n".encode(), "bom.yaml")
    assert doc.data == {"a": 1}


def test_key_named_off_is_a_string_not_a_boolean() -> None:
    text = edit(UNSCREW, "  contact_depth:\n", "  off: -0.003\n  contact_depth:\n").replace(
        "position: [0.0, 0.0, $contact_depth]", "position: [0.0, 0.0, $off]"
    )
    result = check_document(parse_source_text(text, "t.yaml"))
    assert result.ok
    assert [w.loc for w in result.warnings] == [("params", "contact_depth")]


def test_recursive_alias_and_deep_nesting_are_clear_errors() -> None:
    assert problems("a: &x [*x]\n") == [
        "t.yaml:1:4: a.0: recursive alias: this node contains itself"
    ]
    deep = "x: " + "[" * 600 + "]" * 600 + "\n"
    (msg,) = problems(deep)
    assert msg.startswith("t.yaml:1:68: x.0.0.") and msg.endswith(
        ": nested more than 64 levels deep"
    )
    deeper = "x: " + "[" * 5000 + "]" * 5000 + "\n"  # past what the YAML parser itself nests
    (msg,) = problems(deeper)
    assert "nested too deeply" in msg


def test_a_chain_of_merges_is_cut_at_the_nesting_limit_without_a_recursion_error() -> None:
    lines = ["a0: &a0 {x: 1}"] + [f"a{i}: &a{i} {{<<: *a{i - 1}, y{i}: 1}}" for i in range(1, 990)]
    found = problems("\n".join(lines) + "\n")
    assert found and all("merges (<<) chained more than 64 deep" in p for p in found)
    assert found[0] == "t.yaml:1:5: a65: merges (<<) chained more than 64 deep"


def test_more_primitives_than_the_cap_are_refused_before_they_are_built() -> None:
    from tactile_dsl.language.source import MAX_PRIMITIVES

    prims = "".join(
        f"  - {{id: p{i}, kind: break_contact, motion: {{offset: {{}}, duration: 1}}}}\n"
        for i in range(MAX_PRIMITIVES + 1)
    )
    (msg,) = problems("skill: s\nprimitives:\n" + prims)
    assert msg == (
        f"t.yaml:3:3: primitives: {MAX_PRIMITIVES + 1} primitives; a skill has at most "
        f"{MAX_PRIMITIVES} (a skill is a few blocks of P1-P3; repeat a block with 'repeat' "
        "instead of writing it out)"
    )


def test_merge_positions_point_at_the_explicit_key() -> None:
    text = "a: &d {ratio: 1.0}\nb:\n  ratio: -1\n  <<: *d\n"
    doc = parse_source_text(text, "m.yaml")
    assert doc.data["b"] == {"ratio": -1}
    assert doc.position(("b", "ratio")) == (3, 10)
    with pytest.raises(SkillFileError, match="a merge"):
        parse_source_text("a:\n  <<: 5\n")
