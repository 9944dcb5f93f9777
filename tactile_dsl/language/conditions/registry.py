"""The registry of transition conditions: ``when`` -> class, found in this package.

Every module of the package other than ``base`` and ``registry`` (and private ``_`` ones)
defines one condition and names its class ``CONDITION``; the registry imports them all, in the
order of their module names, so that a new condition is its schema model plus one module here.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

from ...compiled import PrimitiveKind
from ..discovery import discover
from .base import CompilableCondition

__all__ = ["CONDITIONS", "conditions_for"]

CONDITIONS: Mapping[str, type[CompilableCondition]] = MappingProxyType(
    discover(
        __name__.rpartition(".")[0], Path(__file__).parent, "CONDITION", CompilableCondition, "when"
    )
)


def conditions_for(kind: PrimitiveKind) -> tuple[str, ...]:
    """The ``when`` of every condition a primitive of ``kind`` may use, in registry order."""
    return tuple(when for when, cls in CONDITIONS.items() if kind in cls.kinds)
