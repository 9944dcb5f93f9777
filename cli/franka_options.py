"""The options of a Panda's own frames that more than one command takes."""

from __future__ import annotations

import enum

__all__ = ["FrankaWrench", "wrench_sign"]


class FrankaWrench(enum.StrEnum):
    """What a Panda's O_F_ext_hat_K is: the wrench the robot exerts, or the one applied to it."""

    exerted = "exerted"
    on_robot = "on-robot"


def wrench_sign(choice: FrankaWrench | None) -> float:
    """The factor that makes O_F_ext_hat_K the wrench the tool exerts (+1 by default)."""
    return -1.0 if choice is FrankaWrench.on_robot else 1.0
