"""A taught group of episodes as the skill file writes it: its primitives' fits, how it presses,
the P1 threshold it uses and P1's guarded approach."""

from __future__ import annotations

from dataclasses import dataclass

from .approach import Guard
from .fit import PrimitiveFit
from .press import Press
from .structure import Group

__all__ = ["GroupPlan"]


@dataclass(frozen=True)
class GroupPlan:
    """``fits``: P1, P2, P3 of ``group``; ``threshold``: P1's force_above threshold [N] (the
    press's, or a template's); ``guard``: P1's guarded approach."""

    group: Group
    fits: list[PrimitiveFit]
    press: Press
    threshold: float
    guard: Guard
