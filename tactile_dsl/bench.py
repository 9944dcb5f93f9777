"""``tskill bench``: the cost of one control step, and of one step of the closed loop (contact
sensing, policy look-up, control law, ``mj_step``), against one bare ``mj_step``, in one run.

The scene is the Panda holding a screwdriver, pressing a table with 5 N, while its P2 turns
the bit slowly about its axis (its policy running: DMP look-up, force profile,
force/impedance law). The skill is defined here, so that the benchmark's scene stays the same
when the shipped skills change.
After it has settled in contact, the simulation state and the controller's memory are frozen
and, alternating in the same process, these are timed from that state: batches of bare
``mj_step`` (the control held), of control steps (policy look-up + control law, at that state),
of the closed loop (sensing, policy, control, ``mj_step``: the bit turning on), and of bare
``mj_step`` along the closed loop's own trajectory (its controls recorded and replayed: the
physics' own cost there, higher than at the frozen state as the bit slides). The ratios are
against the frozen bare step. Medians over the repeats are reported; the control step's tail
comes from timing each step on its own. Timings on a shared machine are noisy: compare ratios
from one run, not absolute numbers between runs.
"""

from __future__ import annotations

import gc
import json
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from .control.impedance import ControllerInput, ImpedanceController
from .errors import TskillError
from .geometry import quat_from_matrix
from .language.compiler import compile_skill
from .machine import Machine, this_machine
from .panda_limits import CONTROL_PERIOD_S
from .policy.primitive import PrimitivePolicy
from .robot.panda import build_pinocchio
from .sim.table import table_scene

__all__ = [
    "ACCEPTANCE",
    "FRANKA_CYCLES",
    "PRESS_SKILL",
    "STARTUP_REPEATS",
    "BenchResult",
    "SettledPress",
    "measure_startup",
    "run_bench",
    "settled_press",
]

PRESS_SKILL = """
skill: bench_press
version: 1
tool: {name: screwdriver, tip: [0.0, 0.0, 0.16], mass: 0.35}
task_frame: table
gains:
  stiffness: {translation: [1000, 1000, 800], rotation: 40}
  force_pid: {kp: 0.5, ki: 5.0}
  delta_frc: 0.005
primitives:
  - {id: touch, kind: establish_contact, motion: {offset: {}, duration: 1.0}}
  - id: press
    kind: apply_force
    motion: {offset: {rotation: {axis: [0, 0, 1], angle: 0.5}}, duration: 5.0}
    force: {wrench: [0, 0, -5, 0, 0, 0]}
  - {id: lift, kind: break_contact, motion: {offset: {translation: [0, 0, 0.01]}, duration: 1.0}}
success: {kind: force_held, at_least: 5.0, duration: 1.0}
"""


