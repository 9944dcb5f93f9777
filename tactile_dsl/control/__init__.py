"""Control: the force/impedance controller of eqs. (10)–(16)."""

from __future__ import annotations

from .impedance import ControllerInput, ControllerState, ImpedanceController, LimitCounters, shaping

__all__ = ["ControllerInput", "ControllerState", "ImpedanceController", "LimitCounters", "shaping"]
