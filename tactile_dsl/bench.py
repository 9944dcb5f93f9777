"""``tskill bench``: the cost of one control step, and of one step of the closed loop (contact
sensing, policy look-up, control law, ``mj_step``), against one bare ``mj_step``, in one run.

The scene is the Panda holding the unscrew skill's screwdriver, pressing a table with the
``turn`` primitive's 5 N (its policy running: DMP look-up, force profile, force/impedance law).
After it has settled in contact, the simulation state is frozen and, alternating in the same
process, batches of bare ``mj_step`` (the state restored before each batch) and of control steps
(policy look-up + control law, at that state) are timed. Medians over the repeats are reported;
the control step's tail comes from timing each step on its own. Timings on a shared machine are
noisy: compare ratios from one run, not absolute numbers between runs.
"""

from __future__ import annotations

import gc
import statistics
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import mujoco
import numpy as np

from .compiler import load_skill
from .control.impedance import ControllerInput, ImpedanceController
from .policy.primitive import PrimitivePolicy
from .robot.panda import build_pinocchio
from .sim.table import table_scene

__all__ = ["BenchResult", "run_bench"]

_SKILL = Path(__file__).resolve().parent.parent / "skills" / "unscrew.yaml"


@dataclass(frozen=True, slots=True)
class BenchResult:
    mj_step_us: float  # median over repeats of the mean bare mj_step [µs]
    control_step_us: float  # median over repeats of the mean control step [µs]
    control_to_mj_step_ratio: float
    control_step_p99_us: float  # over every timed control step [µs]
    control_step_p999_us: float
    closed_loop_step_us: float  # sensing + policy + control + mj_step, median over repeats [µs]
    closed_loop_to_mj_step_ratio: float
    contact_force_n: float  # the pressing force at the frozen state [N], a sanity check
    repeats: int
    steps_per_repeat: int

    def as_dict(self) -> dict[str, float | int]:
        return asdict(self)


def _skill_path() -> Path:
    if _SKILL.exists():
        return _SKILL
    raise FileNotFoundError(f"the benchmark uses {_SKILL}, which is missing")


def run_bench(repeats: int = 7, steps: int = 2000, settle_s: float = 1.0) -> BenchResult:
    """Run the benchmark (a few seconds)."""
    skill = load_skill(_skill_path())
    turn = skill.primitive("turn")
    scene = table_scene(skill.tool, gap=0.0005)
    m, d = scene.model, scene.data
    ctl = ImpedanceController(build_pinocchio(skill.tool), turn.gains)
    policy = PrimitivePolicy(turn)
    inp = ControllerInput()
    inp.q_posture[:] = d.qpos[:7]
    tip = scene.tip_site
    x0 = d.site_xpos[tip].copy()
    q0 = np.zeros(4)
    mujoco.mju_mat2Quat(q0, d.site_xmat[tip])
    policy.activate(x0, q0, np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
    n_settle = int(settle_s / m.opt.timestep)
    for k in range(n_settle):
        inp.q[:] = d.qpos[:7]
        inp.dq[:] = d.qvel[:7]
        scene.sensor.read(d, inp.f_ext)
        policy.command(k * m.opt.timestep, ctl.state.R, True, inp)
        d.ctrl[:] = ctl.step(inp)
        mujoco.mj_step(m, d)
    inp.q[:] = d.qpos[:7]
    inp.dq[:] = d.qvel[:7]
    scene.sensor.read(d, inp.f_ext)
    force = float(np.linalg.norm(inp.f_ext[:3]))
    kind = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.zeros(mujoco.mj_stateSize(m, kind))
    mujoco.mj_getState(m, d, state, kind)
    t_freeze = settle_s

    mj_means: list[float] = []
    ctl_means: list[float] = []
    loop_means: list[float] = []
    samples = np.zeros(repeats * steps, dtype=np.int64)
    perf = time.perf_counter_ns
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        for r in range(repeats):
            mujoco.mj_setState(m, d, state, kind)
            start = perf()
            for _ in range(steps):
                mujoco.mj_step(m, d)
            mj_means.append((perf() - start) / steps / 1e3)
            base = r * steps
            start = perf()
            for i in range(steps):
                t0 = perf()
                policy.command(t_freeze, ctl.state.R, True, inp)
                ctl.step(inp)
                samples[base + i] = perf() - t0
            ctl_means.append((perf() - start) / steps / 1e3)
            # the closed loop: read the contact wrench, look the policy up, control, step
            mujoco.mj_setState(m, d, state, kind)
            start = perf()
            for i in range(steps):
                inp.q[:] = d.qpos[:7]
                inp.dq[:] = d.qvel[:7]
                scene.sensor.read(d, inp.f_ext)
                policy.command(t_freeze + i * 1e-3, ctl.state.R, True, inp)
                d.ctrl[:] = ctl.step(inp)
                mujoco.mj_step(m, d)
            loop_means.append((perf() - start) / steps / 1e3)
    finally:
        if was_enabled:
            gc.enable()
    mj = statistics.median(mj_means)
    cs = statistics.median(ctl_means)
    cl = statistics.median(loop_means)
    us = samples / 1e3
    return BenchResult(
        mj_step_us=round(mj, 3),
        control_step_us=round(cs, 3),
        control_to_mj_step_ratio=round(cs / mj, 3),
        control_step_p99_us=round(float(np.percentile(us, 99)), 3),
        control_step_p999_us=round(float(np.percentile(us, 99.9)), 3),
        closed_loop_step_us=round(cl, 3),
        closed_loop_to_mj_step_ratio=round(cl / mj, 3),
        contact_force_n=round(force, 3),
        repeats=repeats,
        steps_per_repeat=steps,
    )
