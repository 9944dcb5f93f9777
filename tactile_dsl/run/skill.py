"""A compiled skill as the loop's commander: the blended policy of Alg. 1, and its summary.

:class:`SkillCommander` adapts the :class:`~tactile_dsl.policy.blending.Blender` to the loop's
:class:`~tactile_dsl.run.loop.Commander`; :func:`run_on_backend` runs a compiled skill on a
backend that has been chosen already and returns its :class:`~tactile_dsl.run.summary.RunSummary`
(written, with the recording and the plot, into the run directory when there is one).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..backends.base import Backend, BackendState
from ..compiled import CompiledSkill, FloatArray, PrimitiveKind
from ..control.impedance import ControllerInput, ImpedanceController
from ..errors import TskillError
from ..panda_limits import CONTROL_PERIOD_S as DT
from ..policy.blending import Blender
from ..robot.panda import build_pinocchio
from ..rundir import RunDirectory
from ..scene_catalog import METRICS, outcome_of
from ..signals import SignalShield
from .loop import LoopLimits, LoopStats, Progress, RunLoop
from .options import RunOptions
from .outputs import keep_outputs, save_summary
from .summary import GroundTruth, PhaseSummary, RunSummary, SensedCriterion
from .tracking import tracking_warning

__all__ = ["RunResult", "SkillCommander", "run_on_backend"]


@dataclass(frozen=True)
class RunResult:
    """A run's summary and its run directory (None when nothing was written)."""

    summary: RunSummary
    out_dir: Path | None

    @property
    def success(self) -> bool:
        return bool(self.summary.success)


class SkillCommander:
    """The blended policy as the loop's commander (see :class:`~tactile_dsl.run.loop.Commander`)."""

    def __init__(self, skill: CompiledSkill, blender: Blender, ctl: ImpedanceController) -> None:
        self.blender = blender
        self._ctl_state = ctl.state
        self._applies = [p.kind is PrimitiveKind.APPLY_FORCE for p in skill.primitives]

    @property
    def index(self) -> int:
        return self.blender.index

    @property
    def activation(self) -> int:
        return len(self.blender.phases)

    @property
    def mu(self) -> int:
        return self.blender.mu

    @property
    def rho(self) -> float:
        return self._ctl_state.rho

    @property
    def label(self) -> str:
        return self.blender.primitive.id

    @property
    def kind(self) -> str:
        return self.blender.primitive.kind.symbol

    @property
    def applying(self) -> bool:
        return self._applies[self.blender.index]

    def start(self, t: float, state: BackendState, quat: FloatArray, inp: ControllerInput) -> None:
        self.blender.start(t, state.ee_position.copy(), quat, state.q)

    def step(
        self,
        t: float,
        state: BackendState,
        quat: FloatArray,
        force: float,
        inp: ControllerInput,
    ) -> bool:
        return self.blender.step(
            t, state.ee_position, quat, state.ee_rotation, inp.q, state.wrench, inp
        )

    def prefetch(self) -> None:
        self.blender.prefetch()

    def fail(self, t: float, reason: str) -> None:
        self.blender.fail(t, reason)


def run_on_backend(
    path: str | Path,
    skill: CompiledSkill,
    backend: Backend,
    options: RunOptions,
    progress: Callable[[Progress], None] | None = None,
) -> RunResult:
    """Run ``skill`` (compiled from ``path``) on ``backend``, which the caller chose (the run
    API's :func:`~tactile_dsl.run.api.open_backend`, or a test's); write the run directory."""
    if options.out_dir is None:
        return _run(path, skill, backend, options, progress)
    with RunDirectory(options.out_dir):  # one run at a time; an earlier run moved aside
        return _run(path, skill, backend, options, progress)


