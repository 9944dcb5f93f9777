"""Value types of the skill language: numbers that may name a θ parameter, fixed-size vectors,
each checked against the :class:`~tactile_dsl.language.schema.bounds.Bound` of its quantity.

Wherever a number is expected, a skill may write a reference to a parameter of the parameter
server θ instead: ``$press_force``, or ``-$press_force`` for its negation. A vector may be written
element by element (``[0, 0, -$press_force]``) or name a vector parameter as a whole
(``$approach_point``). References are resolved by the compiler, which knows θ and checks the
value it finds against the same bound.

A field's type is ``Annotated[Scalar, Number(BOUND)]`` (or :class:`Vector`,
:class:`NumberOrVector3`): the metadata object validates, serialises (tuples as lists) and
gives the JSON Schema.
"""

from __future__ import annotations

import re
from typing import Annotated, Any

from pydantic import GetCoreSchemaHandler, GetJsonSchemaHandler
from pydantic_core import CoreSchema, PydanticCustomError, core_schema

from ...errors import number_text
from .bounds import AXIS, QUATERNION_ELEMENT, UNBOUNDED, Bound

__all__ = [
    "PARAM_NAME_PATTERN",
    "REF_PATTERN",
    "Axis",
    "Number",
    "NumberOrVector3",
    "ParamNumber",
    "Quat",
    "Scalar",
    "VecValue",
    "Vector",
    "check_number",
    "is_ref",
    "ref_name",
]

PARAM_NAME_PATTERN = r"^[A-Za-z_][A-Za-z0-9_]*$"
REF_PATTERN = r"^-?\$[A-Za-z_][A-Za-z0-9_]*$"
_REF = re.compile(REF_PATTERN)

Scalar = float | str  # a number, or a θ reference ``$name`` / ``-$name``
VecValue = tuple[float | str, ...] | str


def is_ref(value: object) -> bool:
    """True for a parameter reference such as ``$name`` or ``-$name``."""
    return isinstance(value, str) and _REF.match(value) is not None


def ref_name(value: str) -> tuple[str, float]:
    """``"-$press"`` -> ``("press", -1.0)``."""
    return (value[2:], -1.0) if value.startswith("-") else (value[1:], 1.0)


def _describe(value: object) -> str:
    if isinstance(value, str):
        return f"the text '{value}'" if len(value) < 40 else "a text"
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list | tuple):
        return f"a list of {len(value)}"
    if value is None:
        return "nothing (null)"
    return f"{value!r}"


def check_number(value: object, bound: Bound, refs: bool = True) -> float | str:
    """``value`` as a float inside ``bound`` (or a ``$ref`` when ``refs``); raises the
    validation error a skill author reads otherwise."""
    if isinstance(value, str):
        if _REF.match(value):
            if refs:
                return value
            raise PydanticCustomError("number", "expected a number, got {v}", {"v": value})
        if value.startswith("$") or value.startswith("-$"):
            raise PydanticCustomError(
                "param_ref",
                "'{v}' is not a valid parameter reference ($ followed by a name)",
                {"v": value},
            )
    if isinstance(value, int | float) and not isinstance(value, bool):
        try:
            x = float(value)
        except OverflowError:  # an integer of hundreds of digits
            raise PydanticCustomError(
                "finite",
                "must be a finite number, got an integer of {n} digits",
                {"n": len(str(value)) if int(value).bit_length() < 10_000 else "thousands of"},
            ) from None
        why = bound.problem(x, number_text(value))
        if why is not None:
            raise PydanticCustomError("bound", why)
        return x
    raise PydanticCustomError(
        "scalar",
        "expected a number"
        + (" or a parameter reference such as $name" if refs else "")
        + ", got {got}",
        {"got": _describe(value)},
    )


def _plain(value: Any) -> Any:
    """Serialise as plain data: tuples as lists, so that YAML and JSON dumps round-trip."""
    return list(value) if isinstance(value, tuple) else value


def _ref_schema() -> dict[str, Any]:
    return {"type": "string", "pattern": REF_PATTERN, "description": "a θ parameter reference"}


class _Checked:
    """Base of the metadata objects: pydantic runs :meth:`check` as a plain validator."""

    def check(self, value: Any) -> Any:
        raise NotImplementedError

    def json_schema(self) -> dict[str, Any]:
        raise NotImplementedError

    def __get_pydantic_core_schema__(
        self, source: Any, handler: GetCoreSchemaHandler
    ) -> CoreSchema:
        return core_schema.no_info_plain_validator_function(
            self.check, serialization=core_schema.plain_serializer_function_ser_schema(_plain)
        )

    def __get_pydantic_json_schema__(
        self, schema: CoreSchema, handler: GetJsonSchemaHandler
    ) -> dict[str, Any]:
        return self.json_schema()


