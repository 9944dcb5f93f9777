"""How far off a taught skill may find its workpiece: the task frame it runs in is perceived (a
camera's pose estimate), not measured, so a pose taught in it may lie up to
:data:`PERCEPTION_POSITION_M` plus its distance from the frame's origin times
sin :data:`PERCEPTION_ANGLE_DEG` from where the workpiece really has it.

The values are the realistic plant's ``perception_position_m`` and ``perception_angle_deg``
(:data:`tactile_dsl.plant.PLANT_KNOBS`, with their sources: camera-based pose estimation, 2.4 mm
RMSE, 3.5 mm and 2.1°): a skill taught for that plant is taught for the robot it models.
"""

from __future__ import annotations

import math

__all__ = ["PERCEPTION_ANGLE_DEG", "PERCEPTION_POSITION_M", "perception_margin"]

PERCEPTION_POSITION_M = 0.003  # the perceived task frame's origin is off by up to this [m]
PERCEPTION_ANGLE_DEG = 2.0  # ... and the frame turned by up to this [deg]


def perception_margin(reach_m: float) -> float:
    """How far [m] a point ``reach_m`` [m] from the task frame's origin may be from where the
    perceived frame puts it: the origin's offset, plus the turn's arc at that distance."""
    return PERCEPTION_POSITION_M + abs(reach_m) * math.sin(math.radians(PERCEPTION_ANGLE_DEG))
