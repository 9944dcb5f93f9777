"""Value types of the skill language: numbers that may name a θ parameter, fixed-size vectors.

Wherever a number is expected, a skill may write a reference to a parameter of the parameter
server θ instead: ``$press_force``, or ``-$press_force`` for its negation. A vector may be written
element by element (``[0, 0, -$press_force]``) or name a vector parameter as a whole
(``$approach_point``). References are resolved by the compiler, which knows θ.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from typing import Annotated, Any

from pydantic import PlainSerializer, PlainValidator, WithJsonSchema
from pydantic_core import PydanticCustomError

__all__ = [
    "PARAM_NAME_PATTERN",
    "REF_PATTERN",
    "NonNegVec3",
    "NonNegativeScalar",
    "ParamNumber",
    "PlainNonNegVec3",
    "PlainVec3",
    "PositiveScalar",
    "Quat",
    "Scalar",
    "ScalarOrVec3",
    "Vec3",
    "Vec6",
    "VecValue",
    "is_ref",
    "ref_name",
]

PARAM_NAME_PATTERN = r"^[A-Za-z_][A-Za-z0-9_]*$"
REF_PATTERN = r"^-?\$[A-Za-z_][A-Za-z0-9_]*$"
_REF = re.compile(REF_PATTERN)

ScalarValue = float | str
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


def _check_scalar(value: object, bound: str) -> float | str:
    if isinstance(value, str):
        if _REF.match(value):
            return value
        if value.startswith("$") or value.startswith("-$"):
            raise PydanticCustomError(
                "param_ref",
                "'{v}' is not a valid parameter reference ($ followed by a name)",
                {"v": value},
            )
    if isinstance(value, int | float) and not isinstance(value, bool):
        x = float(value)
        if not math.isfinite(x):
            raise PydanticCustomError("finite", "must be a finite number, got {v}", {"v": value})
        if bound == "positive" and x <= 0:
            raise PydanticCustomError("positive", "must be greater than 0, got {v}", {"v": value})
        if bound == "nonnegative" and x < 0:
            raise PydanticCustomError("nonneg", "must be 0 or more, got {v}", {"v": value})
        return x
    raise PydanticCustomError(
        "scalar",
        "expected a number or a parameter reference such as $name, got {got}",
        {"got": _describe(value)},
    )


def _scalar_validator(bound: str) -> Callable[[Any], float | str]:
    return lambda v: _check_scalar(v, bound)


def _vec_validator(
    n: int, names: str, bound: str = "", refs: bool = True
) -> Callable[[Any], VecValue]:
    def check(value: Any) -> VecValue:
        if refs and isinstance(value, str) and _REF.match(value):
            return value
        if not isinstance(value, list | tuple):
            raise PydanticCustomError(
                "vector",
                "expected {n} numbers {names}"
                + (" or a parameter reference" if refs else "")
                + ", got {got}",
                {"n": n, "names": names, "got": _describe(value)},
            )
        if len(value) != n:
            raise PydanticCustomError(
                "vector_len",
                "expected {n} numbers {names}, got {m}",
                {"n": n, "names": names, "m": len(value)},
            )
        out: list[float | str] = []
        for i, item in enumerate(value):
            try:
                x = _check_scalar(item, bound)
                if isinstance(x, str) and not refs:
                    raise PydanticCustomError("number", "expected a number, got {v}", {"v": x})
                out.append(x)
            except PydanticCustomError as exc:
                raise PydanticCustomError(
                    "vector_item", "element {i}: {msg}", {"i": i, "msg": exc.message()}
                ) from None
        return tuple(out)

    return check


def _scalar_or_vec3(value: Any) -> float | str | tuple[float | str, ...]:
    if isinstance(value, list | tuple):
        return _vec_validator(3, "[x, y, z]", "positive")(value)
    return _check_scalar(value, "positive")


def _ref_schema() -> dict[str, Any]:
    return {"type": "string", "pattern": REF_PATTERN, "description": "a θ parameter reference"}


def _num_schema(bound: str) -> dict[str, Any]:
    schema: dict[str, Any] = {"type": "number"}
    if bound == "positive":
        schema["exclusiveMinimum"] = 0
    elif bound == "nonnegative":
        schema["minimum"] = 0
    return schema


def _scalar_schema(bound: str) -> dict[str, Any]:
    return {"anyOf": [_num_schema(bound), _ref_schema()]}


def _vec_schema(n: int, bound: str = "", refs: bool = True) -> dict[str, Any]:
    item = _scalar_schema(bound) if refs else _num_schema(bound)
    array = {"type": "array", "items": item, "minItems": n, "maxItems": n}
    return {"anyOf": [array, _ref_schema()]} if refs else array


def _plain(value: Any) -> Any:
    """Serialise as plain data: tuples as lists, so that YAML and JSON dumps round-trip."""
    return list(value) if isinstance(value, tuple) else value


_SER = PlainSerializer(_plain, return_type=Any)

Scalar = Annotated[
    ScalarValue, PlainValidator(_scalar_validator("")), _SER, WithJsonSchema(_scalar_schema(""))
]
PositiveScalar = Annotated[
    ScalarValue,
    PlainValidator(_scalar_validator("positive")),
    _SER,
    WithJsonSchema(_scalar_schema("positive")),
]
NonNegativeScalar = Annotated[
    ScalarValue,
    PlainValidator(_scalar_validator("nonnegative")),
    _SER,
    WithJsonSchema(_scalar_schema("nonnegative")),
]
Vec3 = Annotated[
    VecValue, PlainValidator(_vec_validator(3, "[x, y, z]")), _SER, WithJsonSchema(_vec_schema(3))
]
Vec6 = Annotated[
    VecValue,
    PlainValidator(_vec_validator(6, "[fx, fy, fz, mx, my, mz]")),
    _SER,
    WithJsonSchema(_vec_schema(6)),
]
NonNegVec3 = Annotated[
    VecValue,
    PlainValidator(_vec_validator(3, "[x, y, z]", "nonnegative")),
    _SER,
    WithJsonSchema(_vec_schema(3, "nonnegative")),
]


def _param_value(value: Any) -> float | tuple[float, ...]:
    if isinstance(value, list | tuple):
        if not 1 <= len(value) <= 6:
            raise PydanticCustomError(
                "param_len", "a parameter list takes 1 to 6 numbers, got {n}", {"n": len(value)}
            )
        out = _vec_validator(len(value), "", refs=False)(value)
        return tuple(float(v) for v in out)
    if isinstance(value, str):
        raise PydanticCustomError(
            "param", "expected a number or a list of numbers, got {got}", {"got": _describe(value)}
        )
    x = _check_scalar(value, "")
    assert isinstance(x, float)
    return x


ParamNumber = Annotated[
    float | tuple[float, ...],
    PlainValidator(_param_value),
    _SER,
    WithJsonSchema(
        {
            "anyOf": [
                {"type": "number"},
                {"type": "array", "items": {"type": "number"}, "minItems": 1, "maxItems": 6},
            ]
        }
    ),
]
Quat = Annotated[
    VecValue,
    PlainValidator(_vec_validator(4, "[w, x, y, z]")),
    _SER,
    WithJsonSchema(_vec_schema(4)),
]
ScalarOrVec3 = Annotated[
    float | str | tuple[float | str, ...],
    PlainValidator(_scalar_or_vec3),
    _SER,
    WithJsonSchema(
        {"anyOf": [_num_schema("positive"), _vec_schema(3, "positive")["anyOf"][0], _ref_schema()]}
    ),
]
PlainVec3 = Annotated[
    tuple[float, ...],
    PlainValidator(_vec_validator(3, "[x, y, z]", refs=False)),
    _SER,
    WithJsonSchema(_vec_schema(3, refs=False)),
]
PlainNonNegVec3 = Annotated[
    tuple[float, ...],
    PlainValidator(_vec_validator(3, "[x, y, z]", "nonnegative", refs=False)),
    _SER,
    WithJsonSchema(_vec_schema(3, "nonnegative", refs=False)),
]
