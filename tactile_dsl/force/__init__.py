"""Force encoding: the desired force f_d of a primitive (eqs. 8–9) and its fit from a recording."""

from __future__ import annotations

from .profile import ForceFit, PrimitiveForce, fit_virtual_stiffness

__all__ = ["ForceFit", "PrimitiveForce", "fit_virtual_stiffness"]
