"""The unscrew scene's thread: it runs out after turns_required turns and leaves a loose screw."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from tactile_dsl.language.compiler import load_skill
from tactile_dsl.sim.scenes import build_scene
from tactile_dsl.sim.scenes.unscrew import UnscrewScene

from ...conftest import ROOT

TOOL = load_skill(ROOT / "skills" / "unscrew.yaml").tool


def test_the_thread_runs_out_after_turns_required() -> None:
    scene = build_scene("unscrew", TOOL, {"turns_required": 2.0})
    assert isinstance(scene, UnscrewScene)
    m, d = scene.model, scene.data
    friction = float(m.dof_frictionloss[scene.turn_dof])
    d.qpos[scene.turn_qpos] = 2.0 * math.pi * 1.5
    scene.before_step(0.0)
    assert not scene.out
    assert scene.metrics() == pytest.approx({"screw_turns": 1.5, "screw_out": 0.0})
    d.qpos[scene.turn_qpos] = 2.0 * math.pi * 2.0
    scene.before_step(0.001)
    assert scene.out
    assert d.eq_active[scene.thread_eq] == 0  # no longer rising with the turn
    assert m.dof_frictionloss[scene.turn_dof] == pytest.approx(0.1 * friction)
    low, _ = m.jnt_range[scene.rise_joint]
    assert low == pytest.approx(float(d.qpos[scene.rise_qpos]) + 1e-6)  # cannot go back in
    # turning the loose screw further unscrews nothing
    d.qpos[scene.turn_qpos] = 2.0 * math.pi * 3.0
    assert scene.metrics() == {"screw_turns": 2.0, "screw_out": 1.0}


def _thread_row(scene: UnscrewScene) -> tuple[np.ndarray, float]:
    """The thread's constraint row J (nv,) [m/rad, 1] and its inverse inertia J M⁻¹ Jᵀ [1/kg]."""
    m, d = scene.model, scene.data
    pitch = 0.5e-3  # the shipped skill's pitch_mm
    j = np.zeros(m.nv)
    j[m.jnt_dofadr[scene.rise_joint]] = 1.0
    j[scene.turn_dof] = -pitch / (2.0 * math.pi)
    m_inv_j = np.zeros(m.nv)
    mujoco.mj_solveM(m, d, m_inv_j.reshape(1, -1), j.reshape(1, -1))
    return j, float(j @ m_inv_j)


def test_the_thread_is_as_stiff_as_its_impedance_says() -> None:
    # MuJoCo's regularisation R of the thread's row is (1 − d)/d times the row's inverse inertia,
    # d from its solimp: not an estimate that misses the pitch coefficient by orders of magnitude
    scene = build_scene("unscrew", TOOL, {})
    m, d = scene.model, scene.data
    mujoco.mj_forward(m, d)
    rows = [
        i
        for i in range(d.nefc)
        if d.efc_type[i] == mujoco.mjtConstraint.mjCNSTR_EQUALITY and d.efc_id[i] == scene.thread_eq
    ]
    assert len(rows) == 1
    _, a = _thread_row(scene)
    imp = float(m.eq_solimp[scene.thread_eq][0])
    assert d.efc_R[rows[0]] == pytest.approx((1.0 - imp) / imp * a, rel=0.05)


def test_the_thread_holds_a_pressed_screw_while_it_turns() -> None:
    # the arm held still (its bias forces applied), the head pressed with 5 N along −z and the
    # hinge driven 0.5 mNm above its breakaway friction: the screw turns out about 2.4 rad in
    # 0.7 s, and its rise follows the turn within 1 µm at every step (a hard thread: a joint
    # equality written rise = pitch/2π · turn gave 0.2 mm here)
    scene = build_scene("unscrew", TOOL, {})
    m, d = scene.model, scene.data
    screw = m.body("screw").id
    breakaway = float(m.dof_frictionloss[scene.turn_dof])
    pitch = 0.5e-3  # [m]
    worst = 0.0
    for _ in range(700):
        mujoco.mj_forward(m, d)
        d.qfrc_applied[:] = 0.0
        d.qfrc_applied[:7] = d.qfrc_bias[:7]
        d.qfrc_applied[scene.turn_dof] = breakaway + 5e-4
        d.xfrc_applied[screw] = [0.0, 0.0, -5.0, 0.0, 0.0, 0.0]
        mujoco.mj_step(m, d)
        rise, turn = d.qpos[scene.rise_qpos], d.qpos[scene.turn_qpos]
        worst = max(worst, abs(float(rise - pitch / (2.0 * math.pi) * turn)))
    assert d.qpos[scene.turn_qpos] > 2.0  # [rad]
    assert worst < 1e-6  # [m]