class Number(_Checked):
    """A number inside ``bound``, or (with ``refs``) a θ reference checked by the compiler."""

    def __init__(self, bound: Bound, *, refs: bool = True) -> None:
        self.bound = bound
        self.refs = refs

    def check(self, value: Any) -> float | str:
        return check_number(value, self.bound, self.refs)

    def json_schema(self) -> dict[str, Any]:
        num = self.bound.json_schema()
        return {"anyOf": [num, _ref_schema()]} if self.refs else num


class Vector(_Checked):
    """``n`` numbers (``names`` says which, e.g. '[x, y, z]'), each inside ``bound``; with
    ``refs`` each may be a θ reference, or the whole vector one."""

    def __init__(self, n: int, names: str, bound: Bound, *, refs: bool = True) -> None:
        self.n, self.names, self.bound, self.refs = n, names, bound, refs

    def check(self, value: Any) -> VecValue:
        if self.refs and isinstance(value, str) and _REF.match(value):
            return value
        if not isinstance(value, list | tuple):
            raise PydanticCustomError(
                "vector",
                "expected {n} numbers {names}"
                + (" or a parameter reference" if self.refs else "")
                + ", got {got}",
                {"n": self.n, "names": self.names, "got": _describe(value)},
            )
        if len(value) != self.n:
            raise PydanticCustomError(
                "vector_len",
                "expected {n} numbers {names}, got {m}",
                {"n": self.n, "names": self.names, "m": len(value)},
            )
        out: list[float | str] = []
        for i, item in enumerate(value):
            try:
                out.append(check_number(item, self.bound, self.refs))
            except PydanticCustomError as exc:
                raise PydanticCustomError(
                    "vector_item", "element {i}: {msg}", {"i": i, "msg": exc.message()}
                ) from None
        return tuple(out)

    def json_schema(self) -> dict[str, Any]:
        item = Number(self.bound, refs=self.refs).json_schema()
        array = {"type": "array", "items": item, "minItems": self.n, "maxItems": self.n}
        return {"anyOf": [array, _ref_schema()]} if self.refs else array


class NumberOrVector3(_Checked):
    """One number for all three axes, or three, each inside ``bound`` (or θ references)."""

    def __init__(self, bound: Bound) -> None:
        self.number = Number(bound)
        self.vector = Vector(3, "[x, y, z]", bound)

    def check(self, value: Any) -> float | str | tuple[float | str, ...]:
        if isinstance(value, list | tuple):
            return self.vector.check(value)
        return self.number.check(value)

    def json_schema(self) -> dict[str, Any]:
        return {
            "anyOf": [
                self.number.bound.json_schema(),
                self.vector.json_schema()["anyOf"][0],
                _ref_schema(),
            ]
        }


class _ParamValue(_Checked):
    """A θ entry: a number or a list of 1 to 6 numbers, each finite (the fields that use it
    check its range)."""

    def check(self, value: Any) -> float | tuple[float, ...]:
        if isinstance(value, list | tuple):
            if not 1 <= len(value) <= 6:
                raise PydanticCustomError(
                    "param_len",
                    "a parameter list takes 1 to 6 numbers, got {n}",
                    {"n": len(value)},
                )
            out = Vector(len(value), "", UNBOUNDED, refs=False).check(value)
            return tuple(float(v) for v in out)
        if isinstance(value, str):
            raise PydanticCustomError(
                "param",
                "expected a number or a list of numbers, got {got}",
                {"got": _describe(value)},
            )
        x = check_number(value, UNBOUNDED, refs=False)
        assert isinstance(x, float)
        return x

    def json_schema(self) -> dict[str, Any]:
        return {
            "anyOf": [
                {"type": "number"},
                {"type": "array", "items": {"type": "number"}, "minItems": 1, "maxItems": 6},
            ]
        }


ParamNumber = Annotated[float | tuple[float, ...], _ParamValue()]
Quat = Annotated[VecValue, Vector(4, "[w, x, y, z]", QUATERNION_ELEMENT)]
Axis = Annotated[VecValue, Vector(3, "[x, y, z]", AXIS)]
