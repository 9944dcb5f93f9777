"""The simulated force/torque sensing: the wrench the tool exerts on the world."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from tactile_dsl.language.compiler import load_skill
from tactile_dsl.sim.table import table_scene


def test_resting_on_the_table_the_tool_pushes_down_with_its_weight_share() -> None:
    tool = load_skill("skills/unscrew.yaml").tool
    scene = table_scene(tool, gap=0.0)
    m, d = scene.model, scene.data
    out = np.zeros(6)
    # hold the arm with gravity compensation plus a known downward push of 4 N at the tip
    for _ in range(1500):
        mujoco.mj_forward(m, d)
        jp, jr = np.zeros((3, 7)), np.zeros((3, 7))
        mujoco.mj_jacSite(m, d, jp, jr, scene.tip_site)
        d.ctrl[:] = d.qfrc_bias[:7] + jp.T @ np.array([0.0, 0.0, -4.0]) - 1.0 * d.qvel[:7]
        mujoco.mj_step(m, d)
    scene.sensor.read(d, out)
    assert out[2] == pytest.approx(-4.0, abs=0.05)  # pushes down on the table
    assert np.abs(out[:2]).max() < 0.1
    assert d.ncon > 0


def test_reading_efc_force_matches_mj_contact_force() -> None:
    tool = load_skill("skills/unscrew.yaml").tool
    scene = table_scene(tool, gap=0.0)
    m, d = scene.model, scene.data
    for _ in range(300):
        jp, jr = np.zeros((3, 7)), np.zeros((3, 7))
        mujoco.mj_jacSite(m, d, jp, jr, scene.tip_site)
        d.ctrl[:] = d.qfrc_bias[:7] + jp.T @ np.array([1.5, -0.8, -6.0]) + jr.T @ [0.0, 0.0, 0.02]
        mujoco.mj_step(m, d)
    fast = scene.sensor.read(d, np.zeros(6))
    slow = np.zeros(6)
    tip = d.site_xpos[scene.tip_site]
    f6 = np.zeros(6)
    tool_body = m.body("tool").id
    for i in range(d.ncon):
        c = d.contact[i]
        on1 = m.geom_bodyid[c.geom1] == tool_body
        on2 = m.geom_bodyid[c.geom2] == tool_body
        if on1 == on2:
            continue
        mujoco.mj_contactForce(m, d, i, f6)
        frame = c.frame.reshape(3, 3)
        s = 1.0 if on1 else -1.0
        f = s * frame.T @ f6[:3]
        slow[:3] += f
        slow[3:] += np.cross(c.pos - tip, f) + s * frame.T @ f6[3:]
    assert d.ncon > 0
    np.testing.assert_allclose(fast, slow, atol=1e-9)
