"""Turning pydantic's validation errors into positioned problems with useful messages.

Pydantic reports locations as tuples through the models (``primitives.1.apply_force.force``,
with the tags of discriminated unions inside); :class:`~tactile_dsl.source.SourceDocument` maps
them to lines and columns. Here the messages are rewritten for a skill author: an unknown field
or name comes with the closest valid ones ("did you mean ...").
"""

from __future__ import annotations

import re
import types
import typing
from typing import Any

from pydantic import BaseModel, ValidationError
from pydantic_core import ErrorDetails

from ..errors import Problem, did_you_mean
from .source import SourceDocument

__all__ = ["problems_from_validation_error", "validate_model"]

# Hints for fields that belong elsewhere: (field name) -> explanation.
_MISPLACED: dict[str, str] = {
    "force": "only apply_force primitives take a force: the desired force f_d belongs to P2 "
    "(Alg. 1 line 4); P1 and P3 run on impedance alone",
}


def validate_model(
    model: type[BaseModel], doc: SourceDocument
) -> tuple[BaseModel | None, list[Problem]]:
    """Validate ``doc.data`` against ``model``; returns the instance or the problems."""
    try:
        return model.model_validate(doc.data), []
    except ValidationError as exc:
        return None, problems_from_validation_error(model, doc, exc)


def problems_from_validation_error(
    model: type[BaseModel], doc: SourceDocument, exc: ValidationError
) -> list[Problem]:
    problems: list[Problem] = []
    seen: set[tuple[int, int, str]] = set()
    for err in exc.errors(include_url=False):
        p = _problem(model, doc, err)
        key = (p.line, p.column, p.message)
        if key not in seen:
            seen.add(key)
            problems.append(p)
    problems.sort(key=lambda p: (p.line, p.column))
    return problems


def _problem(model: type[BaseModel], doc: SourceDocument, err: ErrorDetails) -> Problem:
    raw_loc = tuple(err["loc"])
    loc = _without_tags(model, raw_loc)
    kind = err["type"]
    ctx: dict[str, Any] = dict(err.get("ctx") or {})
    value = err.get("input")
    if kind == "extra_forbidden":
        name = str(loc[-1])
        valid = _field_names(model, raw_loc[:-1])
        hint = _MISPLACED.get(name)
        msg = f"unknown field '{name}'"
        if hint and name not in valid:
            msg += f"; {hint}"
        else:
            msg += f"; {did_you_mean(name, valid)}"
        return doc.problem(loc, msg, key=True)
    if kind == "missing":
        return doc.problem(loc, f"missing required field '{loc[-1]}'")
    if kind == "union_tag_invalid":
        disc = str(ctx.get("discriminator", "")).strip("'")
        tag = str(ctx.get("tag", ""))
        expected = re.findall(r"'([^']*)'", str(ctx.get("expected_tags", "")))
        what = {"kind": "primitive kind", "when": "transition condition"}.get(disc, disc)
        return doc.problem((*loc, disc), f"unknown {what} '{tag}'; {did_you_mean(tag, expected)}")
    if kind == "union_tag_not_found":
        disc = str(ctx.get("discriminator", "")).strip("'")
        return doc.problem(loc, f"missing field '{disc}'")
    if kind == "literal_error":
        expected = re.findall(r"'([^']*)'", str(ctx.get("expected", "")))
        return doc.problem(
            loc, f"'{value}' is not valid here; {did_you_mean(str(value), expected)}"
        )
    if kind == "string_pattern_mismatch":
        pattern = str(ctx.get("pattern", ""))
        if pattern.startswith("^[a-z]"):
            msg = (
                f"'{value}' is not a valid name: use lower-case letters, digits and '_', "
                "starting with a letter"
            )
        elif "\\d+" in pattern:
            msg = f"'{value}' is not a version such as '1' or '1.2.0'"
        elif pattern.startswith("^[A-Za-z_]"):
            msg = f"'{value}' is not a valid parameter name: use letters, digits and '_'"
        else:
            msg = err["msg"]
        if loc and loc[-1] == "[key]":
            return doc.problem(loc[:-1], msg, key=True)
        return doc.problem(loc, msg)
    msg = err["msg"]
    if kind == "model_type" and not loc:
        return doc.problem(
            loc,
            f"a skill file is a mapping of fields (skill:, version:, tool:, ...), not "
            f"{_describe(value)}",
        )
    if kind == "model_type":
        return doc.problem(loc, f"expected a mapping of fields here, got {_describe(value)}")
    if kind == "string_type" and loc == ("version",) and isinstance(value, float):
        return doc.problem(
            loc,
            "write the version in quotes, e.g. '1.10': YAML reads an unquoted "
            "1.10 as the number 1.1",
        )
    if kind in {
        "float_type",
        "int_type",
        "string_type",
        "bool_type",
        "model_type",
        "list_type",
        "dict_type",
        "float_parsing",
        "int_parsing",
        "int_from_float",
    }:
        msg = f"{msg}, got {_describe(value)}"
    return doc.problem(loc, msg)


