"""Running a skill: the compiled policy, blended (Alg. 1), closed around a backend at 1 kHz.

The only place that picks a concrete backend. Today that is the MuJoCo scene named by the
skill's ``simulation`` section. The loop, every 1 ms: the scene's own physics and disturbances,
sensing (joint state, tool-tip pose, contact wrench, task state), the blending step (which
writes the active primitive's x_d, f_d into the controller's input), the force/impedance law,
one ``mj_step``, one recorded row. The run directory gets the streaming recording, the summary
and the plot.
"""

from __future__ import annotations

import gc
import json
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from .backends.base import Backend, BackendError
from .backends.mujoco_backend import MuJoCoBackend
from .compiled import CompiledSkill, PrimitiveKind
from .control.impedance import ControllerInput, ImpedanceController
from .errors import TskillError
from .geometry import quat_to_matrix
from .language.compiler import load_skill
from .language.overrides import parse_overrides
from .policy.blending import Blender
from .recording import BASE_COLUMNS, RECORDING_NAME, RecordingWriter
from .robot.panda import build_pinocchio
from .sim.scenes import Scene, build_scene

__all__ = ["Progress", "RunOptions", "RunResult", "run_skill"]

DT = 1e-3  # [s]
RATE_HZ = 1000.0
OVER_LIMIT_STEPS = 5
NONFINITE_ABORT_STEPS = 10
OUTCOME_KEYS = {
    "screw_turns": ("screw_turns", 1.0),
    "lid_angle": ("lid_angle_deg", 180.0 / math.pi),
    "cut_depth": ("cut_depth_mm", 1e3),
}


@dataclass
class RunOptions:
    overrides: list[str] = field(default_factory=list)  # params.NAME=V and scene.NAME=V
    out_dir: Path | None = None
    seed: int = 0
    feedforward: bool = True
    disturb_at: list[float] = field(default_factory=list)  # contact-loss disturbances [s]
    viewer: bool = False
    plot_format: str = "png"
    dry_run: bool = False  # run the loop, but command zero torque (a robot holds itself)
    # the workpiece's task frame in the world [m, (w, x, y, z)], instead of the scene's own
    task_pose: tuple[float, ...] | None = None


@dataclass(frozen=True)
class Progress:
    t: float
    primitive: str
    kind: str
    mu: int
    force_n: float
    metric: float
    target: float
    unit: str


@dataclass
class RunResult:
    summary: dict[str, Any]
    out_dir: Path | None

    @property
    def success(self) -> bool:
        return bool(self.summary["success"])


def parse_disturbance(text: str) -> float:
    """``contact-loss@T`` -> T [s]."""
    kind, sep, at = text.partition("@")
    if kind != "contact-loss" or not sep:
        raise TskillError(f"--disturb {text}: expected contact-loss@T, T in seconds")
    try:
        t = float(at)
    except ValueError:
        raise TskillError(f"--disturb {text}: '{at}' is not a time in seconds") from None
    if not t > 0 or not math.isfinite(t):
        raise TskillError(f"--disturb {text}: the time must be positive")
    return t


def _split_overrides(texts: Iterable[str]) -> tuple[list[str], dict[str, float]]:
    parsed = parse_overrides(list(texts), namespaces=("params", "scene"))
    params = [o.text for o in parsed if o.namespace == "params"]
    scene: dict[str, float] = {}
    for o in parsed:
        if o.namespace == "scene":
            if not isinstance(o.value, float):
                raise TskillError(f"--set {o.text}: scene settings are single numbers")
            scene[o.name] = o.value
    return params, scene


def prepare(path: str | Path, options: RunOptions) -> tuple[CompiledSkill, Scene]:
    """Compile the skill and build its scene (raises for the user's mistakes)."""
    params, scene_overrides = _split_overrides(options.overrides)
    skill = load_skill(path, params)
    if skill.scene is None:
        raise TskillError(
            f"{path}: the skill names no simulated scene; add 'simulation: {{scene: unscrew}}' "
            "(or lever, cut) to run it on the MuJoCo backend"
        )
    settings = {**skill.scene_settings, **scene_overrides}
    pose = None
    if options.task_pose is not None:
        pose = (np.array(options.task_pose[:3]), np.array(options.task_pose[3:]))
    scene = build_scene(skill.scene, skill.tool, settings, pose)
    if options.seed:
        # perception is not perfect: the workpiece's reported pose is off by up to 0.5 mm
        # (the workpiece stays where it is; only what the policy is told changes)
        rng = np.random.default_rng(options.seed)
        scene.perceived_position = scene.task_position + rng.uniform(-5e-4, 5e-4, 3)
    return skill, scene


