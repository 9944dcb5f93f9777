"""A run's result as typed objects; their ``to_dict()`` is ``summary.json``.

:class:`RunSummary` is what ``tskill run`` reports (and what the run API returns to a worker);
:class:`RecordSummary` what ``tskill record`` reports. Both are built from the loop's
:class:`~tactile_dsl.run.loop.LoopStats`; numbers are rounded as they are written (forces to
1e-4 N, times to 0.1 ms, poses to 1e-6), so that two runs compare equal when their physics does.
Units: SI, named in the keys (``_s``, ``_n``, ``_nm``, ``_rad``, ``_us``).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from ..writing import write_whole
from .tracking import ForceTracking

__all__ = [
    "ContactForce",
    "ForceTracking",
    "GroundTruth",
    "LimitCounts",
    "LoopTiming",
    "MotionEnvelope",
    "PhaseSummary",
    "RecordSummary",
    "RunSummary",
    "SensedCriterion",
    "write_summary",
]


@dataclass(frozen=True)
class PhaseSummary:
    """One activation of a primitive: its id and kind, when it ran [s], which attempt it was,
    the transition that ended it (``arrived``, ``contact_lost``, ..., ``aborted``) and μ."""

    id: str
    kind: str
    start_s: float
    end_s: float
    attempts: int
    outcome: str
    mu: int


@dataclass(frozen=True)
class ContactForce:
    """The contact force's magnitude [N]: mean and spread over the apply-force primitives'
    steps, its largest value over the run, and the control steps it spent above the run's
    contact-force limit (the guard ends a run only when the force stays above it for several
    steps in a row, so a touch-down's peak is counted here, not stopped). A summary written
    before the count was kept reads back as 0."""

    mean_apply: float
    std_apply: float
    max: float
    steps_over_limit: int = 0


@dataclass(frozen=True)
class LimitCounts:
    """How often the controller's limits acted: steps with τ clipped to τ_max, steps whose
    torque rate was limited, the largest rate the law asked for [Nm/s], the largest |τ|/τ_max,
    steps with non-finite inputs."""

    torque_clipped_steps: int
    torque_rate_clipped_steps: int
    max_torque_rate_demanded_nm_s: float
    max_torque_ratio: float
    nonfinite_steps: int


@dataclass(frozen=True)
class LoopTiming:
    """The loop's compute time per cycle (state read -> command sent) [µs], and how long the
    process took to reach it."""

    compute_p50_us: float
    compute_p99_us: float
    compute_p999_us: float
    compute_max_us: float
    cycles_over_1ms: int
    cycles: int
    start_to_loop_s: float | None = None  # the process's age when the loop began [s]
    # (to the OS's 10 ms tick; None where the OS does not say, and in older summaries)


@dataclass(frozen=True)
class MotionEnvelope:
    """The motion's extremes, for the limits' margins: joint range [rad], joint speed [rad/s],
    tool speed [m/s, rad/s], external torque on each joint |Jᵀ w| [Nm], contact moment [Nm]."""

    q_min_rad: list[float]
    q_max_rad: list[float]
    dq_abs_max_rad_s: list[float]
    tip_speed_max_m_s: float
    tip_angular_speed_max_rad_s: float
    tau_ext_abs_max_nm: list[float]
    contact_moment_max_nm: float


@dataclass(frozen=True)
class SensedCriterion:
    """The skill's success criterion as the robot sensed it: its ``kind``, its description,
    whether it ``held`` and its progress ``value`` against its ``target`` [``unit``] (None
    where it never started, e.g. no contact for a count from the first contact)."""

    kind: str
    description: str
    held: bool
    value: float | None
    target: float
    unit: str


@dataclass(frozen=True)
class GroundTruth:
    """The simulation's check of the sensing: the scene's ``metric`` at the end of the run
    [``unit``, SI] against ``at_least``, whether it ``meets`` it, and whether that ``agrees``
    with the sensed verdict."""

    metric: str
    value: float
    at_least: float
    unit: str
    meets: bool
    agrees: bool


@dataclass(frozen=True)
class RunSummary:
    """A skill's run. ``backend``: the backend's description (its ``backend`` name, and its
    ``scene`` and ``settings`` or its robot's address and options), written at the top level of
    the JSON. ``success`` is the sensed verdict (``criterion``), on every backend;
    ``ground_truth`` the scene's check of it where the backend can read the scene (the
    simulation, the robot's stand-in; None on a robot, or without a check).
    ``warnings``: what the run did that it should not have (the contact force above its
    limit, P2's force tracked worse than
    :data:`~tactile_dsl.run.tracking.WARN_RMS_PERCENT`); a success with warnings is not a
    plain success (``tskill run`` exits 4).
    ``force_tracking``: P2's steady-state force tracking (None: no P2 long enough), of the
    measured force (the controller's f_ext); ``true_force_tracking``: the same statistics over
    the same steps of the scene's true normal contact force (its ``true_force`` metric, e.g.
    the surface's ``contact_force``), None where the backend reports none (a robot, a scene
    without one). Under an imperfect plant the two differ by the wrench estimate's bias and
    noise. All three read back from a summary written before they were kept as empty and
    None.
    ``control``: the law it ran with, ``framework`` or ``impedance`` (the seed's Fig. 5
    baseline); a summary written before it was recorded reads back as ``framework``."""

    skill: str
    skill_file: str
    backend: Mapping[str, Any]
    params: Mapping[str, Any]
    task_frame: Mapping[str, list[float]]  # where the policy was told the workpiece is (world)
    control: str
    feedforward: bool
    dry_run: bool
    success: bool | None
    reason: str
    outcome: Mapping[str, float]
    phases: list[PhaseSummary]
    attempts: Mapping[str, int]
    contact_force_n: ContactForce
    contact_losses: int
    contact_loss_times_s: list[float]
    recoveries: int
    limits: LimitCounts
    sim_time_s: float
    wall_time_s: float
    real_time_factor: float | None
    timing: LoopTiming
    motion: MotionEnvelope
    force_tracking: ForceTracking | None = None
    true_force_tracking: ForceTracking | None = None
    warnings: list[str] = field(default_factory=list)
    criterion: SensedCriterion | None = None
    ground_truth: GroundTruth | None = None

    def to_dict(self) -> dict[str, Any]:
        """``summary.json``'s content, its keys in their documented order."""
        d = asdict(self)
        backend = d.pop("backend")
        out = {"skill": d.pop("skill"), "skill_file": d.pop("skill_file"), **backend}
        out.update(d)
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> RunSummary:
        """The inverse of :meth:`to_dict` (a summary read back from its JSON)."""
        fields = set(cls.__dataclass_fields__)
        rest = {k: v for k, v in d.items() if k in fields}
        # the backend's description: its name under "backend", and its keys no field has
        backend = {k: v for k, v in d.items() if k == "backend" or k not in fields}
        return cls(
            **{
                **rest,
                "backend": backend,
                "control": d.get("control", "framework"),
                "phases": [PhaseSummary(**p) for p in d["phases"]],
                "contact_force_n": ContactForce(**d["contact_force_n"]),
                "limits": LimitCounts(**d["limits"]),
                "timing": LoopTiming(**d["timing"]),
                "motion": MotionEnvelope(**d["motion"]),
                "force_tracking": ForceTracking(**d["force_tracking"])
                if d.get("force_tracking")
                else None,
                "true_force_tracking": ForceTracking(**d["true_force_tracking"])
                if d.get("true_force_tracking")
                else None,
                "warnings": list(d.get("warnings", [])),
                "criterion": SensedCriterion(**d["criterion"]) if d.get("criterion") else None,
                "ground_truth": GroundTruth(**d["ground_truth"]) if d.get("ground_truth") else None,
            }
        )


@dataclass(frozen=True)
class RecordSummary:
    """A teleoperated demonstration (``tskill record``): ``completed`` False with the
    ``reason`` when it stopped before its operator finished; the contact force's mean while in
    contact (over 1 N) and its largest value [N]."""

    operator: str
    backend: str
    scene: str
    settings: Mapping[str, float]
    completed: bool
    reason: str
    outcome: Mapping[str, float]
    contact_force_n: Mapping[str, float]
    limits: Mapping[str, float]
    sim_time_s: float
    wall_time_s: float
    real_time_factor: float | None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def write_summary(out_dir: Path, summary: RunSummary | RecordSummary) -> Path:
    """Write ``out_dir/summary.json`` whole (a full disk leaves no torn file); raises
    :class:`~tactile_dsl.errors.TskillError` naming the path and the system's reason."""
    path = out_dir / "summary.json"
    write_whole(path, json.dumps(summary.to_dict(), indent=2) + "\n", "summary")
    return path
