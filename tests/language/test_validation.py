"""Pydantic's errors as a skill author reads them: locations without union tags, hints."""

from __future__ import annotations

from ..edits import UNSCREW, edit, problems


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