def run_skill(
    path: str | Path,
    options: RunOptions | None = None,
    progress: Callable[[Progress], None] | None = None,
) -> RunResult:
    """Run a skill on the simulated Panda; the summary says whether it met its criterion."""
    options = options or RunOptions()
    skill, scene = prepare(path, options)
    for t in options.disturb_at:
        scene.schedule_disturbance(t)
    _make_out_dir(options.out_dir)
    backend = MuJoCoBackend(scene, viewer=options.viewer)
    return _Run(skill, backend, options, progress).execute(path)


def run_on_backend(
    path: str | Path,
    skill: CompiledSkill,
    backend: Backend,
    options: RunOptions,
    progress: Callable[[Progress], None] | None = None,
) -> RunResult:
    """Run a compiled skill on any backend (the hardware path: see tactile_dsl.hardware)."""
    _make_out_dir(options.out_dir)
    return _Run(skill, backend, options, progress).execute(path)


def _make_out_dir(out: Path | None) -> None:
    if out is not None:
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise TskillError(f"{out}: cannot create the run directory: {exc.strerror}") from None


def outcome_of(metrics: dict[str, float]) -> dict[str, float]:
    """The summary's ``outcome``: the task metrics under their reported names and units."""
    out = {}
    for name, value in metrics.items():
        key, scale = OUTCOME_KEYS.get(name, (name, 1.0))
        out[key] = round(value * scale, 6)
    return out


def _no_metric() -> float:
    """A backend that cannot measure the task (a real robot): the criterion cannot be checked."""
    return math.nan


def _timing(ns: np.ndarray) -> dict[str, float | int]:
    """The loop's compute time per cycle (sensing done to command sent) [µs]."""
    us = ns / 1e3
    return {
        "compute_p50_us": round(float(np.percentile(us, 50)), 2),
        "compute_p99_us": round(float(np.percentile(us, 99)), 2),
        "compute_p999_us": round(float(np.percentile(us, 99.9)), 2),
        "compute_max_us": round(float(us.max()), 2),
        "cycles_over_1ms": int((us > 1000.0).sum()),
        "cycles": len(us),
    }


