"""The plant's physics as a run builds it: the arm's joint friction (Gaz et al.'s sigmoid),
which the controller does not know, turns a joint pushed below its saturation at the velocity
the identified model gives and lets it accelerate above; the masses differ from the
controller's model by the stated fractions."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from tactile_dsl.plant import (
    PANDA_COULOMB_FRICTION_NM,
    PANDA_FRICTION_PHI1,
    PANDA_FRICTION_PHI2,
    PANDA_FRICTION_PHI3,
    plant_named,
)
from tactile_dsl.run import RunOptions, prepare
from tactile_dsl.sim.plant_physics import LINK_BODIES, TOOL_BODY

from ..conftest import ROOT

LEVER = ROOT / "skills" / "lever.yaml"


def _joint7_speed(overrides: list[str], extra_nm: float) -> float:
    """Joint 7's mean speed [rad/s] over the last 0.1 s of 0.4 s with gravity and Coriolis
    held exactly, ``extra_nm`` more torque on it and the plant's joint friction applied as the
    MuJoCo backend applies it."""
    _, scene = prepare(LEVER, RunOptions(overrides))
    m, d = scene.model, scene.data
    mujoco.mj_forward(m, d)
    friction = scene.joint_friction
    for k in range(400):
        if k == 300:
            q0 = float(d.qpos[6])
        d.ctrl[:7] = d.qfrc_bias[:7]
        d.ctrl[6] += extra_nm
        if friction is not None:
            friction.apply(d.qvel[:7], d.qfrc_applied[:7])
        mujoco.mj_step(m, d)
    return abs(float(d.qpos[6]) - q0) / 0.1


def _sigmoid_speed(torque: float) -> float:
    """The q̇ > 0 at which joint 7's identified friction equals ``torque`` [Nm]."""
    p1, p2, p3 = PANDA_FRICTION_PHI1[6], PANDA_FRICTION_PHI2[6], PANDA_FRICTION_PHI3[6]
    level = torque + p1 / (1.0 + math.exp(-p2 * p3))
    return -math.log(p1 / level - 1.0) / p2 - p3


def test_joint_friction_follows_the_identified_sigmoid() -> None:
    limit = PANDA_COULOMB_FRICTION_NM[6]  # φ1/2 = 0.28 Nm
    _, ideal = prepare(LEVER, RunOptions())
    assert ideal.joint_friction is None
    _, real = prepare(LEVER, RunOptions(plant="realistic"))
    assert real.joint_friction is not None
    np.testing.assert_allclose(real.joint_friction.torque(np.zeros(7)), 0.0, atol=1e-12)
    assert _joint7_speed([], 0.5 * limit) > 1.0  # no friction: half of it spins the joint up
    # with friction: a steady turn at the sigmoid's speed for that torque (0.10 rad/s), 10 %
    steady = _joint7_speed(["plant.joint_friction_scale=1"], 0.5 * limit)
    assert steady == pytest.approx(_sigmoid_speed(0.5 * limit), rel=0.1)
    # above the saturation it gives way: the joint accelerates well past the sigmoid's range
    assert _joint7_speed(["plant.joint_friction_scale=1"], 1.5 * limit) > 1.0


def test_the_masses_differ_from_the_model_by_the_stated_fractions() -> None:
    _, nominal = prepare(LEVER, RunOptions())
    _, real = prepare(LEVER, RunOptions(plant="realistic", seed=3))
    p = plant_named("realistic")
    for name in LINK_BODIES:
        a, b = nominal.model.body(name), real.model.body(name)
        ratio = float(b.mass[0] / a.mass[0])
        assert abs(ratio - 1.0) == pytest.approx(p["link_mass_error"], rel=1e-9), name
        np.testing.assert_allclose(b.inertia, ratio * a.inertia, rtol=1e-9)
    a, b = nominal.model.body(TOOL_BODY), real.model.body(TOOL_BODY)
    assert abs(float(b.mass[0] / a.mass[0]) - 1.0) == pytest.approx(p["tool_mass_error"])
    assert float(np.linalg.norm(b.ipos - a.ipos)) == pytest.approx(p["tool_com_error_m"])
    # the start state is the nominal one (the constants were recomputed on a scratch state)
    np.testing.assert_array_equal(real.data.qpos[:7], nominal.data.qpos[:7])
    # seeded: the same seed draws the same errors, another seed others
    _, again = prepare(LEVER, RunOptions(plant="realistic", seed=3))
    _, other = prepare(LEVER, RunOptions(plant="realistic", seed=4))
    np.testing.assert_array_equal(again.model.body_mass, real.model.body_mass)
    assert not np.array_equal(other.model.body_ipos, real.model.body_ipos)


def test_a_torque_command_reaches_the_joints_whole_cycles_late() -> None:
    from tactile_dsl.backends.mujoco_backend import MuJoCoBackend

    _, scene = prepare(LEVER, RunOptions(["plant.command_delay_cycles=2"]))
    backend = MuJoCoBackend(scene)
    backend.connect()
    backend.start()
    hold = scene.data.qfrc_bias[:7].copy()
    applied = []
    for k in range(6):
        backend.write(hold + 0.01 * k)  # commands 0, 1, ..., 5 (as offsets)
        applied.append(round(float((scene.data.ctrl[0] - hold[0]) / 0.01)))
        backend.read()
    backend.stop()
    # the first command holds the arm until the delayed ones arrive; then each 2 cycles late
    assert applied == [0, 0, 0, 1, 2, 3]
    _, ideal = prepare(LEVER, RunOptions())
    assert ideal.plant["command_delay_cycles"] == 0.0
