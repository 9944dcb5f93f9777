"""The Panda in pinocchio (controller) and MuJoCo (plant): one model, to 1e-9."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from tactile_dsl.language.compiler import load_skill
from tactile_dsl.panda_limits import Q_MAX_RAD, Q_MIN_RAD, TAU_MAX_NM
from tactile_dsl.robot.panda import JOINT_NAMES, TIP_FRAME, build_pinocchio, mujoco_panda_spec

from ..conftest import SKILLS

TOL = 1e-9


@pytest.fixture(scope="module", params=[p.stem for p in SKILLS])
def models(request: pytest.FixtureRequest):  # type: ignore[no-untyped-def]
    tool = load_skill(f"skills/{request.param}.yaml").tool
    m = mujoco_panda_spec(tool).compile()
    return tool, m, mujoco.MjData(m), build_pinocchio(tool)


def test_kinematics_and_dynamics_agree_for_random_configurations(models) -> None:  # type: ignore[no-untyped-def]
    _, m, d, p = models
    rng = np.random.default_rng(7)
    site = m.site(TIP_FRAME).id
    for _ in range(25):
        q = rng.uniform(Q_MIN_RAD, Q_MAX_RAD)
        v = rng.normal(0.0, 1.0, 7)
        d.qpos[:] = q
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        pin.forwardKinematics(p.model, p.data, q)
        pin.updateFramePlacements(p.model, p.data)
        tip = p.data.oMf[p.tip_frame]
        np.testing.assert_allclose(tip.translation, d.site_xpos[site], atol=TOL)
        np.testing.assert_allclose(tip.rotation, d.site_xmat[site].reshape(3, 3), atol=TOL)
        jp, jr = np.zeros((3, 7)), np.zeros((3, 7))
        mujoco.mj_jacSite(m, d, jp, jr, site)
        pin.computeJointJacobians(p.model, p.data, q)
        J = pin.getFrameJacobian(p.model, p.data, p.tip_frame, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(J[:3], jp, atol=TOL)
        np.testing.assert_allclose(J[3:], jr, atol=TOL)
        M = np.zeros((7, 7))
        mujoco.mj_fullM(m, d, M)
        np.testing.assert_allclose(pin.crba(p.model, p.data, q), M, atol=TOL)
        np.testing.assert_allclose(
            pin.computeGeneralizedGravity(p.model, p.data, q), d.qfrc_bias, atol=TOL
        )
        d.qvel[:] = v
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(
            pin.nonLinearEffects(p.model, p.data, q, v), d.qfrc_bias, atol=TOL
        )


def test_plant_has_the_pandas_limits_torque_motors_and_no_fingers(models) -> None:  # type: ignore[no-untyped-def]
    tool, m, _, p = models
    assert m.nq == m.nv == m.nu == 7
    names = {m.body(i).name for i in range(m.nbody)}
    assert not any("finger" in n or "hand" in n for n in names)
    assert "tool" in names
    np.testing.assert_allclose(m.jnt_range[:, 0], Q_MIN_RAD)
    np.testing.assert_allclose(m.jnt_range[:, 1], Q_MAX_RAD)
    for i, (name, tau) in enumerate(zip(JOINT_NAMES, TAU_MAX_NM, strict=True)):
        assert m.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT
        assert m.joint(m.actuator_trnid[i, 0]).name == name
        np.testing.assert_allclose(m.actuator_ctrlrange[i], [-tau, tau])
        assert m.actuator_gainprm[i, 0] == 1.0 and m.actuator_biastype[i] == 0
    assert m.body("tool").mass[0] == pytest.approx(tool.mass)
    robot_mass = sum(float(m.body_mass[i]) for i in range(m.nbody))
    assert robot_mass == pytest.approx(sum(i.mass for i in p.model.inertias), abs=1e-12)


def test_tool_tip_frame_is_where_the_skill_says(models) -> None:  # type: ignore[no-untyped-def]
    tool, _, _, p = models
    q = np.zeros(7)
    pin.forwardKinematics(p.model, p.data, q)
    pin.updateFramePlacements(p.model, p.data)
    flange, tip = p.data.oMf[p.flange_frame], p.data.oMf[p.tip_frame]
    np.testing.assert_allclose(flange.actInv(tip).translation, tool.tip_position, atol=1e-12)


def test_pinocchio_fills_the_whole_mass_matrix() -> None:
    """The controller factorises data.M directly (Eigen's LLT reads the lower triangle);
    pinocchio before 4 filled only the upper one. Fail loudly if that ever comes back."""
    p = build_pinocchio(load_skill("skills/unscrew.yaml").tool)
    q = np.array([0.3, -0.4, 0.2, -2.0, 0.1, 1.8, 0.5])
    pin.computeAllTerms(p.model, p.data, q, np.zeros(7))
    np.testing.assert_array_equal(p.data.M, p.data.M.T)
    assert np.abs(np.tril(p.data.M, -1)).max() > 0
