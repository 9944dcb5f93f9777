"""The registry of success criteria: ``kind`` -> class, found in this package.

Every module of the package other than ``base`` and ``registry`` (and private ``_`` ones)
defines one criterion and names its class ``CRITERION``; the registry imports them all, in
the order of their module names, so that a new kind is its schema model plus one module here.
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any

from ..report import Loc
from ..resolve import Resolver
from .base import CompilableCriterion

__all__ = ["CRITERIA", "compile_criterion"]

_NOT_CRITERIA = frozenset({"base", "registry"})


def _discover() -> dict[str, type[CompilableCriterion]]:
    found: dict[str, type[CompilableCriterion]] = {}
    package = __name__.rpartition(".")[0]
    names = sorted(m.name for m in pkgutil.iter_modules([str(Path(__file__).parent)]))
    for name in names:
        if name in _NOT_CRITERIA or name.startswith("_"):
            continue
        module = importlib.import_module(f"{package}.{name}")
        cls = getattr(module, "CRITERION", None)
        if not (isinstance(cls, type) and issubclass(cls, CompilableCriterion)):
            raise TypeError(f"{module.__name__} defines no CRITERION (a CompilableCriterion)")
        if cls.kind in found:
            raise TypeError(f"{module.__name__}: a second criterion '{cls.kind}'")
        found[cls.kind] = cls
    return found


CRITERIA: Mapping[str, type[CompilableCriterion]] = MappingProxyType(_discover())


def compile_criterion(spec: Any, loc: Loc, resolver: Resolver) -> CompilableCriterion:
    """The compiled criterion of ``spec`` (a member of the schema's ``SuccessCriterion``)."""
    return CRITERIA[spec.kind].compile(spec, loc, resolver)
