"""``--set KEY=VALUE`` options: parsed once, applied by whoever owns the key's namespace.

``params.NAME=VALUE`` overrides a θ parameter (applied by the compiler); other namespaces, such
as ``scene.NAME``, belong to the runner. VALUE is read as YAML: ``5``, ``-0.01``,
``[0, 0, 0.02]``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from dataclasses import dataclass

from ..errors import Problem, SkillFileError
from .source import parse_source_text

__all__ = ["Override", "parse_overrides"]

_KEY = re.compile(r"^([a-z_]+)\.([A-Za-z_][A-Za-z0-9_]*)$")


@dataclass(frozen=True, slots=True)
class Override:
    text: str  # as given, for messages
    namespace: str  # 'params', 'scene', ...
    name: str
    value: float | tuple[float, ...]

    @property
    def origin(self) -> str:
        return f"--set {self.text}"


def parse_overrides(
    texts: Iterable[str], namespaces: Iterable[str] = ("params",)
) -> list[Override]:
    """Parse ``KEY=VALUE`` strings; raises :class:`SkillFileError` listing every bad one."""
    allowed = tuple(namespaces)
    out: list[Override] = []
    problems: list[Problem] = []
    for text in texts:
        origin = f"--set {text}"
        key, sep, raw = text.partition("=")
        key = key.strip()
        m = _KEY.match(key)
        if not sep or m is None:
            problems.append(
                Problem(origin, 0, 0, (), "expected KEY=VALUE with KEY such as params.NAME")
            )
            continue
        namespace, name = m.group(1), m.group(2)
        if namespace not in allowed:
            problems.append(
                Problem(
                    origin,
                    0,
                    0,
                    (namespace,),
                    f"unknown namespace '{namespace}'; valid here: {', '.join(allowed)}",
                )
            )
            continue
        try:
            value = parse_source_text(raw, origin).data if raw.strip() else None
        except SkillFileError:
            value = None
        parsed = _number_or_vector(value)
        if parsed is None:
            problems.append(
                Problem(
                    origin,
                    0,
                    0,
                    (namespace, name),
                    f"value '{raw}' is not a number or a list of numbers such as [0, 0, 0.01]",
                )
            )
            continue
        if any(o.namespace == namespace and o.name == name for o in out):
            problems.append(
                Problem(origin, 0, 0, (namespace, name), f"{namespace}.{name} is set twice")
            )
            continue
        out.append(Override(text, namespace, name, parsed))
    if problems:
        raise SkillFileError(problems)
    return out


def _number_or_vector(value: object) -> float | tuple[float, ...] | None:
    def num(v: object) -> float | None:
        if isinstance(v, int) and not isinstance(v, bool) and v.bit_length() > 1024:
            return None  # beyond any float (math.isfinite would overflow)
        if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v):
            return float(v)
        return None

    if (x := num(value)) is not None:
        return x
    if isinstance(value, list) and value:
        items = [num(v) for v in value]
        if all(i is not None for i in items):
            return tuple(i for i in items if i is not None)
    return None
