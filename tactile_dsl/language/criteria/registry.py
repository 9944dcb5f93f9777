"""The registry of success criteria: ``kind`` -> class, found in this package.

Every module of the package other than ``base`` and ``registry`` (and private ``_`` ones)
defines one criterion and names its class ``CRITERION``; the registry imports them all, in
the order of their module names, so that a new kind is its schema model plus one module here.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any

from ..discovery import discover
from ..report import Loc
from ..resolve import Resolver
from .base import CompilableCriterion

__all__ = ["CRITERIA", "compile_criterion"]

CRITERIA: Mapping[str, type[CompilableCriterion]] = MappingProxyType(
    discover(
        __name__.rpartition(".")[0], Path(__file__).parent, "CRITERION", CompilableCriterion, "kind"
    )
)


def compile_criterion(spec: Any, loc: Loc, resolver: Resolver) -> CompilableCriterion:
    """The compiled criterion of ``spec`` (a member of the schema's ``SuccessCriterion``)."""
    return CRITERIA[spec.kind].compile(spec, loc, resolver)
