"""Mistakes found by an independent review of the language; each must be caught, positioned
and explained, never accepted and never a traceback."""

from __future__ import annotations

from pathlib import Path

import pytest

from tactile_dsl.errors import SkillFileError
from tactile_dsl.language.compiler import check_document
from tactile_dsl.language.describe import policy_to_dict
from tactile_dsl.language.source import parse_source_text

SKILLS_DIR = Path(__file__).resolve().parent.parent / "skills"
UNSCREW = Path(__file__).resolve().parent / "fixtures" / "turning.yaml"  # offset turns
CUT = SKILLS_DIR / "cut.yaml"
LEVER = SKILLS_DIR / "lever.yaml"


def problems(text: str, *overrides: str) -> list[str]:
    try:
        doc = parse_source_text(text, "t.yaml")
    except SkillFileError as exc:
        return [p.format() for p in exc.problems]
    return [p.format() for p in check_document(doc, overrides).errors]


def edit(path: Path, old: str, new: str) -> str:
    text = path.read_text(encoding="utf-8")
    assert old in text, old
    return text.replace(old, new, 1)


CASES = [
    # non-finite numbers, literal and through θ or --set
    (UNSCREW, "value: 5.0\n    unit: N", "value: .nan\n    unit: N", "must be a finite number"),
    (UNSCREW, "value: 2.6", "value: .inf", "must be a finite number"),
    # strict types: booleans and quoted numbers are not numbers
    (UNSCREW, "mass: 0.35", "mass: true", "tool.mass: Input should be a valid number, got True"),
    (
        UNSCREW,
        "max_count: 12",
        'max_count: "12"',
        "repeat.max_count: Input should be a valid integer",
    ),
    # negative virtual stiffness and a negative success threshold, literal or by reference
    (
        CUT,
        "press_stiffness: [0.0, 0.0, 1000.0]",
        "press_stiffness: [0.0, 0.0, -1000.0]",
        "force.stiffness: every element must be 0 or more",
    ),
    (
        CUT,
        "      stiffness: $press_stiffness",
        "      stiffness: [0, 0, -1000]",
        "force.stiffness: element 2: must be 0 or more",
    ),
    (
        UNSCREW,
        "at_least: $turns_to_remove",
        "at_least: -1",
        "success.at_least: must be greater than 0",
    ),
    # a desired force below the contact-loss threshold loses contact by design
    (
        UNSCREW,
        "value: 5.0\n    unit: N",
        "value: 0.5\n    unit: N",
        "the desired force 0.5 N is not above the force below which contact_lost counts "
        "contact as lost (1 N)",
    ),
    # a primitive that can only fail
    (
        UNSCREW,
        "      - {when: force_above, threshold: 2.0}\n"
        "      - {when: timeout, after: 8.0, then: fail}",
        "      - {when: timeout, after: 8.0, then: fail}",
        "'engage' has no transition that leads on",
    ),
    # motion longer than the skill's timeout, without a repeat block
    (LEVER, "      duration: 2.0\n", "      duration: 500.0\n", "the skill would always time out"),
]


@pytest.mark.parametrize(("path", "old", "new", "expected"), CASES, ids=[c[3][:40] for c in CASES])
def test_caught(path: Path, old: str, new: str, expected: str) -> None:
    found = problems(edit(path, old, new))
    assert any(expected in p for p in found), found
    assert all(p.startswith("t.yaml:") for p in found), found


def test_nan_through_set_is_refused() -> None:
    found = problems(UNSCREW.read_text(), "params.press_force=.nan")
    assert found == [
        "--set params.press_force=.nan: params.press_force: value '.nan' is not a "
        "number or a list of numbers such as [0, 0, 0.01]"
    ]


def test_parameter_named_off_is_not_a_boolean() -> None:
    text = edit(UNSCREW, "  contact_depth:\n", "  off: -0.003\n  contact_depth:\n").replace(
        "position: [0.0, 0.0, $contact_depth]", "position: [0.0, 0.0, $off]"
    )
    result = check_document(parse_source_text(text, "t.yaml"))
    assert result.ok
    assert [w.loc for w in result.warnings] == [("params", "contact_depth")]


