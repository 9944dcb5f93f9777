"""Watching the pylibfranka stand-in from a test."""

from __future__ import annotations

from typing import Any

import pytest


def started_controls(monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    """The stand-in's torque-control sessions, appended as each starts (a session's
    ``_finished`` says whether ``motion_finished`` was sent)."""
    from tactile_dsl.backends import franka_standin

    controls: list[Any] = []
    real_start = franka_standin.Robot.start_torque_control

    def start(self: franka_standin.Robot) -> franka_standin.ActiveControlBase:
        c = real_start(self)
        controls.append(c)
        return c

    monkeypatch.setattr(franka_standin.Robot, "start_torque_control", start)
    return controls
