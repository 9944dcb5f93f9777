"""The one 1 kHz loop: a commander closed around a backend through the force/impedance law.

Every cycle, on the state the backend returned (joint state, tool-tip pose, contact wrench,
world frame): the task state is read, the commander (the blended policy of a skill, or a
teleoperation operator) writes the controller's input, the guards check the contact force and
the workspace, the law of eqs. (10)–(16) computes τ, the envelope of the motion is updated, a
row is recorded, and τ is written (a simulation steps its physics). The guards, the
statistics and the recording live here only, for every commander and every backend.

Guards end the run through :meth:`Commander.fail` with a reason the summary reports: the
contact force held above the limit for :data:`OVER_LIMIT_STEPS` cycles (a reflex acts on a
filtered estimate: an impact's one-cycle spike is reported, not fatal), the tip outside the
workspace box (task frame), :data:`NONFINITE_ABORT_STEPS` cycles of non-finite controller
inputs, a backend error, the timeout, SIGINT, SIGTERM or SIGHUP (a KeyboardInterrupt, see
:mod:`~tactile_dsl.signals`), and an output that fails (the recording on a full disk or in a
removed directory, reported in :attr:`LoopStats.fault`): the backend is stopped and the
recording closed in every case, with a second signal held back until they are. A failed output
never ends the loop with an exception: the run stops as a guard stops it, and its caller keeps
the summary and says what failed.

No array is allocated per cycle: the state arrays are the backend's (views), the buffers are
made before the first cycle, and the garbage collector is kept out of the loop. The cycle's
arithmetic (the contact force and its statistics, the guards' counts, the tip in the task
frame, the motion's envelope, the recording row's base columns) is compiled
(:mod:`~tactile_dsl.run.native_cycle`), bound to those arrays once: a cycle makes three calls
to it, and the decisions (which guard ends the run, with what reason) stay here.
"""

from __future__ import annotations

import contextlib
import gc
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import mujoco
import numpy as np

from ..backends.base import Backend, BackendError, BackendState
from ..compiled import FloatArray
from ..control.impedance import ControllerInput, ImpedanceController
from ..errors import TskillError
from ..geometry import quat_to_matrix
from ..machine import process_age_s
from ..panda_limits import CONTROL_PERIOD_S as DT
from ..panda_limits import CONTROL_RATE_HZ as RATE_HZ
from ..policy.blending import CONTACT_FORCE_N
from ..recording import BASE_COLUMNS, RECORDING_NAME, RecordingWriteError, RecordingWriter
from ..signals import SignalShield, signal_name
from ..writing import os_reason
from . import native_cycle as nc
from .rows import RowWriter
from .summary import ContactForce, LimitCounts, LoopTiming, MotionEnvelope
from .tracking import ForceTracking, TrackingAccumulator

__all__ = [
    "CONTACT_FORCE_N",
    "NONFINITE_ABORT_STEPS",
    "OVER_LIMIT_STEPS",
    "Commander",
    "LoopLimits",
    "LoopStats",
    "OutputFault",
    "Progress",
    "RunLoop",
    "loop_timing",
]

OVER_LIMIT_STEPS = 5  # cycles the contact force may stay above its limit
NONFINITE_ABORT_STEPS = 10  # cycles of non-finite controller inputs that end the run
PROGRESS_EVERY = 50  # cycles between progress reports


