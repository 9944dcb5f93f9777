"""Every number of the language has the range a Panda skill can have (schema.bounds): values
beyond it, written in place or reached through θ, are positioned errors printed as written; what
would overflow or exceed the motion tables' budget is refused; legal but implausible values are
warnings naming the number that makes them so."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from tactile_dsl.cli.app import app
from typer.testing import CliRunner

from tactile_dsl.compiled import MOTION_TABLE_BUDGET_BYTES, MOTION_TABLE_BYTES_PER_S
from tactile_dsl.language.compiler import check_document
from tactile_dsl.language.schema import json_schema
from tactile_dsl.language.source import parse_source_text

from ..conftest import ROOT, SKILLS
from ..edits import CUT, LEVER, edit, problems

SHIPPED_UNSCREW = ROOT / "skills" / "unscrew.yaml"
runner = CliRunner()


def _numbers(node: Any, path: str = "") -> list[tuple[str, dict[str, Any]]]:
    out: list[tuple[str, dict[str, Any]]] = []
    if isinstance(node, dict):
        if node.get("type") == "number":
            out.append((path, node))
        for k, v in node.items():
            out.extend(_numbers(v, f"{path}/{k}"))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out.extend(_numbers(v, f"{path}/{i}"))
    return out


def test_every_number_of_the_schema_has_a_range() -> None:
    # θ entries are checked where they are used; scene settings by their scene
    unbounded_by_design = (
        "/$defs/Param/",
        "/properties/params/",
        "/$defs/Simulation/properties/settings/",
    )
    for path, node in _numbers(json_schema()):
        if path.startswith(unbounded_by_design):
            continue
        low = node.get("minimum", node.get("exclusiveMinimum"))
        high = node.get("maximum", node.get("exclusiveMaximum"))
        assert low is not None and high is not None, path
        assert math.isfinite(low) and math.isfinite(high) and low < high, path


def test_every_bounded_field_states_its_range_in_its_description() -> None:
    def walk(node: Any) -> list[dict[str, Any]]:
        out = []
        if isinstance(node, dict):
            if "description" in node and _numbers(node):
                out.append(node)
            for v in node.values():
                out.extend(walk(v))
        elif isinstance(node, list):
            for v in node:
                out.extend(walk(v))
        return out

    props = [p for p in walk(json_schema()["$defs"]) if "anyOf" in p or p.get("type")]
    stated = [p for p in props if "Range " in p["description"]]
    assert len(stated) >= 40  # every bounded field of the models


# the values a tester found passing validate and crashing run (or validate itself)
OUT_OF_RANGE = [
    ("timeout: 200.0", "timeout: 1.0e+7", "limits.timeout: must lie in (0, 3600] s", "10000000"),
    ("timeout: 200.0", "timeout: 1.0e+308", "limits.timeout: must lie in (0, 3600] s", "1e+308"),
    ("duration: 5.0", "duration: 30000", "motion.duration: must lie in [0.05, 600] s", "30000"),
    ("duration: 5.0", "duration: 1.0e+308", "motion.duration: must lie in [0.05, 600] s", "1e+308"),
    ("tip: [0.0, 0.0, 0.16]", "tip: [0.0, 0.0, 3.4e+38]", "tool.tip: element 2", "3.4e+38"),
    ("mass: 0.35", "mass: 45.0000001", "tool.mass: must lie in [0, 3] kg", "45.0000001"),
    ("ratio: 1.0", "ratio: 100", "damping.ratio: must lie in (0, 10]", "got 100"),
    ("ki: 5.0", "ki: 1.0e+300", "force_pid.ki: must lie in [0, 1000] 1/s", "1e+300"),
    ("max_count: 12", "max_count: 1000000", "repeat.max_count", "1000"),
    (
        "rotation: 40",
        "rotation: 1.0e+9",
        "stiffness.rotation: must lie in (0, 2500] Nm/rad",
        "got 1000000000",
    ),
    ("threshold: 2.0", "threshold: 1000", "threshold: must lie in (0, 100] N", "1000"),
]


@pytest.mark.parametrize(("old", "new", "message", "shown"), OUT_OF_RANGE)
def test_a_number_beyond_its_range_is_a_positioned_error_showing_it_as_written(
    old: str, new: str, message: str, shown: str
) -> None:
    found = problems(edit(SHIPPED_UNSCREW, old, new))
    assert any(message in p and shown in p for p in found), found
    assert all(p.startswith("t.yaml:") and ":0:" not in p for p in found), found


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("params.hover_height=1e308", "must lie in [-2, 2] m"),
        ("params.press_force=1e308", "must lie in [-100, 100] N or Nm"),
        ("params.rise_to_remove=1e308", "success.at_least: must lie in (0, 2] m"),
    ],
)
def test_a_value_reached_through_theta_is_held_to_the_same_range(
    override: str, message: str
) -> None:
    found = problems(SHIPPED_UNSCREW.read_text(encoding="utf-8"), override)
    assert any(message in p and "1e+308" in p for p in found), found


def test_a_duration_of_1e308_through_theta_is_an_error_not_an_overflow() -> None:
    text = edit(SHIPPED_UNSCREW, "duration: 5.0", "duration: $turn_time")
    text = text.replace("params:  ", "params:\n  turn_time: 1.0e+308\n  ", 1)
    found = problems(text)
    assert any(
        "motion.duration: must lie in [0.05, 600] s" in p and p.endswith("got $turn_time = 1e+308")
        for p in found
    )


def test_validate_prints_the_value_as_written_and_exits_1(tmp_path: Any) -> None:
    f = tmp_path / "s.yaml"
    f.write_text(edit(SHIPPED_UNSCREW, "duration: 5.0", "duration: 1.0e+308"), encoding="utf-8")
    r = runner.invoke(app, ["validate", str(f)])
    assert r.exit_code == 1, r.output
    assert "Traceback" not in r.output and "got 1e+308" in r.output
    r = runner.invoke(app, ["validate", str(SHIPPED_UNSCREW), "--set", "params.press_force=1e308"])
    assert r.exit_code == 1 and "Traceback" not in r.output, r.output


def test_a_scene_setting_is_refused_with_its_value_as_written() -> None:
    text = edit(SHIPPED_UNSCREW, "inclination_deg: 0.0", "inclination_deg: 45.0000001")
    found = problems(text)
    assert any("must lie in [0, 45], got 45.0000001" in p for p in found), found


def test_motions_beyond_the_table_budget_are_refused_at_the_primitive_that_crosses_it() -> None:
    per_primitive = 400.0
    assert 3 * per_primitive * MOTION_TABLE_BYTES_PER_S > MOTION_TABLE_BUDGET_BYTES
    assert 2 * per_primitive * MOTION_TABLE_BYTES_PER_S <= MOTION_TABLE_BUDGET_BYTES
    text = SHIPPED_UNSCREW.read_text(encoding="utf-8")
    for old in ("duration: 4.0", "duration: 5.0", "duration: 4.0"):
        text = text.replace(old, f"duration: {per_primitive:g}", 1)
    text = text.replace("timeout: 200.0", "timeout: 3600")
    text = text.replace("after: 8.0", "after: 1600")
    found = problems(text)
    budget = [p for p in found if "MiB, more than the budget of 1024 MiB" in p]
    assert len(budget) == 1 and "primitives.2.motion.duration" in budget[0], found


def test_a_dmp_whose_integration_at_1_ms_diverges_is_refused() -> None:
    text = edit(
        SHIPPED_UNSCREW,
        "      duration: 5.0\n",
        "      duration: 0.05\n      dmp: {alpha_z: 1000}\n",
    )
    text = text.replace("max_tool_angular_speed: 1.5", "max_tool_angular_speed: 2.5")
    found = problems(text)
    assert any(
        "primitives.1.motion.dmp: the DMP's euler integration at 1 ms diverges" in p for p in found
    ), found
    # the default constants over the shortest duration integrate stably
    short = edit(SHIPPED_UNSCREW, "      duration: 4.0\n", "      duration: 0.05\n")
    assert not any("diverges" in p for p in problems(short))


def _with_position_weights(value: str) -> str:
    """The shipped unscrew with its first primitive's position weights all ``value`` (4 basis
    functions)."""
    rows = ", ".join("[" + ", ".join([value] * 4) + "]" for _ in range(3))
    return edit(
        SHIPPED_UNSCREW,
        "      duration: 4.0\n",
        "      duration: 4.0\n"
        f"      dmp: {{basis_functions: 4, weights: {{position: [{rows}]}}}}\n",
    )


def test_learned_weights_beyond_their_range_are_refused() -> None:
    text = _with_position_weights("1.0e+13")
    found = problems(text)
    assert any(
        "weights.position.0.0: must lie in [-1e+12, 1e+12]" in p and "got 10000000000000" in p
        for p in found
    ), found


# --------------------------------------------------------------------------- warnings


def _warnings(text: str, *overrides: str) -> list[str]:
    result = check_document(parse_source_text(text, "t.yaml"), overrides)
    assert result.ok, [p.format() for p in result.errors]
    return [p.format() for p in result.warnings]


def test_the_shipped_skills_have_no_warnings() -> None:
    for path in SKILLS:
        assert _warnings(path.read_text(encoding="utf-8")) == [], path


def test_a_press_force_pulling_the_bit_away_is_a_warning_with_the_force() -> None:
    text = SHIPPED_UNSCREW.read_text(encoding="utf-8")
    found = _warnings(text, "params.press_force=-5")
    assert len(found) == 1, found
    assert (
        "force.wrench: warning: the desired force [0, 0, 5] N points the way 'release'" in found[0]
    )
    assert _warnings(text, "params.press_force=5") == []


def test_a_lever_lifting_the_way_it_moves_is_not_warned_but_pushing_down_is() -> None:
    text = LEVER.read_text(encoding="utf-8")
    assert _warnings(text) == []
    # the cut's blade drawn along the line while pressed in: pulling out instead is warned
    cut = CUT.read_text(encoding="utf-8")
    # (x_zf 10 mm above the first touch; the draw level with the touch's goal, so that it does
    # not move the way it pulls)
    found = _warnings(
        cut, "params.zero_force_point=[0, 0, 0.01]", "params.line_end=[0.05, 0, -0.01]"
    )
    # Ω (x_zf − x) from the touch: 5000 N/m × 10 mm = 50 N, bounded by max_force to 12.5 N
    assert any("force.stiffness: warning: the desired force [0, 0, 12.5] N" in p for p in found), (
        found
    )


def test_a_stiffness_reaching_the_force_limit_at_the_first_millimetre_is_a_warning() -> None:
    text = edit(
        SHIPPED_UNSCREW, "translation: [1000, 1000, 800]", "translation: [20000, 1000, 800]"
    )
    found = _warnings(text)
    first_mm = [p for p in found if "asks for 20 N at 1 mm" in p]
    assert len(first_mm) == 1 and "max_contact_force (15 N)" in first_mm[0], found


def test_a_shaping_width_below_a_tenth_of_a_millimetre_is_a_warning() -> None:
    text = edit(SHIPPED_UNSCREW, "delta_frc: 0.005", "delta_frc: 1.0e-12")
    found = _warnings(text)
    assert any("gains.delta_frc: warning: δ_frc = 1e-12 m" in p for p in found), found


# --------------------------------------------------------------------------- YAML 1.1 numbers


@pytest.mark.parametrize(
    ("written", "read", "warning"),
    [
        ("0x0c", 12, "'0x0c' is read as 12 (hexadecimal)"),
        ("0o14", 12, "'0o14' is read as 12 (octal)"),
        (
            "012",
            12,
            "'012' is read as 12 (YAML 1.2, as this file is read); a YAML 1.1 reader takes "
            "it as octal 10",
        ),
    ],
)
def test_an_integer_in_another_base_is_read_as_yaml_1_2_and_warned(
    written: str, read: int, warning: str
) -> None:
    text = edit(SHIPPED_UNSCREW, "max_count: 12", f"max_count: {written}")
    doc = parse_source_text(text, "t.yaml")
    assert doc.data["repeat"]["max_count"] == read
    found = _warnings(text)
    assert len(found) == 1 and warning in found[0] and "repeat.max_count" in found[0], found


@pytest.mark.parametrize(
    ("written", "plain"), [("1_80", "180"), ("3:00", None), ("0b1011", "0b1011")]
)
def test_a_yaml_1_1_only_number_is_text_with_a_warning_beside_the_error(
    written: str, plain: str | None
) -> None:
    text = edit(SHIPPED_UNSCREW, "timeout: 200.0", f"timeout: {written}")
    result = check_document(parse_source_text(text, "t.yaml"))
    errors = [p.format() for p in result.errors]
    warnings = [p.format() for p in result.warnings]
    assert any(f"limits.timeout: expected a number, got the text '{written}'" in p for p in errors)
    assert any("is a number only in YAML 1.1; this file is read as YAML 1.2" in p for p in warnings)
    if plain is not None and plain.isdigit():
        assert any(f"({plain})" in p for p in warnings), warnings


def test_a_huge_integer_is_an_error_not_an_overflow() -> None:
    found = problems(edit(SHIPPED_UNSCREW, "mass: 0.35", "mass: 1" + "0" * 400))
    assert any("tool.mass: bad value: an integer of 401 digits" in p for p in found), found


def test_numbers_shown_in_messages_keep_their_digits() -> None:
    assert np.isclose(45.0000001, 45.0)
    from tactile_dsl.errors import number_text

    assert [number_text(x) for x in (5.0, 45.0000001, 1e308, -0.004, 3, 1e5)] == [
        "5",
        "45.0000001",
        "1e+308",
        "-0.004",
        "3",
        "100000",
    ]


def test_an_integer_past_pythons_digit_limit_is_an_error_in_the_file_and_in_set() -> None:
    digits = "1" * 5000
    found = problems(edit(SHIPPED_UNSCREW, "mass: 0.35", f"mass: {digits}"))
    assert any("tool.mass: bad value: an integer of 5000 digits" in p for p in found), found
    text = SHIPPED_UNSCREW.read_text(encoding="utf-8")
    for n in (400, 5000):
        found = problems(text, f"params.press_force={'1' * n}")
        assert found and all("Traceback" not in p for p in found), found


def test_weights_a_fit_produces_are_within_their_range() -> None:
    # a fit divides by an axis's fixed scale of 1 mm and multiplies by the phase's inverse near
    # a segment's end: weights of 1e6 and more come out of real demonstrations
    text = _with_position_weights("2.5e+6")
    assert not any("weights" in p for p in problems(text))