@dataclass(frozen=True, slots=True)
class BenchResult:
    mj_step_us: float  # median over repeats of the mean bare mj_step [µs]
    control_step_us: float  # median over repeats of the mean control step [µs]
    control_to_mj_step_ratio: float
    control_step_p99_us: float  # over every timed control step [µs]
    control_step_p999_us: float
    closed_loop_step_us: float  # sensing + policy + control + mj_step, median over repeats [µs]
    closed_loop_to_mj_step_ratio: float
    replayed_mj_step_us: float  # bare mj_step along the closed loop's trajectory (its controls
    # replayed, the control-held step d.ctrl copy included) [µs]
    contact_force_n: float  # the pressing force at the frozen state [N], a sanity check
    # the full Franka path through the pylibfranka stand-in: our share of each cycle, from
    # readOnce's state mapped into the backend's arrays to the command handed to writeOnce [µs]
    franka_path_control_step_p50_us: float
    franka_path_control_step_p999_us: float
    franka_path_control_step_max_us: float
    # the whole cycle, the backend's state mapping and command and the tables' prefetch
    # included, the stand-in's own time (its simulated robot: physics, sensing, state) left out
    # [µs]
    franka_path_cycle_p999_us: float
    franka_path_cycles: int  # cycles timed on the Franka path (1 ms of robot time each)
    franka_path_cycles_over_1ms: int  # of them, cycles whose share (as above) exceeded 1 ms
    repeats: int
    steps_per_repeat: int
    machine: Machine  # what it ran on: ratios differ between CPUs
    # start-up, each the median of STARTUP_REPEATS fresh processes (None: not measured): the
    # wall time of `tskill validate` of one file, and the process's age when a run's loop began
    validate_s: float | None = None
    start_to_first_step_s: float | None = None

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def _franka_path(skill: Any, steps: int) -> tuple[float, float, float, float, int]:
    """Cycles of the Franka backend's loop through the stand-in (the arm turning its bit in free
    space above the screw): per cycle, the time from the mapped state to the command, the
    policy look-up and the control law included (the garbage collector off, as in a run)."""
    from .backends import franka_standin
    from .backends.franka_backend import FrankaBackend
    from .sim.scenes import build_scene

    turn = skill.primitive("press")
    scene = build_scene("unscrew", skill.tool)
    franka_standin.serve("bench", scene, build_pinocchio(skill.tool))
    backend = FrankaBackend("bench", skill.tool, franka=franka_standin)
    ctl = ImpedanceController(build_pinocchio(skill.tool), turn.gains, compensate_gravity=False)
    policy = PrimitivePolicy(turn)
    state = backend.start()
    inp = ControllerInput(q=state.q, dq=state.dq, f_ext=state.wrench)
    inp.q_posture[:] = state.q
    q0 = quat_from_matrix(state.ee_rotation)
    policy.activate(state.ee_position.copy(), q0, np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
    ctl.reset(np.zeros(7))
    samples = np.zeros(steps, dtype=np.int64)
    cycles = np.zeros(steps, dtype=np.int64)
    robot = backend.robot  # the stand-in's Robot: its own time is left out of each cycle
    perf = time.perf_counter_ns
    dt = CONTROL_PERIOD_S  # a local: read inside the timed loop
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        for i in range(steps):
            t0 = perf()
            simulated = robot.simulated_ns
            policy.command(i * dt, ctl.state.R, False, inp)
            tau = ctl.step(inp)
            t1 = perf()
            backend.write(tau)
            policy.prefetch()  # as the run loop does, between the command and the next state
            state = backend.read()
            samples[i] = t1 - t0
            cycles[i] = perf() - t0 - (robot.simulated_ns - simulated)
    finally:
        if was_enabled:
            gc.enable()
        backend.stop()
    us, cyc = samples / 1e3, cycles / 1e3
    return (
        round(float(np.percentile(us, 50)), 3),
        round(float(np.percentile(us, 99.9)), 3),
        round(float(us.max()), 3),
        round(float(np.percentile(cyc, 99.9)), 3),
        int((cyc > 1000.0).sum()),
    )


@dataclass(frozen=True)
class SettledPress:
    """The bench's scene after it settled in contact: the skill, the table scene, the
    controller and P2's policy, and the controller's input at the settled state (its q, q̇ and
    f_ext read from the simulation)."""

    skill: Any
    scene: Any
    ctl: ImpedanceController
    policy: PrimitivePolicy
    inp: ControllerInput


def settled_press(settle_s: float = 1.0) -> SettledPress:
    """The Panda pressing the table under P2's policy for ``settle_s`` [s] (also what
    ``benchmarks/peer_osc.py`` times our control step at)."""
    skill = compile_skill(PRESS_SKILL, "<bench>")
    turn = skill.primitive("press")
    scene = table_scene(skill.tool, gap=0.0005)
    m, d = scene.model, scene.data
    ctl = ImpedanceController(build_pinocchio(skill.tool), turn.gains)
    policy = PrimitivePolicy(turn)
    inp = ControllerInput()
    inp.q_posture[:] = d.qpos[:7]
    tip = scene.tip_site
    x0 = d.site_xpos[tip].copy()
    q0 = quat_from_matrix(d.site_xmat[tip])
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
    return SettledPress(skill, scene, ctl, policy, inp)


STARTUP_REPEATS = 3
FRANKA_CYCLES = 60_000  # the Franka path's length: 60 s of robot time

ACCEPTANCE: tuple[tuple[str, str, float], ...] = (
    ("control_to_mj_step_ratio", "control step / mj_step", 1.5),
    ("closed_loop_to_mj_step_ratio", "closed loop / mj_step", 2.5),
    ("franka_path_control_step_p999_us", "Franka path: control step p99.9 [µs]", 100.0),
    ("franka_path_cycle_p999_us", "Franka path: cycle p99.9, stand-in left out [µs]", 300.0),
    ("franka_path_cycles_over_1ms", "Franka path: cycles over 1 ms", 0.0),
    ("validate_s", "tskill validate of one file [s]", 0.3),
    ("start_to_first_step_s", "a run's first control step after start [s]", 1.5),
)
"""The loop's targets (issue 17's acceptance lines): (field of :class:`BenchResult`, label,
upper limit)."""


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    """``tskill ARGS`` in a fresh process (this interpreter's)."""
    return subprocess.run(
        [sys.executable, "-m", "tactile_dsl.cli", *args],
        capture_output=True,
        text=True,
        check=False,
    )


def measure_startup(repeats: int = STARTUP_REPEATS) -> tuple[float, float | None]:
    """(the median wall time [s] of ``tskill validate`` of the bench's skill, the median age [s]
    of a ``tskill run`` process of it when its loop began; None where the OS does not say), each
    over ``repeats`` fresh processes, the run in the ``surface`` scene."""
    with tempfile.TemporaryDirectory(prefix="tskill-bench-") as tmp:
        skill = Path(tmp) / "bench_press.yaml"
        skill.write_text(PRESS_SKILL + "simulation: {scene: surface}\n", encoding="utf-8")
        validate: list[float] = []
        ages: list[float] = []
        for i in range(repeats):
            start = time.perf_counter()
            done = _cli("validate", str(skill))
            validate.append(time.perf_counter() - start)
            if done.returncode != 0:
                raise TskillError(f"bench: tskill validate failed: {done.stdout}{done.stderr}")
            done = _cli("run", str(skill), "--out", str(Path(tmp) / f"run{i}"), "--json")
            if done.returncode not in (0, 3, 4):  # ran (its outcome is not what is measured)
                raise TskillError(f"bench: tskill run failed: {done.stderr.strip()[-400:]}")
            age = json.loads(done.stdout)["timing"].get("start_to_loop_s")
            if age is not None:
                ages.append(float(age))
    return (
        round(statistics.median(validate), 3),
        round(statistics.median(ages), 3) if ages else None,
    )


def run_bench(
    repeats: int = 7,
    steps: int = 2000,
    settle_s: float = 1.0,
    startup: bool = False,
    franka_cycles: int = FRANKA_CYCLES,
) -> BenchResult:
    """Run the benchmark (a few seconds, the Franka path's ``franka_cycles`` cycles about 10 s
    more; with ``startup``, a few fresh processes more)."""
    press = settled_press(settle_s)
    skill, scene, ctl, policy, inp = press.skill, press.scene, press.ctl, press.policy, press.inp
    m, d = scene.model, scene.data
    force = float(np.linalg.norm(inp.f_ext[:3]))
    frozen_q, frozen_dq, frozen_f = inp.q.copy(), inp.dq.copy(), inp.f_ext.copy()
    kind = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.zeros(mujoco.mj_stateSize(m, kind))
    mujoco.mj_getState(m, d, state, kind)
    memory = ctl.memory()
    t_freeze = settle_s

    mj_means: list[float] = []
    ctl_means: list[float] = []
    loop_means: list[float] = []
    replay_means: list[float] = []
    samples = np.zeros(repeats * steps, dtype=np.int64)
    controls = np.zeros((steps, m.nu))
    ctrl = d.ctrl
    # the closed loop reads the joint state straight from MuJoCo's arrays (views, no copies)
    loop = ControllerInput(q=d.qpos[:7], dq=d.qvel[:7], q_posture=inp.q_posture)
    perf = time.perf_counter_ns
    dt = CONTROL_PERIOD_S  # a local: read inside the timed loops
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        for r in range(repeats):
            # bare mj_step from the frozen state, its control held
            mujoco.mj_setState(m, d, state, kind)
            start = perf()
            for _ in range(steps):
                mujoco.mj_step(m, d)
            mj_means.append((perf() - start) / steps / 1e3)
            # control steps at the frozen state (policy look-up + control law)
            inp.q[:], inp.dq[:], inp.f_ext[:] = frozen_q, frozen_dq, frozen_f
            ctl.restore(memory)
            base = r * steps
            start = perf()
            for i in range(steps):
                t0 = perf()
                policy.command(t_freeze, ctl.state.R, True, inp)
                ctl.step(inp)
                samples[base + i] = perf() - t0
            ctl_means.append((perf() - start) / steps / 1e3)
            # the closed loop from the frozen state: read the contact wrench, look the policy
            # up, control, step
            mujoco.mj_setState(m, d, state, kind)
            ctl.restore(memory)
            start = perf()
            for i in range(steps):
                scene.sensor.read(d, loop.f_ext)
                policy.command(t_freeze + i * dt, ctl.state.R, True, loop)
                ctrl[:] = ctl.step(loop)
                mujoco.mj_step(m, d)
            loop_means.append((perf() - start) / steps / 1e3)
            # bare mj_step along that same trajectory: its controls recorded, then replayed
            mujoco.mj_setState(m, d, state, kind)
            ctl.restore(memory)
            for i in range(steps):
                scene.sensor.read(d, loop.f_ext)
                policy.command(t_freeze + i * dt, ctl.state.R, True, loop)
                ctrl[:] = controls[i] = ctl.step(loop)
                mujoco.mj_step(m, d)
            mujoco.mj_setState(m, d, state, kind)
            start = perf()
            for i in range(steps):
                ctrl[:] = controls[i]
                mujoco.mj_step(m, d)
            replay_means.append((perf() - start) / steps / 1e3)
    finally:
        if was_enabled:
            gc.enable()
    franka = _franka_path(skill, franka_cycles)
    started = measure_startup() if startup else None
    mj = statistics.median(mj_means)
    cs = statistics.median(ctl_means)
    cl = statistics.median(loop_means)
    rp = statistics.median(replay_means)
    us = samples / 1e3
    return BenchResult(
        mj_step_us=round(mj, 3),
        control_step_us=round(cs, 3),
        control_to_mj_step_ratio=round(cs / mj, 3),
        control_step_p99_us=round(float(np.percentile(us, 99)), 3),
        control_step_p999_us=round(float(np.percentile(us, 99.9)), 3),
        closed_loop_step_us=round(cl, 3),
        closed_loop_to_mj_step_ratio=round(cl / mj, 3),
        replayed_mj_step_us=round(rp, 3),
        contact_force_n=round(force, 3),
        franka_path_control_step_p50_us=franka[0],
        franka_path_control_step_p999_us=franka[1],
        franka_path_control_step_max_us=franka[2],
        franka_path_cycle_p999_us=franka[3],
        franka_path_cycles=franka_cycles,
        franka_path_cycles_over_1ms=franka[4],
        repeats=repeats,
        steps_per_repeat=steps,
        machine=this_machine(),
        validate_s=started[0] if started is not None else None,
        start_to_first_step_s=started[1] if started is not None else None,
    )
