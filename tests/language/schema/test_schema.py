"""The language's models: committed JSON Schema, schema comment in skills, YAML round trips."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tactile_dsl.language.compiler import check_document
from tactile_dsl.language.describe import policy_to_dict
from tactile_dsl.language.schema import Skill, json_schema, json_schema_text
from tactile_dsl.language.source import parse_source_text

from ...conftest import ROOT, SKILLS
from ...edits import CUT, UNSCREW, edit, problems

SCHEMA_FILE = ROOT / "schemas" / "skill.schema.json"


def test_committed_schema_is_up_to_date() -> None:
    committed = SCHEMA_FILE.read_text(encoding="utf-8")
    assert committed == json_schema_text(), (
        "schemas/skill.schema.json is stale: run `tskill schema -o schemas/skill.schema.json`"
    )


def test_every_shipped_skill_points_editors_at_the_schema() -> None:
    for path in SKILLS:
        first = path.read_text(encoding="utf-8").splitlines()[0]
        assert first == "# yaml-language-server: $schema=../schemas/skill.schema.json", path


def _walk(node: Any, path: str = "") -> list[tuple[str, dict[str, Any]]]:
    out: list[tuple[str, dict[str, Any]]] = []
    if isinstance(node, dict):
        props = node.get("properties")
        if isinstance(props, dict):
            out.extend((f"{path}.{k}", v) for k, v in props.items())
        for k, v in node.items():
            out.extend(_walk(v, f"{path}/{k}"))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out.extend(_walk(v, f"{path}/{i}"))
    return out


def test_every_field_has_a_description_and_models_forbid_extras() -> None:
    schema = json_schema()
    missing = [p for p, field in _walk(schema) if "description" not in field]
    assert missing == []
    for name, definition in schema["$defs"].items():
        if definition.get("type") == "object" and "properties" in definition:
            assert definition.get("additionalProperties") is False, name


def test_numeric_fields_state_their_unit() -> None:
    numeric = []
    for path, field in _walk(json_schema()):
        text = json.dumps(field)
        if '"number"' in text or '"integer"' in text:
            numeric.append((path, field.get("description", "")))
    assert numeric
    lacking = [p for p, d in numeric if "[" not in d]
    assert lacking == []


# ----------------------------------------------------------------------- hypothesis round trip

names = st.from_regex(r"[a-z][a-z0-9_]{0,8}", fullmatch=True)
small = st.floats(min_value=-0.05, max_value=0.05, allow_nan=False).map(lambda x: round(x, 6))
positive = st.floats(min_value=0.5, max_value=10.0, allow_nan=False).map(lambda x: round(x, 4))
vec3 = st.lists(small, min_size=3, max_size=3)


@st.composite
def motions(draw: st.DrawFn) -> dict[str, Any]:
    duration = draw(positive)
    if draw(st.booleans()):
        return {"goal": {"position": draw(vec3)}, "duration": duration}
    offset: dict[str, Any] = {
        "translation": draw(vec3),
        "frame": draw(st.sampled_from(["task", "tool"])),
    }
    if draw(st.booleans()):
        angle = draw(st.floats(min_value=-0.5, max_value=0.5).map(lambda x: round(x, 4)))
        offset["rotation"] = {"axis": [0.0, 0.0, 1.0], "angle": angle}
    return {"offset": offset, "duration": duration}


@st.composite
def forces(draw: st.DrawFn) -> dict[str, Any]:
    if draw(st.booleans()):
        fz = draw(st.floats(min_value=-8, max_value=8).map(lambda x: round(x, 3)))
        return {
            "wrench": [0.0, 0.0, fz, 0.0, 0.0, 0.0],
            "frame": draw(st.sampled_from(["task", "tool"])),
        }
    return {"stiffness": [0.0, 0.0, draw(positive) * 10], "zero_force_position": draw(vec3)}


@st.composite
def skills(draw: st.DrawFn) -> dict[str, Any]:
    n_force = draw(st.integers(1, 3))
    ids = draw(st.lists(names, min_size=n_force + 2, max_size=n_force + 2, unique=True))
    ids = [i for i in ids if i not in ("next", "fail")]
    if len(ids) < n_force + 2:
        ids += [f"p{k}" for k in range(n_force + 2 - len(ids))]
    prims: list[dict[str, Any]] = [
        {"id": ids[0], "kind": "establish_contact", "motion": draw(motions())}
    ]
    for k in range(n_force):
        p: dict[str, Any] = {
            "id": ids[k + 1],
            "kind": "apply_force",
            "motion": draw(motions()),
            "force": draw(forces()),
        }
        if draw(st.booleans()):
            p["gains"] = {"stiffness": {"translation": draw(positive) * 100}, "delta_frc": 0.01}
        prims.append(p)
    prims.append({"id": ids[-1], "kind": "break_contact", "motion": draw(motions())})
    data: dict[str, Any] = {
        "skill": draw(names),
        "version": draw(st.sampled_from(["1", "1.2", "0.3.1"])),
        "tool": {"name": "t", "tip": [0.0, 0.0, draw(positive) / 50], "mass": 0.3},
        "task_frame": draw(names),
        "params": {"goal_speed": draw(positive)},
        "primitives": prims,
        "limits": {"max_tool_speed": 1.5, "max_tool_angular_speed": 2.5},
        "success": draw(
            st.sampled_from(
                [
                    {"kind": "displacement", "axis": [0.0, 0.0, 1.0], "at_least": "$goal_speed"},
                    {
                        "kind": "displacement",
                        "axis": [0.0, 0.0, -1.0],
                        "at_least": 0.003,
                        "from": "start",
                        "in_contact": True,
                        "over": {"axis": [1.0, 0.0, 0.0], "from": 0.0, "to": 0.05},
                    },
                    {"kind": "force_held", "at_least": "$goal_speed", "duration": 0.5},
                    {"kind": "pose_reached", "position": [0.0, 0.0, 0.01]},
                    {
                        "kind": "free_turn",
                        "axis": [0.0, 0.0, 1.0],
                        "at_least": 3.0,
                        "moment_below": 0.02,
                    },
                ]
            )
        ),
    }
    if draw(st.booleans()):
        data["repeat"] = {"max_count": draw(st.integers(1, 20))}
    return data


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(skills())
def test_model_dumped_to_yaml_and_loaded_again_is_equal(data: dict[str, Any]) -> None:
    model = Skill.model_validate(data)
    text = yaml.safe_dump(model.model_dump(mode="json", exclude_none=True), sort_keys=False)
    doc = parse_source_text(text, "roundtrip.yaml")
    again = Skill.model_validate(doc.data)
    assert again == model
    # and both files compile to the same problems and the same policy, number for number
    first = check_document(parse_source_text(yaml.safe_dump(data, sort_keys=False), "a.yaml"))
    second = check_document(doc)
    assert [(p.loc, p.message) for p in first.problems] == [
        (p.loc, p.message) for p in second.problems
    ]
    assert (first.policy is None) == (second.policy is None)
    if first.policy is not None and second.policy is not None:
        a, b = policy_to_dict(first.policy), policy_to_dict(second.policy)
        for d in (a, b):
            del d["source_path"], d["source_sha256"]
        assert a == b


VALUE_CASES = [
    # non-finite numbers, literal and through θ
    (UNSCREW, "value: 5.0\n    unit: N", "value: .nan\n    unit: N", "must be a finite number"),
    (UNSCREW, "value: 2.6", "value: .inf", "must be a finite number"),
    # strict types: booleans and quoted numbers are not numbers
    (UNSCREW, "mass: 0.35", "mass: true", "tool.mass: expected a number, got the boolean true"),
    (
        UNSCREW,
        "max_count: 12",
        'max_count: "12"',
        "repeat.max_count: Input should be a valid integer",
    ),
    # a negative virtual stiffness written in place, and a negative success threshold
    (
        CUT,
        "      stiffness: $press_stiffness",
        "      stiffness: [0, 0, -1000]",
        "force.stiffness: element 2: must lie in [0, 100000] N/m, got -1000",
    ),
    (
        UNSCREW,
        "at_least: $turns_to_remove",
        "at_least: -1",
        "simulation.check.at_least: must lie in (0, 1000000], got -1",
    ),
]


@pytest.mark.parametrize(
    ("path", "old", "new", "expected"), VALUE_CASES, ids=[c[3][:40] for c in VALUE_CASES]
)
def test_value_the_models_refuse_is_reported_at_its_position(
    path: Path, old: str, new: str, expected: str
) -> None:
    found = problems(edit(path, old, new))
    assert any(expected in p for p in found), found
    assert all(p.startswith("t.yaml:") for p in found), found
