"""Parsing ``--set KEY=VALUE``."""

from __future__ import annotations

import pytest

from tactile_dsl.errors import SkillFileError
from tactile_dsl.language.overrides import parse_overrides

from ..edits import UNSCREW, problems


def test_numbers_and_vectors() -> None:
    a, b, c = parse_overrides(["params.f=5", "params.p=[0, 0, 0.02]", "params.n=-1e-3"])
    assert (a.namespace, a.name, a.value) == ("params", "f", 5.0)
    assert b.value == (0.0, 0.0, 0.02)
    assert c.value == -0.001
    assert a.origin == "--set params.f=5"


def test_namespaces_are_checked() -> None:
    (o,) = parse_overrides(["scene.pitch_mm=0.7"], namespaces=("params", "scene"))
    assert o.namespace == "scene"
    with pytest.raises(SkillFileError, match="unknown namespace 'scene'; valid here: params"):
        parse_overrides(["scene.pitch_mm=0.7"])


def test_every_bad_override_is_reported() -> None:
    with pytest.raises(SkillFileError) as info:
        parse_overrides(["params.a=", "nodot=1", "params.b=true", "params.c=[1, x]", "params.d=2"])
    assert [p.path for p in info.value.problems] == [
        "--set params.a=",
        "--set nodot=1",
        "--set params.b=true",
        "--set params.c=[1, x]",
    ]


def test_nan_given_with_set_is_refused() -> None:
    found = problems(UNSCREW.read_text(), "params.press_force=.nan")
    assert found == [
        "--set params.press_force=.nan: params.press_force: value '.nan' is not a "
        "number or a list of numbers such as [0, 0, 0.01]"
    ]
