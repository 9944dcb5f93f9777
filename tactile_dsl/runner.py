"""Running a skill: the compiled policy, blended (Alg. 1), closed around a backend at 1 kHz.

The only place that picks a concrete backend. Today that is the MuJoCo scene named by the
skill's ``simulation`` section. The loop, every 1 ms: the scene's own physics and disturbances,
sensing (joint state, tool-tip pose, contact wrench, task state), the blending step (which
writes the active primitive's x_d, f_d into the controller's input), the force/impedance law,
one ``mj_step``, one recorded row. The run directory gets the streaming recording, the summary
and the plot.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from .compiled import CompiledSkill, PrimitiveKind
from .compiler import load_skill
from .control.impedance import ControllerInput, ImpedanceController
from .errors import TskillError
from .geometry import quat_to_matrix
from .overrides import parse_overrides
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
    scene = build_scene(skill.scene, skill.tool, settings)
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
    out = options.out_dir
    if out is not None:
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise TskillError(f"{out}: cannot create the run directory: {exc.strerror}") from None
    return _Run(skill, scene, options, progress).execute(path)


class _Run:
    def __init__(
        self,
        skill: CompiledSkill,
        scene: Scene,
        options: RunOptions,
        progress: Callable[[Progress], None] | None,
    ) -> None:
        self.skill, self.scene, self.options, self.progress = skill, scene, options, progress
        self.ctl = ImpedanceController(build_pinocchio(skill.tool), skill.primitives[0].gains)
        self.blender = Blender(skill, self.ctl, scene.perceived_position, scene.task_quaternion)
        self.metric_name = skill.success.metric
        if self.metric_name not in scene.metrics():
            raise TskillError(
                f"the skill's success metric '{self.metric_name}' is not reported by the "
                f"{scene.name} scene (it reports {', '.join(scene.metrics())})"
            )

    def execute(self, path: str | Path) -> RunResult:
        skill, scene, ctl, blender = self.skill, self.scene, self.ctl, self.blender
        m, d = scene.model, scene.data
        task_cols = [f"task.{k}" for k in scene.metrics()]
        viewer = _open_viewer(m, d) if self.options.viewer else None  # before any file is opened
        writer = None
        out = self.options.out_dir
        if out is not None:
            header = {
                "skill": skill.name,
                "skill_file": str(path),
                "source_sha256": skill.source_sha256,
                "backend": "mujoco",
                "scene": scene.name,
                "settings": scene.settings,
                "primitives": [p.id for p in skill.primitives],
                "kinds": [p.kind.value for p in skill.primitives],
                "task_frame": {
                    "name": skill.task_frame,
                    "position": scene.perceived_position.tolist(),
                    "quaternion": scene.task_quaternion.tolist(),
                },
                "frame_of_data": "task",
                "dt": DT,
            }
            writer = RecordingWriter(out / RECORDING_NAME, header, [*BASE_COLUMNS, *task_cols])
        # the joint state is read straight from MuJoCo's arrays (views: no copies per step)
        inp = ControllerInput(q=d.qpos[:7], dq=d.qvel[:7])
        inp.q_posture[:] = d.qpos[:7]
        inp.feedforward = self.options.feedforward
        wrench = np.zeros(6)
        quat = np.zeros(4)
        rt = quat_to_matrix(scene.task_quaternion)
        tp = scene.perceived_position
        lim = skill.limits
        metric_fn = scene._metric_fns[self.metric_name]
        x = d.site_xpos[scene.tip_site].copy()
        mujoco.mju_mat2Quat(quat, d.site_xmat[scene.tip_site])
        blender.start(0.0, x, quat, d.qpos[:7])
        ctl.reset(d.qfrc_bias[:7].copy())  # the rate limit starts from holding the arm
        applies = [p.kind is PrimitiveKind.APPLY_FORCE for p in skill.primitives]
        n_apply, sum_apply, sq_apply = 0, 0.0, 0.0  # P2's contact force statistics
        max_force = 0.0
        n_max = int(lim.timeout / DT)
        over = 0
        lo0, lo1, lo2 = (float(v) for v in lim.workspace_min)
        hi0, hi1, hi2 = (float(v) for v in lim.workspace_max)
        dx, local = np.zeros(3), np.zeros(3)
        rows = None if writer is None else RowWriter(writer, scene, ctl, inp, wrench)
        wall0 = time.perf_counter()
        k = steps = 0
        try:
            for k in range(n_max):
                t = k / RATE_HZ  # k / 1000, not k * 1e-3: times read back as 31.298, not ...02
                scene.before_step(t)
                scene.sensor.read(d, wrench)  # contacts and the scene's forces on the tool
                x = d.site_xpos[scene.tip_site]
                rot = d.site_xmat[scene.tip_site].reshape(3, 3)
                mujoco.mju_mat2Quat(quat, d.site_xmat[scene.tip_site])
                metric = float(metric_fn(d))
                inp.f_ext[:] = wrench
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
                d.ctrl[:] = tau
                if rows is not None:
                    rows.write(t, local, quat, tau, blender.index, blender.mu, ctl.state.rho)
                mujoco.mj_step(m, d)
                steps += 1
                if d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
                    blender.fail(t, "the simulation diverged (MuJoCo reset a bad acceleration)")
                    break
                if viewer is not None and k % 16 == 0:
                    viewer.sync()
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
        finally:
            if writer is not None:
                writer.close()
            if viewer is not None:
                viewer.close()
        sim_time = steps / RATE_HZ  # the steps simulated (and recorded)
        wall = time.perf_counter() - wall0
        blender.finish_phase(sim_time)
        mean = sum_apply / n_apply if n_apply else 0.0
        std = math.sqrt(max(sq_apply / n_apply - mean * mean, 0.0)) if n_apply else 0.0
        summary = self._summary(path, sim_time, wall, (mean, std), max_force)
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
        metrics = self.scene.metrics()
        outcome = {}
        for name, value in metrics.items():
            key, scale = OUTCOME_KEYS.get(name, (name, 1.0))
            outcome[key] = round(value * scale, 6)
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
        return {
            "skill": skill.name,
            "skill_file": str(path),
            "backend": "mujoco",
            "scene": self.scene.name,
            "settings": self.scene.settings,
            "params": {k: v for k, v in skill.params.items()},
            "feedforward": self.options.feedforward,
            "success": b.status == "success",
            "reason": b.reason,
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
        scene: Scene,
        ctl: ImpedanceController,
        inp: ControllerInput,
        wrench: np.ndarray,
    ) -> None:
        self.writer = writer
        self.data = scene.data
        self.rt = quat_to_matrix(scene.task_quaternion)
        self.inp = inp
        self.ctl = ctl
        self.wrench = wrench
        self.task_position = scene.perceived_position
        self.metric_fns = list(scene._metric_fns.values())
        self.vectors = np.zeros((7, 3))
        self._flat = self.vectors.reshape(-1)
        self._offset = self.vectors[6]
        self.out = writer.row[8:29].reshape(7, 3)  # a view: the product lands in the row
        w, x, y, z = (float(c) for c in scene.task_quaternion)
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
        d = self.data
        for i, fn in enumerate(self.metric_fns):
            r[39 + i] = fn(d)
        self.writer.commit()


def _open_viewer(model: mujoco.MjModel, data: mujoco.MjData) -> Any:
    import os

    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        raise TskillError("--viewer needs a display (DISPLAY is not set); run without it")
    import mujoco.viewer

    return mujoco.viewer.launch_passive(model, data)
