"""Look-up tables of a primitive's motion equal the DMPs they tabulate."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from tactile_dsl.control.impedance import ControllerInput
from tactile_dsl.geometry import quat_conj, quat_exp, quat_log, quat_mul, quat_to_matrix
from tactile_dsl.language.compiler import compile_skill, load_skill
from tactile_dsl.motion.quaternion_dmp import QuaternionDmp
from tactile_dsl.motion.trajectory import (
    RK4_ROWS_PER_STEP,
    ROWS_PER_STEP,
    MotionSample,
    PrimitiveMotion,
)

from ..conftest import TURNING

Q_DOWN = np.array([0.0, 1.0, 0.0, 0.0])  # tool z along −z of the world


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(2 * np.linalg.norm(quat_log(quat_mul(a, quat_conj(b)))))


def test_goal_motion_reaches_the_goal_in_the_inclined_task_frame() -> None:
    engage = load_skill(TURNING).primitive("engage")
    motion = PrimitiveMotion(engage.motion)
    task_p = np.array([0.5, 0.1, 0.2])
    task_q = quat_exp(np.array([0.0, 0.5 * math.radians(30.0), 0.0]))  # 30° about y
    x0 = task_p + np.array([0.02, -0.01, 0.06])
    q0 = quat_mul(task_q, quat_exp(np.array([0.05, 0.0, 0.1])))
    q0 = quat_mul(q0, Q_DOWN)
    motion.activate(x0, q0, task_p, task_q)
    out = MotionSample()
    motion.sample(0.0, out)
    np.testing.assert_allclose(out.position, x0, atol=1e-12)
    motion.sample(engage.motion.duration * 2.0, out)
    assert engage.motion.position is not None and engage.motion.orientation is not None
    goal = task_p + quat_to_matrix(task_q) @ engage.motion.position
    np.testing.assert_allclose(out.position, goal, atol=1e-5)
    assert _angle(out.quaternion, quat_mul(task_q, engage.motion.orientation)) < 1e-4
    # at the duration the minimum-jerk motion has essentially arrived
    motion.sample(engage.motion.duration, out)
    assert np.linalg.norm(out.position - goal) < 2e-3 * np.linalg.norm(goal - x0) + 1e-5


def test_offset_rotation_keeps_its_winding_and_turns_about_the_task_axis() -> None:
    text = TURNING.read_text()
    turn = compile_skill(text, overrides=["params.stroke_angle=2.6"]).primitive("turn")
    motion = PrimitiveMotion(turn.motion)
    task_q = quat_exp(np.array([0.0, 0.5 * math.radians(15.0), 0.0]))
    q0 = quat_mul(task_q, Q_DOWN)
    motion.activate(np.zeros(3), q0, np.zeros(3), task_q)
    out = MotionSample()
    motion.sample(turn.motion.duration * 2.0, out)
    expected = quat_mul(
        quat_mul(task_q, quat_exp(np.array([0.0, 0.0, 1.3]))), quat_mul(quat_conj(task_q), q0)
    )
    assert _angle(out.quaternion, expected) < 1e-4
    # the angular velocity is about the (inclined) task z axis, and integrates to 2.6 rad
    motion.sample(turn.motion.duration / 2, out)
    axis = quat_to_matrix(task_q)[:, 2]
    w = out.velocity[3:]
    np.testing.assert_allclose(w / np.linalg.norm(w), axis, atol=1e-9)
    motion.complete()
    total = sum(np.linalg.norm(motion._vel[k, 3:]) for k in range(motion.n_steps)) * motion.dt
    assert total == pytest.approx(2.6, rel=2e-3)


def test_rotation_beyond_pi_is_not_wrapped() -> None:
    text = (
        TURNING.read_text()
        .replace("duration: 5.0", "duration: 8.0")
        .replace("duration: 4.0", "duration: 8.0")
    )
    turn = compile_skill(text, overrides=["params.stroke_angle=4.0"]).primitive("turn")
    motion = PrimitiveMotion(turn.motion)
    motion.activate(np.zeros(3), Q_DOWN, np.zeros(3), np.array([1.0, 0, 0, 0]))
    motion.complete()
    total = float(np.sum(motion._vel[:, 5]) * motion.dt)
    assert total == pytest.approx(4.0, rel=2e-3)  # turned 4 rad counter-clockwise, not −2.28


def test_learned_orientation_weights_match_the_quaternion_dmp() -> None:
    rng = np.random.default_rng(3)
    text = TURNING.read_text()
    w = rng.normal(0.0, 30.0, (3, 5))
    rows = "[" + ", ".join("[" + ", ".join(f"{x:.6f}" for x in r) + "]" for r in w) + "]"
    text = text.replace(
        "      duration: 5.0\n",
        "      duration: 5.0\n"
        f"      dmp: {{basis_functions: 5, weights: {{orientation: {rows}}}}}\n",
    )
    turn = compile_skill(text, overrides=["params.stroke_angle=1.0"]).primitive("turn")
    motion = PrimitiveMotion(turn.motion)
    motion.activate(np.zeros(3), Q_DOWN, np.zeros(3), np.array([1.0, 0, 0, 0]))
    ref = QuaternionDmp(w.round(6), 5.0, motion.constants).rollout(
        np.array([1.0, 0, 0, 0]), quat_exp(np.array([0.0, 0.0, 0.5]))
    )
    for k in (0, 1000, 2500, 4000, 7000):
        assert _angle(motion.quaternion_at(k), quat_mul(ref.x[k], Q_DOWN)) < 1e-9


def test_tool_frame_offset_moves_along_the_tool_axes() -> None:
    text = TURNING.read_text().replace(
        "        translation: [0.0, 0.0, 0.01]\n"
        "        rotation: {axis: [0, 0, 1], angle: -$stroke_angle}\n"
        "        frame: task",
        "        translation: [0.01, 0.0, -0.02]\n        frame: tool",
    )
    release = compile_skill(text).primitive("release")
    motion = PrimitiveMotion(release.motion)
    q0 = quat_mul(quat_exp(np.array([0.0, 0.0, 0.4])), Q_DOWN)  # tool turned about the vertical
    x0 = np.array([0.5, 0.0, 0.3])
    motion.activate(x0, q0, np.zeros(3), np.array([1.0, 0, 0, 0]))
    out = MotionSample()
    motion.sample(10.0, out)
    np.testing.assert_allclose(
        out.position, x0 + quat_to_matrix(q0) @ [0.01, 0.0, -0.02], atol=1e-6
    )


def test_tables_are_consistent_with_their_derivatives() -> None:
    """Velocities and accelerations are the time derivatives of the poses, world frame."""
    turn = load_skill(TURNING).primitive("turn")
    motion = PrimitiveMotion(turn.motion)
    task_q = quat_exp(np.array([0.0, 0.5 * math.radians(20.0), 0.0]))
    motion.activate(np.array([0.4, 0.1, 0.2]), quat_mul(task_q, Q_DOWN), np.zeros(3), task_q)
    motion.complete()
    dt = motion.dt
    q = motion._quat
    # Euler integration: the velocity of row k carries the pose from row k to row k + 1
    omega_fd = 2.0 * quat_log(quat_mul(q[1:], quat_conj(q[:-1]))) / dt
    np.testing.assert_allclose(motion._vel[:-1, 3:], omega_fd, atol=2e-6)
    x_fd = (motion._pos[1:] - motion._pos[:-1]) / dt
    np.testing.assert_allclose(motion._vel[:-1, :3], x_fd, atol=1e-9)
    alpha_fd = (motion._vel[2:, 3:] - motion._vel[:-2, 3:]) / (2 * dt)
    np.testing.assert_allclose(motion._acc[1:-1, 3:], alpha_fd, atol=5e-3)
    tool_z = quat_to_matrix(quat_mul(task_q, Q_DOWN))[:, 2]
    assert motion.tool_turn_at(motion.n_steps - 1) == pytest.approx(
        float(turn.motion.rotation @ (quat_to_matrix(task_q).T @ tool_z)) * 1.0, rel=1e-3
    )


def _learned_turn(integration: str = "euler") -> PrimitiveMotion:
    rows = "[[0.5, 1, 0, 2, 0], [0, 0, 3, 1, 0], [1, -1, 0, 0, 2]]"
    text = TURNING.read_text().replace(
        "      duration: 5.0\n",
        "      duration: 5.0\n"
        f"      dmp: {{basis_functions: 5, integration: {integration}, "
        f"weights: {{orientation: {rows}}}}}\n",
    )
    turn = compile_skill(text).primitive("turn")
    turn = dataclasses.replace(turn, motion=dataclasses.replace(turn.motion, mode="goal"))
    return PrimitiveMotion(turn.motion)


@pytest.mark.parametrize("which", ["engage", "turn", "release", "learned", "learned-rk4"])
def test_tables_filled_step_by_step_equal_tables_filled_at_once(which: str) -> None:
    """The 1 kHz loop fills the tables a bounded number of rows per step while it reads them;
    what it reads is what filling them at once gives, also after a re-activation whose goal the
    blending overrides (no row of the previous activation is ever read)."""
    skill = load_skill(TURNING)
    if which.startswith("learned"):
        integration = "rk4" if which.endswith("rk4") else "euler"
        motion, reference = _learned_turn(integration), _learned_turn(integration)
    else:
        motion = PrimitiveMotion(skill.primitive(which).motion)
        reference = PrimitiveMotion(motion.policy)
    # rows filled per step: bounded, fewer where each costs more (RK4)
    chunk = RK4_ROWS_PER_STEP if which == "learned-rk4" else ROWS_PER_STEP
    task_q = quat_exp(np.array([0.02, 0.5 * math.radians(20.0), 0.0]))
    x0 = np.array([0.45, 0.02, 0.25])
    q0 = quat_mul(quat_mul(task_q, quat_exp(np.array([0.03, -0.02, 0.2]))), Q_DOWN)
    inp = ControllerInput()
    for goal in (None, (x0 + [0.0, 0.0, -0.01], quat_mul(quat_exp(np.array([0, 0, 0.3])), q0))):
        args = (x0, q0, np.zeros(3), task_q) + (goal or ())
        motion.activate(*args)
        reference.activate(*args)
        reference.complete()
        assert motion.filled == 0  # activation itself fills nothing
        for k in range(motion.n_steps):
            before = motion.filled
            motion.advance(k)
            assert motion.filled - before <= chunk
            motion.bind(k, inp)
            if k % 97 == 0 or k == motion.n_steps - 1:
                np.testing.assert_allclose(inp.x_d, reference._pos[k], rtol=0, atol=1e-12)
                np.testing.assert_allclose(inp.R_d, reference._rot[k], rtol=0, atol=1e-12)
                np.testing.assert_allclose(inp.v_d, reference._vel[k], rtol=0, atol=1e-12)
                np.testing.assert_allclose(inp.a_d, reference._acc[k], rtol=0, atol=1e-9)
                assert motion.tool_turn_at(k) == pytest.approx(reference.tool_turn_at(k), abs=1e-12)
        # the goal orientation is where the tables end (to the DMP's residual for learned weights)
        assert _angle(motion.goal_quaternion, motion.quaternion_at(motion.n_steps - 1)) < 1e-5
        move = float(np.linalg.norm(motion.goal_position - x0))
        np.testing.assert_allclose(motion.goal_position, reference._pos[-1], atol=1e-4 * move)


def _array_bytes(obj: object, seen: set[int] | None = None) -> int:
    """Bytes of the numpy arrays ``obj`` holds, through its attributes, tuples and lists (each
    buffer counted once)."""
    seen = set() if seen is None else seen
    if id(obj) in seen:
        return 0
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        base = obj if obj.base is None else obj.base
        if obj is not base:
            return _array_bytes(base, seen)
        return obj.nbytes
    if isinstance(obj, tuple | list):
        return sum(_array_bytes(v, seen) for v in obj)
    fields = getattr(obj, "__dict__", None)
    if fields is None and hasattr(obj, "__slots__"):
        fields = {k: getattr(obj, k) for k in obj.__slots__ if hasattr(obj, k)}
    if not fields or type(obj).__module__.split(".")[0] != "tactile_dsl":
        return 0
    return sum(_array_bytes(v, seen) for v in fields.values())


def test_a_primitives_motion_tables_stay_within_the_compilers_bytes_per_second() -> None:
    """The compiler budgets MOTION_TABLE_BYTES_PER_S for each second of a primitive's duration;
    the tables (numpy arrays of the motion and its rollouts) must not take more."""
    from tactile_dsl.compiled import MOTION_TABLE_BYTES_PER_S
    from tactile_dsl.language import compile_skill, load_skill
    from tactile_dsl.motion.trajectory import PrimitiveMotion

    from ..conftest import ROOT

    taught = (ROOT / "skills" / "unscrew.yaml").read_text(encoding="utf-8")
    rows = "[" + ", ".join(["[" + ", ".join(["0.5"] * 25) + "]"] * 3) + "]"
    taught = taught.replace(
        "      duration: 5.0\n",
        f"      duration: 5.0\n      dmp: {{weights: {{position: {rows}, orientation: {rows}}}}}\n",
    )
    skills = [load_skill(ROOT / "skills" / f"{n}.yaml") for n in ("unscrew", "cut", "lever")]
    skills.append(compile_skill(taught))  # learned weights: the orientation is integrated
    for skill in skills:
        for p in skill.primitives:
            motion = PrimitiveMotion(p.motion)
            taken = _array_bytes(motion)
            assert taken > 40 * motion.n_steps  # the tables are counted (8 floats a row at least)
            assert taken <= MOTION_TABLE_BYTES_PER_S * p.motion.duration, (skill.name, p.id, taken)
