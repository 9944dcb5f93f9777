"""The simulated scenes as plain data: the one place that names them, their settings, the task
metrics they report and the module that builds each.

MuJoCo-free, so that the schema and the compiler can use it without loading MuJoCo. Everything
else that knows about scenes derives from :data:`SCENES`: the schema's scene names and success
metrics, :data:`METRIC_UNITS`, :data:`SCENE_METRICS`, the summary's outcome (:func:`outcome_of`)
and :func:`tactile_dsl.sim.scenes.base.build_scene`, which imports a scene's builder only when
the scene is built. Adding a scene is one module under :mod:`tactile_dsl.sim.scenes` and one
:class:`SceneEntry` here.

Settings carry their unit in their name; metrics are in SI, the summary may scale them to a
readable unit (its key then says which, e.g. ``lid_angle_deg``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from .errors import TskillError, did_you_mean, number_text

__all__ = [
    "METRICS",
    "METRIC_UNITS",
    "SCENES",
    "SCENE_METRICS",
    "SCENE_NAMES",
    "SCENE_SETTINGS",
    "SUCCESS_METRICS",
    "SceneEntry",
    "SceneSetting",
    "TaskDone",
    "TaskMetric",
    "check_settings",
    "outcome_of",
    "resolve_settings",
]


@dataclass(frozen=True, slots=True)
class SceneSetting:
    """A scene's setting (``--set scene.NAME=VALUE``): its name ends in its unit."""

    name: str
    default: float
    description: str
    low: float = -math.inf  # bounds, lower exclusive when ``low_open``
    high: float = math.inf
    low_open: bool = False

    def check(self, value: float) -> str | None:
        """Why ``value`` is not allowed, or None."""
        if not math.isfinite(value):
            return "must be a finite number"
        if value < self.low or (self.low_open and value <= self.low) or value > self.high:
            lo = "(" if self.low_open else "["
            return f"must lie in {lo}{number_text(self.low)}, {number_text(self.high)}]"
        return None


@dataclass(frozen=True, slots=True)
class TaskMetric:
    """A task-state quantity a scene reports, in SI ``unit``. The run's summary reports it under
    ``outcome_key`` as value × ``outcome_scale`` [``outcome_unit``], rounded to 6 decimals;
    ``success`` says whether a skill's success criterion may be written on it.
    ``true_force``: the metric is the scene's true normal contact force [N] (ground truth
    beside the measured wrench), tracked against f_d in the run's summary."""

    name: str
    unit: str  # SI, as in the recording's task columns and the success criterion
    description: str
    outcome_key: str
    outcome_scale: float = 1.0
    success: bool = False
    outcome_unit: str = ""  # the unit of the outcome key's value; "" when it is ``unit``
    true_force: bool = False

    @property
    def reported_unit(self) -> str:
        """The unit the summary (and a run's progress) shows the metric in."""
        return self.outcome_unit or self.unit


@dataclass(frozen=True, slots=True)
class TaskDone:
    """When the scene's task is done, in its success metric: at least the scene setting
    ``setting`` times ``scale`` (the metric's SI unit per the setting's), or ``value`` where no
    setting says it. ``tskill teach`` writes it as a taught skill's ground-truth check: what
    the demonstration reached is no measure of the task being done."""

    metric: str
    setting: str | None = None
    scale: float = 1.0
    value: float = 0.0

    def at_least(self, settings: Mapping[str, float]) -> float:
        """The metric's least value of a done task, for the scene's ``settings`` (resolved)."""
        return self.value if self.setting is None else settings[self.setting] * self.scale