class Commander(Protocol):
    """What the loop drives: it writes the controller's input (x_d, R_d, v_d, f_d, the
    posture) every cycle. ``index``, ``mu`` and ``rho`` are recorded in each row (the active
    primitive or command, the blending weight, ρ_frc); ``label`` and ``kind`` name the active
    primitive for progress reports; ``applying`` is True while it applies force (P2), for the
    contact-force statistics; ``activation`` changes with every activation of a primitive (or
    command), even of the same one again, for the force-tracking window."""

    @property
    def index(self) -> int: ...
    @property
    def mu(self) -> int: ...
    @property
    def rho(self) -> float: ...
    @property
    def label(self) -> str: ...
    @property
    def kind(self) -> str: ...
    @property
    def applying(self) -> bool: ...
    @property
    def activation(self) -> int: ...

    def start(self, t: float, state: BackendState, quat: FloatArray, inp: ControllerInput) -> None:
        """Begin at time ``t`` [s] from ``state``; ``quat`` (4,) the tip's world orientation."""

    def step(
        self,
        t: float,
        state: BackendState,
        quat: FloatArray,
        force: float,
        inp: ControllerInput,
    ) -> bool:
        """Write this cycle's command into ``inp``; ``force`` the contact force [N]. False: it
        has ended (its own verdict is kept by the commander)."""

    def prefetch(self) -> None:
        """Once the command is sent and before the next state is read (a robot's idle part of
        the cycle): work the next cycles need done ahead (the motion tables' next rows), out
        of the time from a state to its command."""

    def fail(self, t: float, reason: str) -> None:
        """End from outside (a guard, the timeout, an interruption) at ``t`` [s]."""


@dataclass(frozen=True)
class LoopLimits:
    """The guards' limits: the contact force [N] (``force_name`` is how a message names it),
    the run's length [s] (``timeout_reason`` what the summary then says), the workspace box in
    the task frame [m] (None: unchecked)."""

    max_contact_force: float
    force_name: str
    timeout_s: float
    timeout_reason: str
    workspace: tuple[FloatArray, FloatArray] | None = None


@dataclass(frozen=True)
class Progress:
    """A progress report, every :data:`PROGRESS_EVERY` cycles: sim time ``t`` [s] of
    ``timeout_s``, the active primitive, μ, the contact force [N], the task metric against its
    target (``metric`` and ``target`` in the metric's reported unit ``unit``)."""

    t: float
    primitive: str
    kind: str
    mu: int
    force_n: float
    metric: float
    target: float
    unit: str
    timeout_s: float


@dataclass(frozen=True)
class OutputFault:
    """An output that failed while the loop ran: ``message`` names the path and the system's
    reason; ``at_s`` the sim time the run was stopped at [s] (``stopped_run`` False: the run
    had ended, the fault came with the recording's last rows); ``recording`` whether it was
    the recording, which then holds its first ``rows_kept`` rows, each complete."""

    message: str
    at_s: float
    stopped_run: bool
    recording: bool
    rows_kept: int


@dataclass(frozen=True)
class LoopStats:
    """What the loop measured: the cycles run (each one recorded), wall time [s], the contact
    force, the in-contact mean [N], the limits' counters, the loop's timing, the envelope and
    P2's force tracking (None: no apply-force activation long enough), of the measured force
    and of the scene's true one (``true_tracking``; None also where the backend reports none)."""

    steps: int
    wall_time_s: float
    contact_force: ContactForce
    mean_in_contact_n: float
    limits: LimitCounts
    timing: LoopTiming
    motion: MotionEnvelope
    fault: OutputFault | None = None
    tracking: ForceTracking | None = None
    true_tracking: ForceTracking | None = None

    @property
    def sim_time_s(self) -> float:
        return self.steps / RATE_HZ

    @property
    def real_time_factor(self) -> float | None:
        return round(self.sim_time_s / self.wall_time_s, 2) if self.wall_time_s > 0 else None


def _no_metric() -> float:
    """A task state nothing measures (a robot alone): the criterion cannot be checked."""
    return math.nan


