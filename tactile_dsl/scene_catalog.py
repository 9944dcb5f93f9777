"""The simulated scenes' settings and task metrics, as plain data.

Kept apart from the MuJoCo scenes (:mod:`tactile_dsl.sim.scenes`) so that the compiler can check
a skill's ``simulation`` section without loading MuJoCo. Settings carry their unit in their
name; :data:`SCENE_METRICS` names the task-state quantity each scene reports (in SI).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from .errors import TskillError, did_you_mean

__all__ = ["SCENE_METRICS", "SCENE_SETTINGS", "SceneSetting", "check_settings", "resolve_settings"]

SCENE_METRICS: Mapping[str, str] = {
    "unscrew": "screw_turns",
    "lever": "lid_angle",
    "cut": "cut_depth",
}


@dataclass(frozen=True, slots=True)
class SceneSetting:
    name: str
    default: float
    description: str
    low: float = -math.inf  # bounds, lower exclusive when ``low_open``
    high: float = math.inf
    low_open: bool = False

    def check(self, value: float) -> str | None:
        if not math.isfinite(value):
            return "must be a finite number"
        if value < self.low or (self.low_open and value <= self.low) or value > self.high:
            lo = "(" if self.low_open else "["
            return f"must lie in {lo}{self.low:g}, {self.high:g}]"
        return None


_COMMON = (
    SceneSetting(
        "inclination_deg",
        0.0,
        "tilt of the workpiece about the world y axis [deg]",
        0.0,
        45.0,
        False,
    ),
    SceneSetting(
        "friction_scale", 1.0, "multiplies the tool–workpiece friction [-]", 0.0, 10.0, True
    ),
)
SCENE_SETTINGS: Mapping[str, tuple[SceneSetting, ...]] = {
    "unscrew": (
        *_COMMON,
        SceneSetting("pitch_mm", 0.5, "thread pitch: rise per turn [mm]", 0.05, 5.0, False),
        SceneSetting(
            "turns_required",
            3.0,
            "turns until the screw is out of its thread [turns]",
            0.1,
            20.0,
            False,
        ),
        SceneSetting(
            "breakaway_torque_nm", 0.03, "dry friction holding the screw [Nm]", 0.0, 1.0, True
        ),
        SceneSetting(
            "torsional_friction_m",
            0.01,
            "bit–head torsional friction coefficient [m]",
            0.0,
            0.1,
            True,
        ),
    ),
    "lever": (
        *_COMMON,
        SceneSetting(
            "snap_torque_nm",
            0.2,
            "torque the snap fit holds the lid shut with [Nm]",
            0.0,
            2.0,
            False,
        ),
        SceneSetting(
            "snap_angle_deg",
            4.0,
            "opening angle at which the snap fit gives [deg]",
            0.5,
            30.0,
            False,
        ),
        SceneSetting(
            "hinge_friction_nm", 0.01, "dry friction of the lid's hinge [Nm]", 0.0, 1.0, False
        ),
    ),
    "cut": (
        *_COMMON,
        SceneSetting(
            "material_threshold_n",
            5.0,
            "normal force above which the blade sinks in [N]",
            0.0,
            100.0,
            True,
        ),
        SceneSetting(
            "material_damping_ns_m",
            1100.0,
            "resistance to sinking in [N s/m]",
            1.0,
            100000.0,
            False,
        ),
        SceneSetting(
            "drag_n_per_mm", 1.5, "drag along the cut per mm of depth [N/mm]", 0.0, 20.0, False
        ),
    ),
}


def check_settings(scene: str, settings: Mapping[str, float]) -> list[tuple[str, str]]:
    """Problems of ``settings`` for ``scene``: (setting name, message) pairs."""
    specs = {s.name: s for s in SCENE_SETTINGS[scene]}
    problems: list[tuple[str, str]] = []
    for name, value in settings.items():
        if name not in specs:
            problems.append(
                (name, f"the {scene} scene has no setting '{name}'; {did_you_mean(name, specs)}")
            )
        elif (why := specs[name].check(float(value))) is not None:
            problems.append((name, f"{why}, got {value:g}"))
    return problems


def resolve_settings(scene: str, settings: Mapping[str, float]) -> dict[str, float]:
    """Defaults overlaid with ``settings``; raises with every problem (unknown names with the
    valid ones, values out of range)."""
    specs = {s.name: s for s in SCENE_SETTINGS[scene]}
    problems = [f"scene.{n}: {m}" for n, m in check_settings(scene, settings)]
    if problems:
        raise TskillError("\n".join(problems))
    return {**{n: s.default for n, s in specs.items()}, **settings}
