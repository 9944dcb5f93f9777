"""The registry of conditions: one class per `when` of the schema, each with its kinds."""

from __future__ import annotations

import typing

from tactile_dsl.compiled import PrimitiveKind
from tactile_dsl.language.conditions import CONDITIONS, CompilableCondition, conditions_for
from tactile_dsl.language.schema import skill as lang


def _schema_whens() -> set[str]:
    union = typing.get_args(lang.Transition)[0]
    return {typing.get_args(m.model_fields["when"].annotation)[0] for m in typing.get_args(union)}


def test_every_condition_of_the_schema_has_one_class_and_no_more() -> None:
    assert set(CONDITIONS) == _schema_whens()
    for when, cls in CONDITIONS.items():
        assert issubclass(cls, CompilableCondition) and cls.when == when


def test_the_kinds_each_condition_may_end() -> None:
    assert conditions_for(PrimitiveKind.ESTABLISH_CONTACT) == ("arrived", "force_above", "timeout")
    assert set(conditions_for(PrimitiveKind.APPLY_FORCE)) == _schema_whens()
    assert conditions_for(PrimitiveKind.BREAK_CONTACT) == ("arrived", "timeout")


def test_only_contact_lost_is_a_contact_loss() -> None:
    assert [w for w, cls in CONDITIONS.items() if cls.contact_loss] == ["contact_lost"]