class RunLoop:
    """One run of ``commander`` on ``backend`` through ``ctl``.

    ``header``: the recording's header, built after ``connect`` (a backend may describe what
    it found there); ``out_dir``: where ``recording.tsrec`` goes (None: nothing recorded);
    ``progress_value``: what progress reports show against ``target`` (a skill's sensed
    criterion's progress; None: nothing, NaN), read only when a report is made; ``unit``: the
    unit reports show it in (``scale`` from SI to that unit);
    ``true_force_name``: the backend's metric that is the true normal contact force [N] (the
    scene's ground truth), tracked against |f_d| beside the measured force ("" or a metric the
    backend does not report: not tracked);
    ``feedforward``: f_d's feed-forward term; ``dry_run``: every command sent is zero torque;
    ``shield``: held from the loop's end (signals wait while the robot is stopped and the
    recording closed), released by the caller once its summary is written (None: the loop
    releases its own before it returns).
    """

    def __init__(
        self,
        backend: Backend,
        ctl: ImpedanceController,
        commander: Commander,
        limits: LoopLimits,
        *,
        header: Callable[[], dict[str, Any]] | None = None,
        out_dir: Path | None = None,
        progress_value: Callable[[], float] | None = None,
        target: float = math.nan,
        unit: str = "",
        scale: float = 1.0,
        true_force_name: str = "",
        feedforward: bool = True,
        dry_run: bool = False,
        progress: Callable[[Progress], None] | None = None,
        shield: SignalShield | None = None,
    ) -> None:
        self.backend, self.ctl, self.commander, self.limits = backend, ctl, commander, limits
        self.header, self.out_dir = header, out_dir
        self.target, self.unit, self.scale = target, unit, scale
        self.progress_value = progress_value
        self.true_force_name = true_force_name
        self.feedforward, self.dry_run, self.progress = feedforward, dry_run, progress
        self.metric_fns = backend.metric_functions()
        self.shield = shield

    def run(self) -> LoopStats:
        backend, ctl, cmd, lim = self.backend, self.ctl, self.commander, self.limits
        shield = self.shield or SignalShield()
        # connect and configure, no control yet (a refusal leaves no files behind); all that is
        # slow happens before start(), whose state the first command must follow within 1 ms
        state = backend.connect()
        writer = None
        try:  # set-up: whatever ends it (a refusal, a signal) stops the backend it connected
            dynamics = backend.dynamics()  # the robot's own model, where it offers one and is asked
            if dynamics is not None:
                ctl.use_dynamics(dynamics)
            if self.out_dir is not None:
                task_cols = [f"task.{k}" for k in self.metric_fns]
                header = self.header() if self.header is not None else {}
                writer = RecordingWriter(
                    self.out_dir / RECORDING_NAME, header, [*BASE_COLUMNS, *task_cols]
                )
            # the joint state and wrench are read straight from the backend's arrays (views)
            inp = ControllerInput(q=state.q, dq=state.dq, f_ext=state.wrench)
            inp.q_posture[:] = state.q
            inp.feedforward = self.feedforward
            wrench = state.wrench
            quat = np.zeros(4)
            rot_flat = state.ee_rotation.reshape(-1)  # a view
            rt = quat_to_matrix(backend.task_quaternion)
            tp = backend.task_position
            progress_fn = self.progress_value or _no_metric
            mujoco.mju_mat2Quat(quat, rot_flat)
            cmd.start(0.0, state, quat, inp)
            ctl.reset(backend.hold_torque())  # the rate limit starts from holding the arm
            n_max = int(lim.timeout_s / DT)
            force_limit = lim.max_contact_force
            box = lim.workspace
            # the cycle's arithmetic (compiled), bound to the state's arrays, the law's twist,
            # f_d, the orientation buffer and the recording's row; its statistics in `tally`
            tally = np.zeros(nc.T_SIZE)
            tally[nc.T_Q_MIN : nc.T_Q_MIN + 7] = state.q
            tally[nc.T_Q_MAX : nc.T_Q_MAX + 7] = state.q
            local = tally[nc.T_LOCAL : nc.T_LOCAL + 3]  # the tip in the task frame [m]
            cycle = nc.Cycle(
                tally,
                state.ee_position,
                wrench,
                state.q,
                state.dq,
                ctl.state.twist,
                inp.f_d,
                quat,
                writer.row if writer is not None else np.zeros(0),
                np.asarray(tp, float),
                np.asarray(backend.task_quaternion, float),
                rt,
                np.full(3, -math.inf) if box is None else np.asarray(box[0], float),
                np.full(3, math.inf) if box is None else np.asarray(box[1], float),
                force_limit,
                CONTACT_FORCE_N,
                OVER_LIMIT_STEPS,
            )
            metrics = [*self.metric_fns.values()]
            rows = None if writer is None else RowWriter(writer, cycle, metrics)
            compute_ns = np.zeros(max(n_max, 1), dtype=np.int64)  # read returned -> command sent
            ctl_state = ctl.state
            tracking = TrackingAccumulator()
            # the true force's tracking: the scene's normal contact force against |f_d| (f_d
            # along the surface's normal, as a press's is)
            true_fn = self.metric_fns.get(self.true_force_name)
            true_tracking = TrackingAccumulator() if true_fn is not None else None
            zero = np.zeros(7)
            dry_run = self.dry_run
            progress = self.progress
            perf = time.perf_counter_ns
            if writer is not None:  # its start would share the machine with the first cycles
                writer.wait_ready()
            started_s = process_age_s()  # the start-up a user waits through, before the loop
            wall0 = time.perf_counter()
            steps = 0
        except BaseException as exc:
            backend.stop()
            if writer is not None:
                with contextlib.suppress(RecordingWriteError):
                    writer.close()
            if isinstance(exc, RecordingWriteError):
                raise TskillError(f"{exc}; the run did not start: the robot did not move") from None
            raise
        fault: TskillError | None = None
        stopped_run = True
        gc.collect()
        gc_was = gc.isenabled()
        gc.disable()  # no collector pause inside the 1 kHz loop
        try:
            state = backend.start()
            for k in range(n_max):
                t0 = perf()
                t = k / RATE_HZ  # k / 1000, not k * 1e-3: times read back as 31.298 s
                mujoco.mju_mat2Quat(quat, rot_flat)
                force = cycle.pre()
                if not cmd.step(t, state, quat, force, inp):
                    break
                applying = cmd.applying
                verdict = cycle.guard(bool(applying))  # a commander's truthy value, as a bool
                if verdict == nc.GUARD_FORCE:
                    cmd.fail(
                        t,
                        f"the contact force stayed above {lim.force_name} ({force_limit:g} N) "
                        f"for {OVER_LIMIT_STEPS} ms: {force:.1f} N",
                    )
                    break
                if verdict == nc.GUARD_WORKSPACE:
                    cmd.fail(
                        t, f"the tool tip left limits.workspace at {np.round(local, 4).tolist()} m"
                    )
                    break
                tau = ctl.step(inp)
                if ctl.consecutive_nonfinite >= NONFINITE_ABORT_STEPS:
                    cmd.fail(
                        t,
                        f"the controller's inputs were not finite for "
                        f"{ctl.consecutive_nonfinite} steps in a row",
                    )
                    break
                index = cmd.index
                fd_norm = cycle.post(ctl.dynamics.J)
                tracking.step(
                    cmd.activation, applying, -ctl_state.force_error, fd_norm, ctl_state.rho
                )
                if true_tracking is not None and true_fn is not None:
                    true_error = float(true_fn()) - fd_norm if applying else 0.0
                    true_tracking.step(cmd.activation, applying, true_error, fd_norm, ctl_state.rho)
                if rows is not None:
                    rows.write(t, inp.x_d, tau, index, cmd.mu, cmd.rho)
                compute_ns[k] = perf() - t0
                try:
                    backend.write(zero if dry_run else tau)
                    steps += 1
                    cmd.prefetch()
                    state = backend.read()
                except BackendError as exc:
                    cmd.fail(t, str(exc))
                    break
                if progress is not None and k % PROGRESS_EVERY == 0:
                    progress(
                        Progress(
                            t,
                            cmd.label,
                            cmd.kind,
                            cmd.mu,
                            force,
                            float(progress_fn()) * self.scale,
                            self.target * self.scale,
                            self.unit,
                            lim.timeout_s,
                        )
                    )
            else:
                cmd.fail(n_max * DT, lim.timeout_reason)
        except KeyboardInterrupt as exc:  # SIGINT, SIGTERM, SIGHUP: the robot stopped cleanly
            shield.hold()
            cmd.fail(steps / RATE_HZ, f"interrupted ({signal_name(exc)}): the robot was stopped")
        except BackendError as exc:  # e.g. the robot refused to start torque control
            cmd.fail(steps / RATE_HZ, str(exc))
        except RecordingWriteError as exc:  # a full disk, its directory removed: a clean stop
            fault = exc
            cmd.fail(steps / RATE_HZ, f"{exc}; the run was stopped, the robot stopped")
        except OSError as exc:  # other I/O of the cycle (the progress report's terminal)
            where = f"{exc.filename}" if exc.filename else "the run's I/O failed"
            fault = TskillError(f"{where}: {os_reason(exc)}")
            cmd.fail(steps / RATE_HZ, f"{fault}; the run was stopped, the robot stopped")
        finally:
            shield.hold()  # a second signal waits: the robot is stopped, the recording closed
            if gc_was:
                gc.enable()
            backend.stop()
            if writer is not None:
                try:
                    writer.close()
                except RecordingWriteError as exc:  # its last rows, after the run had ended
                    fault, stopped_run = exc, False
            if self.shield is None:  # its own: released however the loop ended (a bug too)
                shield.release()
        wall = time.perf_counter() - wall0
        n_apply = int(tally[nc.T_N_APPLY])
        sum_apply, sq_apply = float(tally[nc.T_SUM_APPLY]), float(tally[nc.T_SQ_APPLY])
        n_contact, sum_contact = int(tally[nc.T_N_CONTACT]), float(tally[nc.T_SUM_CONTACT])
        mean = sum_apply / n_apply if n_apply else 0.0
        std = math.sqrt(max(sq_apply / n_apply - mean * mean, 0.0)) if n_apply else 0.0
        c = ctl.counters
        output_fault = None
        if fault is not None:
            output_fault = OutputFault(
                message=str(fault),
                at_s=steps / RATE_HZ,
                stopped_run=stopped_run,
                recording=isinstance(fault, RecordingWriteError),
                rows_kept=writer.rows_kept if writer is not None else 0,
            )
        return LoopStats(
            steps=steps,
            wall_time_s=wall,
            contact_force=ContactForce(
                round(mean, 4),
                round(std, 4),
                round(float(tally[nc.T_MAX_FORCE]), 4),
                steps_over_limit=int(tally[nc.T_N_OVER]),
            ),
            mean_in_contact_n=round(sum_contact / n_contact, 4) if n_contact else 0.0,
            limits=LimitCounts(
                torque_clipped_steps=c.torque_clipped_steps,
                torque_rate_clipped_steps=c.torque_rate_clipped_steps,
                max_torque_rate_demanded_nm_s=round(c.max_torque_step_demanded / DT, 1),
                max_torque_ratio=round(c.max_torque_ratio, 4),
                nonfinite_steps=c.nonfinite_steps,
            ),
            timing=loop_timing(compute_ns[: max(steps, 1)], started_s),
            motion=MotionEnvelope(
                q_min_rad=_rounded(tally, nc.T_Q_MIN),
                q_max_rad=_rounded(tally, nc.T_Q_MAX),
                dq_abs_max_rad_s=_rounded(tally, nc.T_DQ_MAX),
                tip_speed_max_m_s=round(float(tally[nc.T_SPEED_MAX]), 5),
                tip_angular_speed_max_rad_s=round(float(tally[nc.T_ANGULAR_MAX]), 5),
                tau_ext_abs_max_nm=_rounded(tally, nc.T_TAU_EXT_MAX),
                contact_moment_max_nm=round(float(tally[nc.T_MOMENT_MAX]), 5),
            ),
            fault=output_fault,
            tracking=tracking.result(),
            true_tracking=true_tracking.result() if true_tracking is not None else None,
        )


def _rounded(tally: FloatArray, at: int) -> list[float]:
    """The tally's seven values from ``at``, to 5 decimals (the summary's joint envelope)."""
    return [round(v, 5) for v in tally[at : at + 7].tolist()]


def loop_timing(ns: np.ndarray, start_to_loop_s: float | None = None) -> LoopTiming:
    """The compute times per cycle ``ns`` [ns] as the summary reports them [µs], with the
    process's age when the loop began [s]."""
    us = ns / 1e3
    return LoopTiming(
        compute_p50_us=round(float(np.percentile(us, 50)), 2),
        compute_p99_us=round(float(np.percentile(us, 99)), 2),
        compute_p999_us=round(float(np.percentile(us, 99.9)), 2),
        compute_max_us=round(float(us.max()), 2),
        cycles_over_1ms=int((us > 1000.0).sum()),
        cycles=len(us),
        start_to_loop_s=None if start_to_loop_s is None else round(start_to_loop_s, 3),
    )