class _Run:
    def __init__(
        self,
        skill: CompiledSkill,
        backend: Backend,
        options: RunOptions,
        progress: Callable[[Progress], None] | None,
    ) -> None:
        self.skill, self.backend, self.options, self.progress = skill, backend, options, progress
        self.ctl = ImpedanceController(
            build_pinocchio(skill.tool),
            skill.primitives[0].gains,
            compensate_gravity=not backend.compensates_gravity,
        )
        self.blender = Blender(skill, self.ctl, backend.task_position, backend.task_quaternion)
        self.metric_name = skill.success.metric
        self.metric_fns = backend.metric_functions()
        if self.metric_fns and self.metric_name not in self.metric_fns:
            raise TskillError(
                f"the skill's success metric '{self.metric_name}' is not reported by the "
                f"{backend.describe().get('scene', backend.name)} scene (it reports "
                f"{', '.join(self.metric_fns)})"
            )

    def execute(self, path: str | Path) -> RunResult:
        skill, backend, ctl, blender = self.skill, self.backend, self.ctl, self.blender
        task_cols = [f"task.{k}" for k in self.metric_fns]
        # connect and configure, no control yet (a refusal leaves no files behind); all that is
        # slow happens before start(), whose state the first command follows within 1 ms
        state = backend.connect()
        dynamics = backend.dynamics()  # the robot's own model, where it offers one and it is asked
        if dynamics is not None:
            ctl.use_dynamics(dynamics)
        writer = None
        out = self.options.out_dir
        if out is not None:
            header = {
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
            }
            try:
                writer = RecordingWriter(out / RECORDING_NAME, header, [*BASE_COLUMNS, *task_cols])
            except BaseException:
                backend.stop()
                raise
        # the joint state is read straight from the backend's arrays (views: no copies)
        inp = ControllerInput(q=state.q, dq=state.dq, f_ext=state.wrench)
        inp.q_posture[:] = state.q
        inp.feedforward = self.options.feedforward
        wrench = state.wrench
        quat = np.zeros(4)
        rot_flat = state.ee_rotation.reshape(-1)  # a view
        rt = quat_to_matrix(backend.task_quaternion)
        tp = backend.task_position
        lim = skill.limits
        metric_fn = self.metric_fns.get(self.metric_name, _no_metric)
        mujoco.mju_mat2Quat(quat, rot_flat)
        blender.start(0.0, state.ee_position.copy(), quat, state.q)
        ctl.reset(backend.hold_torque())  # the rate limit starts from holding the arm
        applies = [p.kind is PrimitiveKind.APPLY_FORCE for p in skill.primitives]
        n_apply, sum_apply, sq_apply = 0, 0.0, 0.0  # P2's contact force statistics
        max_force = 0.0
        n_max = int(lim.timeout / DT)
        over = 0
        lo0, lo1, lo2 = (float(v) for v in lim.workspace_min)
        hi0, hi1, hi2 = (float(v) for v in lim.workspace_max)
        dx, local = np.zeros(3), np.zeros(3)
        rows = (
            None
            if writer is None
            else RowWriter(writer, backend, ctl, inp, wrench, list(self.metric_fns.values()))
        )
        compute_ns = np.zeros(n_max, dtype=np.int64)  # each cycle: read returned -> command sent
        # the envelope of the motion, for the limits' margins (preflight)
        q_lo, q_hi = state.q.copy(), state.q.copy()
        dq_max, abs7 = np.zeros(7), np.zeros(7)
        tau_ext, tau_ext_max = np.zeros(7), np.zeros(7)  # |Jᵀ w|: the contact on each joint
        moment_max = 0.0
        speed = [0.0, 0.0]  # tip [m/s], [rad/s]
        twist = ctl.state.twist
        dry_run = self.options.dry_run
        zero = np.zeros(7)
        perf = time.perf_counter_ns
        wall0 = time.perf_counter()
        k = steps = 0
        gc.collect()
        gc_was = gc.isenabled()
        gc.disable()  # no collector pause inside the 1 kHz loop
        try:
            state = backend.start()
            for k in range(n_max):
                t0 = perf()
                t = k / RATE_HZ  # k / 1000, not k * 1e-3: times read back as 31.298, not ...02
                x = state.ee_position
                rot = state.ee_rotation
                mujoco.mju_mat2Quat(quat, rot_flat)
                metric = float(metric_fn())
                force = math.sqrt(wrench[0] ** 2 + wrench[1] ** 2 + wrench[2] ** 2)
                max_force = max(max_force, force)
                if not blender.step(t, x, quat, rot, inp.q, wrench, metric, inp):
                    break
                if applies[blender.index]:
                    n_apply += 1
                    sum_apply += force
                    sq_apply += force * force
                np.subtract(x, tp, out=dx)
                np.dot(dx, rt, out=local)  # Rᵀ (x − p): the tip in the task frame
                # the limit acts on the force held for OVER_LIMIT_STEPS ms, as a reflex acts on
                # a filtered estimate: an impact's one-step spike is reported, not fatal
                over = over + 1 if force > lim.max_contact_force else 0
                if over >= OVER_LIMIT_STEPS:
                    blender.fail(
                        t,
                        f"the contact force stayed above limits.max_contact_force "
                        f"({lim.max_contact_force:g} N) for {OVER_LIMIT_STEPS} ms: "
                        f"{force:.1f} N",
                    )
                    break
                l0, l1, l2 = local.tolist()
                if not (lo0 <= l0 <= hi0 and lo1 <= l1 <= hi1 and lo2 <= l2 <= hi2):
                    blender.fail(
                        t, f"the tool tip left limits.workspace at {np.round(local, 4).tolist()} m"
                    )
                    break
                tau = ctl.step(inp)
                if ctl.consecutive_nonfinite >= NONFINITE_ABORT_STEPS:
                    blender.fail(
                        t,
                        f"the controller's inputs were not finite for "
                        f"{ctl.consecutive_nonfinite} steps in a row",
                    )
                    break
                if rows is not None:
                    rows.write(t, local, quat, tau, blender.index, blender.mu, ctl.state.rho)
                np.minimum(q_lo, inp.q, out=q_lo)
                np.maximum(q_hi, inp.q, out=q_hi)
                np.abs(inp.dq, out=abs7)
                np.maximum(dq_max, abs7, out=dq_max)
                np.dot(wrench, ctl.dynamics.J, out=tau_ext)
                np.abs(tau_ext, out=tau_ext)
                np.maximum(tau_ext_max, tau_ext, out=tau_ext_max)
                m0, m1, m2 = wrench[3], wrench[4], wrench[5]
                moment_max = max(moment_max, math.sqrt(m0 * m0 + m1 * m1 + m2 * m2))
                v0, v1, v2, w0, w1, w2 = twist.tolist()
                speed[0] = max(speed[0], math.sqrt(v0 * v0 + v1 * v1 + v2 * v2))
                speed[1] = max(speed[1], math.sqrt(w0 * w0 + w1 * w1 + w2 * w2))
                compute_ns[k] = perf() - t0
                try:
                    backend.write(zero if dry_run else tau)
                    steps += 1
                    state = backend.read()
                except BackendError as exc:
                    blender.fail(t, str(exc))
                    break
                if self.progress is not None and k % 50 == 0:
                    p = blender.primitive
                    self.progress(
                        Progress(
                            t,
                            p.id,
                            p.kind.symbol,
                            blender.mu,
                            force,
                            metric,
                            skill.success.at_least,
                            skill.success.unit,
                        )
                    )
            else:
                blender.fail(n_max * DT, f"limits.timeout: the skill ran {lim.timeout:g} s")
        except KeyboardInterrupt:  # SIGINT: the robot stopped cleanly, the run recorded
            blender.fail(steps / RATE_HZ, "interrupted (SIGINT): the robot was stopped")
        except BackendError as exc:  # e.g. the robot refused to start torque control
            blender.fail(steps / RATE_HZ, str(exc))
        finally:
            if gc_was:
                gc.enable()
            backend.stop()
            if writer is not None:
                writer.close()
        sim_time = steps / RATE_HZ  # the steps run (and recorded)
        wall = time.perf_counter() - wall0
        blender.finish_phase(sim_time)
        mean = sum_apply / n_apply if n_apply else 0.0
        std = math.sqrt(max(sq_apply / n_apply - mean * mean, 0.0)) if n_apply else 0.0
        summary = self._summary(path, sim_time, wall, (mean, std), max_force)
        summary["timing"] = _timing(compute_ns[: max(steps, 1)])
        summary["motion"] = {
            "q_min_rad": [round(v, 5) for v in q_lo.tolist()],
            "q_max_rad": [round(v, 5) for v in q_hi.tolist()],
            "dq_abs_max_rad_s": [round(v, 5) for v in dq_max.tolist()],
            "tip_speed_max_m_s": round(speed[0], 5),
            "tip_angular_speed_max_rad_s": round(speed[1], 5),
            "tau_ext_abs_max_nm": [round(v, 5) for v in tau_ext_max.tolist()],
            "contact_moment_max_nm": round(moment_max, 5),
        }
        if out is not None:
            (out / "summary.json").write_text(
                json.dumps(summary, indent=2) + "\n", encoding="utf-8"
            )
            from .plot import plot_run

            plot_run(out, out / f"plot.{self.options.plot_format}")
        return RunResult(summary, out)

    def _summary(
        self,
        path: str | Path,
        sim_time: float,
        wall: float,
        apply_force: tuple[float, float],
        max_force: float,
    ) -> dict[str, Any]:
        b, c, skill = self.blender, self.ctl.counters, self.skill
        outcome = outcome_of({name: float(fn()) for name, fn in self.metric_fns.items()})
        per_id: dict[str, int] = {}
        phases = []
        for ph in b.phases:
            per_id[ph.id] = ph.attempt
            phases.append(
                {
                    "id": ph.id,
                    "kind": ph.kind,
                    "start_s": round(ph.start_s, 4),
                    "end_s": round(ph.end_s, 4),
                    "attempts": ph.attempt,
                    "outcome": ph.outcome,
                    "mu": ph.mu,
                }
            )
        success: bool | None = b.status == "success"
        reason = b.reason
        if not self.metric_fns and b.reason.startswith(("all primitives ran", "the repeated")):
            # a robot alone cannot measure the task: the skill ran to its end (a repeated block
            # all its max_count times), judge the outcome
            success = None
            reason = (
                f"all primitives ran; {skill.success.metric} cannot be measured on this backend"
                + (" (the repeated block ran its max_count times)" if skill.repeat else "")
            )
        return {
            "skill": skill.name,
            "skill_file": str(path),
            **self.backend.describe(),
            "params": {k: v for k, v in skill.params.items()},
            "task_frame": {  # where the policy was told the workpiece is (world frame)
                "position": [round(v, 6) for v in self.backend.task_position.tolist()],
                "quaternion": [round(v, 6) for v in self.backend.task_quaternion.tolist()],
            },
            "feedforward": self.options.feedforward,
            "dry_run": self.options.dry_run,
            "success": success,
            "reason": reason,
            "outcome": outcome,
            "phases": phases,
            "attempts": {p.id: b.attempts[i] for i, p in enumerate(skill.primitives)},
            "contact_force_n": {
                "mean_apply": round(apply_force[0], 4),
                "std_apply": round(apply_force[1], 4),
                "max": round(max_force, 4),
            },
            "contact_losses": len(b.contact_losses),
            "contact_loss_times_s": [round(t, 4) for t in b.contact_losses],
            "recoveries": b.recoveries,
            "limits": {
                "torque_clipped_steps": c.torque_clipped_steps,
                "torque_rate_clipped_steps": c.torque_rate_clipped_steps,
                "max_torque_rate_demanded_nm_s": round(c.max_torque_step_demanded / DT, 1),
                "max_torque_ratio": round(c.max_torque_ratio, 4),
                "nonfinite_steps": c.nonfinite_steps,
            },
            "sim_time_s": round(sim_time, 4),
            "wall_time_s": round(wall, 3),
            "real_time_factor": round(sim_time / wall, 2) if wall > 0 else None,
        }