def _describe(value: object) -> str:
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if value is None:
        return "nothing (null)"
    if isinstance(value, str):
        return f"'{value}'" if len(value) < 40 else "a text"
    return repr(value)


# ----------------------------------------------------------------------- walking the model types


def _unwrap(tp: Any) -> Any:
    while typing.get_origin(tp) is typing.Annotated:
        tp = typing.get_args(tp)[0]
    return tp


def _union_members(tp: Any) -> list[Any]:
    tp = _unwrap(tp)
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        out: list[Any] = []
        for a in typing.get_args(tp):
            out.extend(_union_members(a))
        return out
    return [tp]


def _tag_of(member: Any) -> str | None:
    if typing.get_origin(member) is typing.Annotated:
        for meta in typing.get_args(member)[1:]:
            tag = getattr(meta, "tag", None)
            if isinstance(tag, str):
                return tag
    inner = _unwrap(member)
    if isinstance(inner, type) and issubclass(inner, BaseModel):
        for disc in ("kind", "when"):
            field = inner.model_fields.get(disc)
            if field is not None and typing.get_origin(field.annotation) is typing.Literal:
                return str(typing.get_args(field.annotation)[0])
    return None


def _descend(types_: list[Any], part: str | int) -> list[Any]:
    out: list[Any] = []
    for tp in types_:
        for member in _union_members_keep_tags(tp):
            inner = _unwrap(member)
            if _tag_of(member) == part:
                out.append(inner)
                continue
            origin = typing.get_origin(inner)
            if isinstance(inner, type) and issubclass(inner, BaseModel):
                field = inner.model_fields.get(str(part))
                if field is not None:
                    out.append(field.annotation)
                    out.extend(field.metadata)
            elif origin is list and isinstance(part, int):
                out.append(typing.get_args(inner)[0])
            elif origin is dict and isinstance(part, str):
                out.append(typing.get_args(inner)[1])
    return out


def _union_members_keep_tags(tp: Any) -> list[Any]:
    """Union members with their ``Annotated[..., Tag(...)]`` wrappers kept."""
    base = tp
    while typing.get_origin(base) is typing.Annotated:
        base = typing.get_args(base)[0]
    if typing.get_origin(base) in (typing.Union, types.UnionType):
        out: list[Any] = []
        for a in typing.get_args(base):
            nested = typing.get_origin(_unwrap(a)) in (typing.Union, types.UnionType)
            # a tagged member is one member, even when its own type is a union (Quat is)
            out.extend(_union_members_keep_tags(a) if nested and _tag_of(a) is None else [a])
        return out
    return [tp]


def _without_tags(model: type[BaseModel], loc: tuple[str | int, ...]) -> tuple[str | int, ...]:
    """Drop the tags pydantic adds for discriminated unions ('goal', 'apply_force', ...)."""
    candidates: list[Any] = [model]
    out: list[str | int] = []
    for part in loc:
        tagged = [
            m
            for tp in candidates
            for m in _union_members_keep_tags(tp)
            if len(_union_members_keep_tags(tp)) > 1 and _tag_of(m) == part
        ]
        if tagged:
            candidates = [_unwrap(m) for m in tagged]
            continue
        out.append(part)
        nxt = _descend(candidates, part)
        candidates = nxt if nxt else candidates
    return tuple(out)


def _field_names(model: type[BaseModel], loc: tuple[str | int, ...]) -> set[str]:
    """Names of the fields valid at ``loc`` (the union of all candidate models there)."""
    candidates: list[Any] = [model]
    for part in loc:
        nxt = _descend(candidates, part)
        if nxt:
            candidates = nxt
    names: set[str] = set()
    for tp in candidates:
        for member in _union_members(tp):
            if isinstance(member, type) and issubclass(member, BaseModel):
                names.update(member.model_fields)
    return names