def _run(
    path: str | Path,
    skill: CompiledSkill,
    backend: Backend,
    options: RunOptions,
    progress: Callable[[Progress], None] | None,
) -> RunResult:
    out = options.out_dir
    ctl = ImpedanceController(
        build_pinocchio(skill.tool),
        skill.primitives[0].gains,
        compensate_gravity=not backend.compensates_gravity,
        mode=options.control,
    )
    blender = Blender(
        skill,
        ctl,
        backend.task_position,
        backend.task_quaternion,
        contact_switched_force=options.control == "framework",
    )
    metric_fns = backend.metric_functions()
    check = skill.check
    if check is not None and metric_fns and check.metric not in metric_fns:
        raise TskillError(
            f"the skill's ground-truth check '{check.metric}' is not reported by the "
            f"{backend.describe().get('scene', backend.name)} scene (it reports "
            f"{', '.join(metric_fns)})"
        )
    lim = skill.limits
    crit, state = skill.success, blender.criterion
    # progress shows the sensed criterion, in mm where it is a length (none without one)
    scale, unit = (
        (1.0, "") if crit is None else (1e3, "mm") if crit.unit == "m" else (1.0, crit.unit)
    )
    # the backend's metric that is the scene's true contact force, if it reports one
    true_force = next((n for n in metric_fns if (m := METRICS.get(n)) and m.true_force), "")

    def header() -> dict[str, Any]:
        return {
            "skill": skill.name,
            "skill_file": str(path),
            "source_sha256": skill.source_sha256,
            **backend.describe(),
            "primitives": [p.id for p in skill.primitives],
            "kinds": [p.kind.value for p in skill.primitives],
            "task_frame": {
                "name": skill.task_frame,
                "position": backend.task_position.tolist(),
                "quaternion": backend.task_quaternion.tolist(),
            },
            "frame_of_data": "task",
            "dt": DT,
            "control": options.control,
            "success_criterion": crit.describe() if crit is not None else None,
            "success_metric": check.metric if check is not None else None,
        }

    shield = SignalShield()
    loop = RunLoop(
        backend,
        ctl,
        SkillCommander(skill, blender, ctl),
        LoopLimits(
            max_contact_force=lim.max_contact_force,
            force_name="limits.max_contact_force",
            timeout_s=lim.timeout,
            timeout_reason=f"limits.timeout: the skill ran {lim.timeout:g} s",
            workspace=(lim.workspace_min, lim.workspace_max),
        ),
        header=header,
        out_dir=out,
        progress_value=None if state is None else lambda: state.value,
        target=math.nan if crit is None else crit.target,
        unit=unit,
        scale=scale,
        true_force_name=true_force,
        feedforward=options.feedforward,
        dry_run=options.dry_run,
        progress=progress,
        shield=shield,
    )
    try:
        stats = loop.run()
        blender.finish_phase(stats.sim_time_s)
        summary = _summary(path, skill, backend, blender, options, stats)
        unsaved = save_summary(out, summary)  # before anything else that can fail
    finally:
        shield.release()  # a second signal: acted on now that the summary is written
    # the plot (not of a run refused at its start); any output that failed: RunOutputError
    keep_outputs(out, summary, stats, unsaved, f"plot.{options.plot_format}")
    return RunResult(summary, out)


def _summary(
    path: str | Path,
    skill: CompiledSkill,
    backend: Backend,
    b: Blender,
    options: RunOptions,
    stats: LoopStats,
) -> RunSummary:
    metrics = backend.metrics()
    outcome = outcome_of(metrics)
    success = b.status == "success"  # the sensed verdict, on every backend
    reason = b.reason
    crit, state = skill.success, b.criterion
    criterion = None  # no criterion: success is the primitives completing
    if crit is not None and state is not None:
        value = state.value
        criterion = SensedCriterion(
            kind=crit.kind,
            description=crit.describe(),
            held=state.holds,
            value=round(value, 9) if math.isfinite(value) else None,
            target=crit.target,
            unit=crit.unit,
        )
    truth = None
    check = skill.check
    if check is not None and check.metric in metrics:  # the scene's, never the policy's
        meets = metrics[check.metric] >= check.at_least
        truth = GroundTruth(
            metric=check.metric,
            value=round(metrics[check.metric], 9),
            at_least=check.at_least,
            unit=check.unit,
            meets=meets,
            agrees=meets == success,
        )
    sim_time = stats.sim_time_s
    wall = stats.wall_time_s
    warnings = []
    cf = stats.contact_force
    if cf.steps_over_limit:
        warnings.append(
            f"the contact force exceeded limits.max_contact_force "
            f"({skill.limits.max_contact_force:g} N) for {cf.steps_over_limit} control step(s), "
            f"peaking at {cf.max:.2f} N"
        )
    if (w := tracking_warning(stats.tracking, options.control == "framework")) is not None:
        warnings.append(w)
    return RunSummary(
        skill=skill.name,
        skill_file=str(path),
        backend=backend.describe(),
        # vectors as lists, as the JSON holds them: a summary read back equals the original
        params={k: list(v) if isinstance(v, tuple) else v for k, v in skill.params.items()},
        task_frame={
            "position": [round(v, 6) for v in backend.task_position.tolist()],
            "quaternion": [round(v, 6) for v in backend.task_quaternion.tolist()],
        },
        control=options.control,
        feedforward=options.feedforward,
        dry_run=options.dry_run,
        success=success,
        reason=reason,
        outcome=outcome,
        phases=[
            PhaseSummary(
                id=ph.id,
                kind=ph.kind,
                start_s=round(ph.start_s, 4),
                end_s=round(ph.end_s, 4),
                attempts=ph.attempt,
                outcome=ph.outcome,
                mu=ph.mu,
            )
            for ph in b.phases
        ],
        attempts={p.id: b.attempts[i] for i, p in enumerate(skill.primitives)},
        contact_force_n=stats.contact_force,
        contact_losses=len(b.contact_losses),
        contact_loss_times_s=[round(t, 4) for t in b.contact_losses],
        recoveries=b.recoveries,
        limits=stats.limits,
        sim_time_s=round(sim_time, 4),
        wall_time_s=round(wall, 3),
        real_time_factor=stats.real_time_factor,
        timing=stats.timing,
        motion=stats.motion,
        force_tracking=stats.tracking,
        true_force_tracking=stats.true_tracking,
        warnings=warnings,
        criterion=criterion,
        ground_truth=truth,
    )
