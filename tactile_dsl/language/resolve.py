"""θ (the parameter server, Alg. 1 line 2) and the ``$name`` references into it.

The one place where a value written in a skill file, a number or a ``$ref`` (optionally
negated, ``-$name``), becomes a float or an array: every lookup reports what it cannot
resolve at the position it was written at, and returns NaN there so that checking goes on.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..compiled import FloatArray
from ..errors import Problem, did_you_mean, number_text
from ..geometry import quat_from_axis_angle
from .overrides import Override
from .report import Loc, Report
from .schema import Skill
from .schema import skill as lang
from .schema.bounds import ANGLE_RAD, AXIS, QUATERNION_ELEMENT, UNBOUNDED, Bound
from .schema.types import ref_name

__all__ = ["Param", "ParamValue", "Resolver", "format_vector"]

ParamValue = float | tuple[float, ...]


@dataclass
class Param:
    """One entry of θ: its value (after overrides) and where the file defines it."""

    value: ParamValue
    loc: Loc
    used: bool = False
    overridden_by: str | None = None


class Resolver:
    """θ collected from ``params`` with the command-line overrides applied (eq. 19), and the
    lookups of numbers, vectors and orientations that may be written as ``$ref``.

    ``bound`` of a lookup is the range of the field it is made for: a number written in the
    file was checked against it by the schema, a ``$ref``'s value is checked here.
    """

    def __init__(self, report: Report, model: Skill, overrides: Sequence[Override]) -> None:
        self.report = report
        self.params: dict[str, Param] = {}
        self._collect(model, overrides)

    # ------------------------------------------------------------------ reporting

    def error(self, loc: Loc, message: str, *, key: bool = False) -> None:
        self.report.error(loc, message, key=key)

    def warn(self, loc: Loc, message: str) -> None:
        self.report.warn(loc, message)

    # ------------------------------------------------------------------ θ

    def _collect(self, model: Skill, overrides: Sequence[Override]) -> None:
        for name, entry in model.params.items():
            raw = entry.value if isinstance(entry, lang.Param) else entry
            loc: Loc = (
                ("params", name, "value") if isinstance(entry, lang.Param) else ("params", name)
            )
            value: ParamValue = tuple(raw) if isinstance(raw, tuple | list) else float(raw)
            if isinstance(value, tuple) and not value:
                self.error(loc, "a parameter list needs at least one number")
            self.params[name] = Param(value, loc)
        for o in overrides:
            p = self.params.get(o.name)
            if p is None:
                self.report.add(
                    Problem(
                        o.origin,
                        0,
                        0,
                        ("params", o.name),
                        f"unknown parameter '{o.name}'; {did_you_mean(o.name, self.params)}",
                    )
                )
                continue
            if _shape(o.value) != _shape(p.value):
                self.report.add(
                    Problem(
                        o.origin,
                        0,
                        0,
                        ("params", o.name),
                        f"'{o.name}' is {_shape_text(p.value)} in the file; the override gives "
                        f"{_shape_text(o.value)}",
                    )
                )
                continue
            p.value = o.value
            p.overridden_by = o.origin

    def values(self) -> dict[str, ParamValue]:
        """θ as resolved: name -> value."""
        return {k: p.value for k, p in self.params.items()}

    def warn_unused(self) -> None:
        """A warning for each parameter no ``$ref`` has looked up."""
        for name, p in self.params.items():
            if not p.used:
                self.warn(p.loc[:2], f"parameter '{name}' is never used")

    # ------------------------------------------------------------------ lookups

    def _lookup(self, ref: str, loc: Loc) -> tuple[ParamValue, str, float] | None:
        name, sign = ref_name(ref)
        p = self.params.get(name)
        if p is None:
            self.error(loc, f"undefined parameter '${name}'; {did_you_mean(name, self.params)}")
            return None
        p.used = True
        return p.value, name, sign

    def scalar(self, value: float | str, loc: Loc, bound: Bound = UNBOUNDED) -> float:
        """A number or ``$ref``, its bound checked; NaN (reported) when it cannot be had."""
        if not isinstance(value, str):
            x = float(value)
        else:
            found = self._lookup(value, loc)
            if found is None:
                return math.nan
            pv, name, sign = found
            if isinstance(pv, tuple):
                self.error(loc, f"'${name}' is {_shape_text(pv)}; a single number is expected here")
                return math.nan
            x = sign * pv
        shown = f"{value} = {number_text(x)}" if isinstance(value, str) else number_text(x)
        why = bound.problem(x, shown)
        if why is not None:
            self.error(loc, why)
            return math.nan
        return x

    def peek(self, value: float | str) -> float | None:
        """The value of a number or scalar ``$ref`` without reporting anything (for checks that
        combine values already checked where they stand); None when it has none."""
        if not isinstance(value, str):
            return float(value)
        name, sign = ref_name(value)
        p = self.params.get(name)
        return sign * p.value if p is not None and isinstance(p.value, float) else None

    def vector(
        self, value: Sequence[float | str] | str, n: int, loc: Loc, bound: Bound = UNBOUNDED
    ) -> FloatArray:
        """(n,) from a list of numbers and ``$ref``s or one ``$ref`` to a list; NaN entries
        (reported) where it cannot be had."""
        if isinstance(value, str):
            found = self._lookup(value, loc)
            if found is None:
                return np.full(n, math.nan)
            pv, name, sign = found
            if not isinstance(pv, tuple) or len(pv) != n:
                self.error(loc, f"'${name}' is {_shape_text(pv)}; {n} numbers are expected here")
                return np.full(n, math.nan)
            out = sign * np.array(pv, dtype=float)
            for i, x in enumerate(out):
                why = bound.problem(float(x), f"{value} = {format_vector(out)}")
                if why is not None:
                    self.error(loc, f"element {i}: {why}")
                    return np.full(n, math.nan)
            return out
        return np.array(
            [self.scalar(v, (*loc, i), bound) for i, v in enumerate(value)], dtype=float
        )

    def scalar_or_vec3(
        self, value: float | str | tuple[float | str, ...], loc: Loc, bound: Bound
    ) -> FloatArray:
        """(3,) inside ``bound``: one number for every axis, or three."""
        if isinstance(value, tuple):
            return self.vector(value, 3, loc, bound)
        if isinstance(value, str):
            found = self._lookup(value, loc)
            if found is not None and isinstance(found[0], tuple):
                return self.vector(value, 3, loc, bound)
        return np.full(3, self.scalar(value, loc, bound))

    def orientation(self, value: Any, loc: Loc) -> FloatArray:
        """(4,) a unit quaternion (w, x, y, z) from a quaternion or {axis, angle}."""
        if isinstance(value, lang.AxisAngle):
            r = self.rotation_vector(value, loc)
            angle = float(np.linalg.norm(r))
            return quat_from_axis_angle(r / angle if angle > 0 else r, angle)
        q = self.vector(value, 4, loc, QUATERNION_ELEMENT)
        norm = float(np.linalg.norm(q))
        if not math.isnan(norm) and abs(norm - 1.0) > 1e-3:
            self.error(loc, f"not a unit quaternion [w, x, y, z]: its norm is {norm:.4g}")
            return np.array([1.0, 0.0, 0.0, 0.0])
        return q / norm if norm > 0 else q

    def rotation_vector(self, value: Any, loc: Loc) -> FloatArray:
        """(3,) a rotation vector axis·angle [rad]; an {axis, angle} keeps its winding (an
        angle of 4 rad stays 4 rad), a quaternion gives the short way round."""
        if isinstance(value, lang.AxisAngle):
            axis = self.vector(value.axis, 3, (*loc, "axis"), AXIS)
            angle = self.scalar(value.angle, (*loc, "angle"), ANGLE_RAD)
            norm = float(np.linalg.norm(axis))
            if not math.isnan(norm) and norm < 1e-9:
                self.error((*loc, "axis"), "the rotation axis must not be zero")
                return np.zeros(3)
            return np.asarray(axis / norm * angle if norm > 0 else axis, dtype=float)
        q = self.orientation(value, loc)
        if q[0] < 0:
            q = -q
        n = float(np.linalg.norm(q[1:]))
        return np.asarray(q[1:] / n * 2.0 * math.atan2(n, q[0]) if n > 1e-12 else np.zeros(3))


def format_vector(a: FloatArray) -> str:
    """``[1, 2.5, 3]``: a vector as messages show it (each number as written)."""
    return "[" + ", ".join(number_text(float(x)) for x in a) + "]"


def _shape(v: ParamValue) -> int:
    return len(v) if isinstance(v, tuple) else 0


def _shape_text(v: ParamValue) -> str:
    return f"a list of {len(v)} numbers" if isinstance(v, tuple) else "a single number"