@dataclass(frozen=True, slots=True)
class SceneEntry:
    """A scene: its settings, its metrics and where its builder lives.

    ``metrics`` are in the order the built scene's ``metric_functions`` report them (the order
    of the recording's task columns); at most one of them is the success metric (none: a skill
    on the scene has no oracle criterion, it succeeds by its primitives). ``builder`` is
    the module defining ``build(tool, settings, task_pose) -> Scene``, imported lazily (it loads
    MuJoCo)."""

    name: str
    settings: tuple[SceneSetting, ...]
    metrics: tuple[TaskMetric, ...]
    builder: str
    done: TaskDone | None = None  # when the task is done (None: the scene does not say)

    @property
    def true_force_metric(self) -> TaskMetric | None:
        """The metric that is the scene's true contact force [N] (None: the scene has none)."""
        return next((m for m in self.metrics if m.true_force), None)

    @property
    def success_metric(self) -> TaskMetric | None:
        """The metric a skill on this scene writes its success criterion on (None: none)."""
        return next((m for m in self.metrics if m.success), None)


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
_UNSCREW = SceneEntry(
    "unscrew",
    (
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
    (
        TaskMetric(
            "screw_turns",
            "turns",
            "turns made in the thread, at most turns_required",
            "screw_turns",
            success=True,
        ),
        TaskMetric(
            "screw_out", "-", "1 once the thread has run out (loose screw), else 0", "screw_out"
        ),
    ),
    "tactile_dsl.sim.scenes.unscrew",
    TaskDone("screw_turns", "turns_required"),  # the thread has run out
)
_LEVER = SceneEntry(
    "lever",
    (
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
    (
        TaskMetric(
            "lid_angle",
            "rad",
            "opening angle of the lid about its hinge",
            "lid_angle_deg",
            180.0 / math.pi,
            success=True,
            outcome_unit="deg",
        ),
    ),
    "tactile_dsl.sim.scenes.lever",
    # open: about 29°, well past the snap fit's few degrees (the shipped lever's check)
    TaskDone("lid_angle", value=0.5),
)
_CUT = SceneEntry(
    "cut",
    (
        *_COMMON,
        SceneSetting(
            "material_threshold_n",
            5.0,
            "normal force above which the blade's whole edge sinks into level material [N]",
            0.0,
            100.0,
            True,
        ),
        SceneSetting(
            "material_damping_ns_m",
            400.0,
            "resistance to sinking in, of the whole edge: it sinks at (F − threshold) / this "
            "[N s/m]",
            1.0,
            100000.0,
            False,
        ),
        SceneSetting(
            "line_length_mm",
            50.0,
            "length of the line to cut, from the task origin along x [mm]",
            5.0,
            200.0,
            False,
        ),
        SceneSetting(
            "segment_pitch_mm",
            2.0,
            "length of the material's segments along the line: the resolution of the depth "
            "along it [mm]",
            1.0,
            10.0,
            False,
        ),
        SceneSetting(
            "required_depth_mm",
            3.0,
            "depth the cut_length metric counts the line cut to [mm]",
            0.0,
            20.0,
            True,
        ),
    ),
    (
        TaskMetric(
            "cut_depth",
            "m",
            "least depth of the cut along the line: the line is cut to this depth everywhere",
            "cut_depth_mm",
            1e3,
            success=True,
            outcome_unit="mm",
        ),
        TaskMetric(
            "cut_length",
            "m",
            "length of the line cut to at least required_depth_mm",
            "cut_length_mm",
            1e3,
            outcome_unit="mm",
        ),
    ),
    "tactile_dsl.sim.scenes.cut",
    TaskDone("cut_depth", "required_depth_mm", 1e-3),  # the line is cut that deep everywhere
)

_SURFACE = SceneEntry(
    "surface",
    (
        *_COMMON,
        SceneSetting(
            "stiffness_n_m",
            10000.0,
            "stiffness of the plate along its normal, the spring it rests on [N/m] (the tool "
            "feels it in series with the contact's own ~4.5e6 N/m: 4 % softer at the top of "
            "the range)",
            100.0,
            2e5,
            False,
        ),
        SceneSetting(
            "damping_ns_m",
            60.0,
            "damping of the plate along its normal [N s/m]",
            0.0,
            1e4,
            False,
        ),
        SceneSetting(
            "friction_coefficient",
            0.5,
            "sliding friction coefficient between the tool and the plate [-]",
            0.0,
            2.0,
            False,
        ),
        SceneSetting("length_mm", 200.0, "the plate's size along x [mm]", 20.0, 400.0, False),
        SceneSetting("width_mm", 200.0, "the plate's size along y [mm]", 20.0, 400.0, False),
    ),
    (
        TaskMetric(
            "contact_force",
            "N",
            "true normal contact force between the tool and the plate (MuJoCo's contacts)",
            "contact_force_n",
            true_force=True,
        ),
        TaskMetric(
            "contact_path",
            "m",
            "path length the tool tip has slid along the plate while touching it",
            "contact_path_mm",
            1e3,
            outcome_unit="mm",
        ),
        TaskMetric(
            "plate_deflection",
            "m",
            "how far the plate is pressed in along its normal",
            "plate_deflection_mm",
            1e3,
            outcome_unit="mm",
        ),
    ),
    "tactile_dsl.sim.scenes.surface",
)

SCENES: Mapping[str, SceneEntry] = MappingProxyType(
    {e.name: e for e in (_UNSCREW, _LEVER, _CUT, _SURFACE)}
)
"""Every scene by name, in the order the schema lists them."""

SCENE_NAMES: tuple[str, ...] = tuple(SCENES)
SCENE_SETTINGS: Mapping[str, tuple[SceneSetting, ...]] = MappingProxyType(
    {name: e.settings for name, e in SCENES.items()}
)
SCENE_METRICS: Mapping[str, str] = MappingProxyType(
    {name: m.name for name, e in SCENES.items() if (m := e.success_metric) is not None}
)
"""Scene -> the metric its skills' success criterion is written on (scenes that have one)."""

SUCCESS_METRICS: tuple[TaskMetric, ...] = tuple(
    m for e in SCENES.values() if (m := e.success_metric) is not None
)
"""The metrics a success criterion may name, in scene order (the schema's enum)."""

METRICS: Mapping[str, TaskMetric] = MappingProxyType(
    {m.name: m for e in SCENES.values() for m in e.metrics}
)
"""Every scene's task metrics by name."""
METRIC_UNITS: Mapping[str, str] = MappingProxyType({n: m.unit for n, m in METRICS.items()})
"""Metric -> its SI unit."""


def outcome_of(metrics: Mapping[str, float]) -> dict[str, float]:
    """The summary's ``outcome``: each task metric under its outcome key, scaled to its unit
    there and rounded to 6 decimals; a name no scene reports is kept as it is, unscaled."""
    out = {}
    for name, value in metrics.items():
        m = METRICS.get(name)
        key, scale = (m.outcome_key, m.outcome_scale) if m is not None else (name, 1.0)
        out[key] = round(value * scale, 6) + 0.0  # + 0.0: no -0.0 in the summary
    return out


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
            problems.append((name, f"{why}, got {number_text(value)}"))
    return problems


def resolve_settings(scene: str, settings: Mapping[str, float]) -> dict[str, float]:
    """Defaults overlaid with ``settings``; raises with every problem (unknown names with the
    valid ones, values out of range)."""
    specs = {s.name: s for s in SCENE_SETTINGS[scene]}
    problems = [f"scene.{n}: {m}" for n, m in check_settings(scene, settings)]
    if problems:
        raise TskillError("\n".join(problems))
    return {**{n: s.default for n, s in specs.items()}, **settings}