class RowWriter:
    """Writes one row of the recording per control step, task-frame quantities, from
    preallocated buffers: the seven world-frame 3-vectors of a row (twist, measured wrench,
    desired wrench, x_d − p) are rows of one (7, 3) buffer, rotated into the task frame by one
    product written straight into the row (V Rₜ = (Rₜᵀ v)ᵀ for each row v)."""

    def __init__(
        self,
        writer: RecordingWriter,
        frame: Any,
        ctl: ImpedanceController,
        inp: ControllerInput,
        wrench: np.ndarray,
        task_state: list[Callable[[], float]],
    ) -> None:
        """``frame`` has ``task_position`` and ``task_quaternion`` (a backend, or a scene's
        perceived pose); ``task_state`` gives the task-state columns."""
        self.writer = writer
        self.rt = quat_to_matrix(frame.task_quaternion)
        self.inp = inp
        self.ctl = ctl
        self.wrench = wrench
        self.task_position = frame.task_position
        self.metric_fns = task_state
        self.vectors = np.zeros((7, 3))
        self._flat = self.vectors.reshape(-1)
        self._offset = self.vectors[6]
        self.out = writer.row[8:29].reshape(7, 3)  # a view: the product lands in the row
        w, x, y, z = (float(c) for c in frame.task_quaternion)
        self.task_conj = (w, -x, -y, -z)  # q̄ₜ

    def write(
        self,
        t: float,
        local: np.ndarray,
        quat: np.ndarray,
        tau: np.ndarray,
        primitive: int,
        mu: float,
        rho: float,
    ) -> None:
        """Append the row of time ``t``: ``local`` the tip position in the task frame, ``quat``
        its world orientation, ``tau`` the command."""
        r = self.writer.row
        r[0] = t
        r[1:4] = local
        # orientation in the task frame: q̄ₜ ∗ q
        w0, x0, y0, z0 = self.task_conj
        w1, x1, y1, z1 = quat.tolist()
        r[4:8] = (
            w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1,
            w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1,
            w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1,
            w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1,
        )
        v = self._flat
        v[0:6] = self.ctl.state.twist
        v[6:12] = self.wrench
        v[12:18] = self.inp.f_d
        np.subtract(self.inp.x_d, self.task_position, out=self._offset)
        np.dot(self.vectors, self.rt, out=self.out)
        r[29:36] = tau
        r[36:39] = (primitive, mu, rho)
        for i, fn in enumerate(self.metric_fns):
            r[39 + i] = fn()
        self.writer.commit()
