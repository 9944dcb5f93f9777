"""The registry of transition conditions: ``when`` -> class, found in this package.

Every module of the package other than ``base`` and ``registry`` (and private ``_`` ones)
defines one condition and names its class ``CONDITION``; the registry imports them all, in the
order of their module names, so that a new condition is its schema model plus one module here.
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

from ...compiled import PrimitiveKind
from .base import CompilableCondition

__all__ = ["CONDITIONS", "conditions_for"]

_NOT_CONDITIONS = frozenset({"base", "registry"})


def _discover() -> dict[str, type[CompilableCondition]]:
    found: dict[str, type[CompilableCondition]] = {}
    package = __name__.rpartition(".")[0]
    names = sorted(m.name for m in pkgutil.iter_modules([str(Path(__file__).parent)]))
    for name in names:
        if name in _NOT_CONDITIONS or name.startswith("_"):
            continue
        module = importlib.import_module(f"{package}.{name}")
        cls = getattr(module, "CONDITION", None)
        if not (isinstance(cls, type) and issubclass(cls, CompilableCondition)):
            raise TypeError(f"{module.__name__} defines no CONDITION (a CompilableCondition)")
        if cls.when in found:
            raise TypeError(f"{module.__name__}: a second condition '{cls.when}'")
        found[cls.when] = cls
    return found


CONDITIONS: Mapping[str, type[CompilableCondition]] = MappingProxyType(_discover())


def conditions_for(kind: PrimitiveKind) -> tuple[str, ...]:
    """The ``when`` of every condition a primitive of ``kind`` may use, in registry order."""
    return tuple(when for when, cls in CONDITIONS.items() if kind in cls.kinds)
