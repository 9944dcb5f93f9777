"""Finding the variants of a package: each of its modules (other than ``base``, ``registry`` and
private ``_`` ones) defines one variant class under an agreed name, keyed by a class attribute.
The transition conditions and the success criteria are registries of this kind, so that a new
variant is its schema model plus one module in its package."""

from __future__ import annotations

import importlib
import pkgutil
from pathlib import Path
from typing import Any

__all__ = ["discover"]

_NOT_VARIANTS = frozenset({"base", "registry"})


def discover(package: str, directory: Path, attr: str, base: Any, key: str) -> dict[str, Any]:
    """The classes named ``attr`` in the modules of ``package`` (in ``directory``), each a
    subclass of ``base`` (an abstract class, hence typed Any: the caller's annotation types the
    result), keyed by their ``key`` attribute, in the order of their module names; raises
    TypeError for a module without one or a key defined twice."""
    found: dict[str, Any] = {}
    names = sorted(m.name for m in pkgutil.iter_modules([str(directory)]))
    for name in names:
        if name in _NOT_VARIANTS or name.startswith("_"):
            continue
        module = importlib.import_module(f"{package}.{name}")
        cls = getattr(module, attr, None)
        if not (isinstance(cls, type) and issubclass(cls, base)):
            raise TypeError(f"{module.__name__} defines no {attr} (a {base.__name__})")
        value = getattr(cls, key)
        if value in found:
            raise TypeError(f"{module.__name__}: a second {attr.lower()} '{value}'")
        found[value] = cls
    return found
