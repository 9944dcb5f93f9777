"""The unscrew scene's thread: it runs out after turns_required turns and leaves a loose screw."""

from __future__ import annotations

import math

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
