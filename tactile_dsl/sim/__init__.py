"""Simulation with MuJoCo: scenes built with MjSpec around the Panda, and contact sensing."""

from __future__ import annotations

from .contact import ContactSensor
from .table import READY_POSE, TableScene, table_scene

__all__ = ["READY_POSE", "ContactSensor", "TableScene", "table_scene"]
