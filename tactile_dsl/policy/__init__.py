"""Policies: a primitive's DMP motion and force profile as one look-up (eq. 17's P{ẋ_d, f_d})."""

from __future__ import annotations

from .primitive import PrimitivePolicy

__all__ = ["PrimitivePolicy"]
