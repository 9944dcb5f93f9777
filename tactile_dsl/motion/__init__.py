"""Motion encoding: DMPs (eqs. 3–7, Ude et al. 2014 for orientation) and their look-up tables."""

from __future__ import annotations

from .dmp import DmpConstants, PositionDmp, QuaternionDmp, unit_rollout
from .trajectory import MotionSample, PrimitiveMotion

__all__ = [
    "DmpConstants",
    "MotionSample",
    "PositionDmp",
    "PrimitiveMotion",
    "QuaternionDmp",
    "unit_rollout",
]
