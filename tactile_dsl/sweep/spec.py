"""``--vary KEY=SPEC``: which override a sweep varies, and over what values.

KEY is ``params.NAME`` (a θ parameter that is one number), ``scene.NAME`` or ``plant.NAME``.
SPEC is one of three kinds:

- a list, ``0,10,20`` (one value alone is a list of one);
- a range, ``LOW:HIGH:N``: N evenly spaced values from LOW to HIGH, both included;
- a distribution to draw from, ``uniform(LOW,HIGH)`` or ``normal(MEAN,STD)`` (the
  :data:`DISTRIBUTIONS` registry), drawn ``--samples N`` times.

Lists and ranges are a grid's axes (the sweep runs their product); the distributions are drawn
together, one draw of every such key per sample, and the samples multiply the grid. Values are
kept to 12 significant digits (a range's 0.6 is 0.6, as ``--set`` would give it) and draws to 6,
so that a sweep's run and ``tskill run --set KEY=VALUE`` are the same run.
"""

from __future__ import annotations

import math
import re
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from ..errors import TskillError, did_you_mean, number_text

__all__ = [
    "DISTRIBUTIONS",
    "Distribution",
    "Normal",
    "Uniform",
    "Vary",
    "parse_vary",
    "round_value",
]

NAMESPACES = ("params", "scene", "plant")
_KEY = re.compile(r"^(params|scene|plant)\.([A-Za-z_][A-Za-z0-9_]*)$")
_CALL = re.compile(r"^([a-z_]+)\((.*)\)$")
GRID_DIGITS = 12  # significant digits a listed or ranged value keeps
DRAW_DIGITS = 6  # significant digits a drawn value keeps
MAX_VALUES = 10_000  # the most values one range gives


def round_value(v: float, digits: int = GRID_DIGITS) -> float:
    """``v`` to ``digits`` significant digits (the text ``--set`` would be given)."""
    return float(f"{v:.{digits}g}")


class Distribution(ABC):
    """A distribution a key's values are drawn from (``NAME(a,b)`` in a spec)."""

    name: str = ""
    arguments: tuple[str, str] = ("", "")

    def __init__(self, a: float, b: float) -> None:
        self.a, self.b = a, b

    @abstractmethod
    def check(self) -> str | None:
        """Why the arguments make no distribution, or None."""

    @abstractmethod
    def draw(self, rng: np.random.Generator) -> float:
        """One value."""

    def describe(self) -> str:
        return f"{self.name}({number_text(self.a)},{number_text(self.b)})"


class Uniform(Distribution):
    """Uniform on [LOW, HIGH)."""

    name = "uniform"
    arguments = ("LOW", "HIGH")

    def check(self) -> str | None:
        return None if self.a < self.b else "LOW must be below HIGH"

    def draw(self, rng: np.random.Generator) -> float:
        return float(rng.uniform(self.a, self.b))


class Normal(Distribution):
    """Normal with mean MEAN and standard deviation STD."""

    name = "normal"
    arguments = ("MEAN", "STD")

    def check(self) -> str | None:
        return None if self.b > 0 else "STD must be positive"

    def draw(self, rng: np.random.Generator) -> float:
        return float(rng.normal(self.a, self.b))


DISTRIBUTIONS: Mapping[str, type[Distribution]] = MappingProxyType(
    {cls.name: cls for cls in (Uniform, Normal)}
)
"""The distributions a spec may name."""


@dataclass(frozen=True)
class Vary:
    """One ``--vary``: its key (``namespace.name``), the text it was given as, and either the
    grid ``values`` or the ``distribution`` to draw from."""

    text: str
    namespace: str
    name: str
    values: tuple[float, ...] = ()
    distribution: Distribution | None = None

    @property
    def key(self) -> str:
        return f"{self.namespace}.{self.name}"

    @property
    def sampled(self) -> bool:
        return self.distribution is not None

    def describe(self) -> str:
        if self.distribution is not None:
            return f"{self.key}={self.distribution.describe()}"
        return f"{self.key}={','.join(number_text(v) for v in self.values)}"


def _number(text: str, where: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise TskillError(f"{where}: '{text.strip()}' is not a number") from None
    if not math.isfinite(v):
        raise TskillError(f"{where}: '{text.strip()}' is not a finite number")
    return v


def parse_vary(text: str, option: str = "--vary") -> Vary:
    """``KEY=SPEC`` -> :class:`Vary`; raises :class:`~tactile_dsl.errors.TskillError` saying
    what is wrong with it (the key's existence is checked against the skill by the plan)."""
    where = f"{option} {text}"
    key, sep, spec = text.partition("=")
    key, spec = key.strip(), spec.strip()
    m = _KEY.match(key)
    if not sep or m is None:
        raise TskillError(
            f"{where}: expected KEY=SPEC, KEY one of params.NAME, scene.NAME, plant.NAME"
        )
    namespace, name = m.group(1), m.group(2)
    if not spec:
        raise TskillError(f"{where}: no values after '=' (an empty grid)")
    call = _CALL.match(spec)
    if call is not None:
        kind = DISTRIBUTIONS.get(call.group(1))
        if kind is None:
            raise TskillError(
                f"{where}: no distribution '{call.group(1)}'; "
                f"{did_you_mean(call.group(1), DISTRIBUTIONS)}"
            )
        args = call.group(2).split(",")
        form = f"{kind.name}({','.join(kind.arguments)})"
        if len(args) != 2:
            raise TskillError(f"{where}: expected {form}")
        dist = kind(_number(args[0], where), _number(args[1], where))
        if (why := dist.check()) is not None:
            raise TskillError(f"{where}: {why} in {form}")
        return Vary(text, namespace, name, distribution=dist)
    if ":" in spec:
        parts = spec.split(":")
        form = "a range is LOW:HIGH:N (N values, both ends included)"
        try:
            low, high = _number(parts[0], where), _number(parts[1], where)
        except TskillError as exc:
            raise TskillError(f"{exc}; {form}") from None
        if len(parts) != 3:
            raise TskillError(f"{where}: {form}")
        try:
            n = int(parts[2])
        except ValueError:
            raise TskillError(f"{where}: N in LOW:HIGH:N must be a whole number") from None
        if n < 2:
            raise TskillError(f"{where}: N in LOW:HIGH:N must be 2 or more (one value: give it)")
        if n > MAX_VALUES:
            raise TskillError(f"{where}: N in LOW:HIGH:N must be at most {MAX_VALUES}")
        if not low < high:
            raise TskillError(f"{where}: LOW must be below HIGH in LOW:HIGH:N")
        values = tuple(round_value(float(v)) for v in np.linspace(low, high, n))
        if len(set(values)) != len(values):
            raise TskillError(f"{where}: {n} values between LOW and HIGH coincide to 12 digits")
        return Vary(text, namespace, name, values=values)
    items = [s for s in spec.split(",")]
    if any(not s.strip() for s in items):
        raise TskillError(f"{where}: an empty value in the list '{spec}'")
    values = tuple(round_value(_number(s, where)) for s in items)
    if len(set(values)) != len(values):
        raise TskillError(f"{where}: a value is listed twice")
    return Vary(text, namespace, name, values=values)
