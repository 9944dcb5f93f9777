"""The robot: the Panda model, one source (example-robot-data's URDF) for pinocchio and MuJoCo."""

from __future__ import annotations

from .panda import (
    FLANGE_FRAME,
    JOINT_NAMES,
    TIP_FRAME,
    PinocchioPanda,
    build_pinocchio,
    mujoco_panda_spec,
    panda_urdf_text,
)

__all__ = [
    "FLANGE_FRAME",
    "JOINT_NAMES",
    "TIP_FRAME",
    "PinocchioPanda",
    "build_pinocchio",
    "mujoco_panda_spec",
    "panda_urdf_text",
]