def test_jump_out_of_the_contact_state_is_refused() -> None:
    # insert P1, pry P2, open P2, withdraw P3 (jumps to again), touch P1, again P2, away P3
    tail = (
        "    transitions: [{when: arrived, then: again}]\n"
        "  - id: touch\n    kind: establish_contact\n    motion: {offset: {}, duration: 1.0}\n"
        "  - id: again\n    kind: apply_force\n    motion: {offset: {}, duration: 1.0}\n"
        "    force: {wrench: [0, 0, 6, 0, 0, 0]}\n"
        "  - id: away\n    kind: break_contact\n"
        "    motion: {offset: {translation: [0, 0, 0.01]}, duration: 1.0}\n"
    )
    old = "      offset: {translation: [0.03, 0.0, 0.03], frame: task}\n      duration: 2.0\n"
    found = problems(edit(LEVER, old, old + tail))
    assert len(found) == 1, found
    assert "after 'withdraw' the tool is out of contact, but 'again' starts in contact" in found[0]


def test_hysteresis_uses_referenced_thresholds() -> None:
    text = edit(
        UNSCREW, "{when: force_above, threshold: 2.0}", "{when: force_above, threshold: $thr}"
    )
    text = text.replace("params:                           # θ", "params:\n  thr: 0.5\n  # θ", 1)
    found = problems(text)
    assert any("not below the 0.5 N at which 'engage' counts it as made" in p for p in found), found


def test_rotation_over_pi_keeps_its_winding() -> None:
    text = (
        UNSCREW.read_text()
        .replace("value: 2.6", "value: 3.5")
        .replace("      duration: 5.0\n", "      duration: 7.0\n")
        .replace("      duration: 4.0\n", "      duration: 7.0\n")
    )
    result = check_document(parse_source_text(text, "t.yaml"))
    assert result.policy is not None, [p.format() for p in result.problems]
    r = result.policy.primitive("turn").motion.rotation
    assert r is not None and abs(r[2] - 3.5) < 1e-12  # not wrapped to 3.5 - 2π


def test_recursive_alias_and_deep_nesting_are_clear_errors() -> None:
    assert problems("a: &x [*x]\n") == [
        "t.yaml:1:4: a.0: recursive alias: this node contains itself"
    ]
    deep = "x: " + "[" * 600 + "]" * 600 + "\n"
    (msg,) = problems(deep)
    assert "nested too deeply" in msg


def test_merge_positions_point_at_the_explicit_key() -> None:
    text = "a: &d {ratio: 1.0}\nb:\n  ratio: -1\n  <<: *d\n"
    doc = parse_source_text(text, "m.yaml")
    assert doc.data["b"] == {"ratio": -1}
    assert doc.position(("b", "ratio")) == (3, 10)
    with pytest.raises(SkillFileError, match="a merge"):
        parse_source_text("a:\n  <<: 5\n")


def test_union_tags_stay_out_of_locations() -> None:
    found = problems(
        edit(
            UNSCREW, "orientation: [0.0, 0.825336, -0.564642, 0.0]", "orientation: [0.0, 1.0, 0.0]"
        )
    )
    assert (
        len(found) == 1 and ": primitives.0.motion.goal.orientation: expected 4 numbers" in found[0]
    )
    found = problems(edit(UNSCREW, "value: 2.6", "value: [1, x]"))
    assert len(found) == 1, found
    assert ": params.stroke_angle.value: element 1: " in found[0]


def test_unknown_top_level_field_has_a_hint() -> None:
    (msg,) = problems(UNSCREW.read_text() + "common: 1\n")
    assert msg.endswith(
        "unknown field 'common'; (valid: description, gains, limits, params, "
        "primitives, repeat, robot, simulation, skill, success, task_frame, tool, "
        "version)"
    )


def test_skill_level_problem_is_reported_once() -> None:
    found = problems(edit(UNSCREW, "delta_frc: 0.005", "delta_frc: $contact_depth"))
    assert len(found) == 1 and "gains.delta_frc" in found[0]


def test_json_has_no_infinities_and_targets_are_objects() -> None:
    result = check_document(parse_source_text(UNSCREW.read_text(), "t.yaml"))
    assert result.policy is not None
    data = policy_to_dict(result.policy)
    import json

    json.dumps(data, allow_nan=False)
    targets = [t["target"] for p in data["primitives"] for t in p["transitions"]]
    assert {"kind": "repeat", "index": None, "id": None} in targets
