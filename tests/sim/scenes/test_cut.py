"""The cut scene: the depth is the material slide's, and there is no drag before the blade is in."""

from __future__ import annotations

import numpy as np

from tactile_dsl.language.compiler import load_skill
from tactile_dsl.sim.scenes import build_scene
from tactile_dsl.sim.scenes.cut import CutScene

from ...conftest import ROOT

TOOL = load_skill(ROOT / "skills" / "cut.yaml").tool


def test_no_drag_before_the_blade_is_in_and_the_depth_is_the_slides() -> None:
    scene = build_scene("cut", TOOL)
    assert isinstance(scene, CutScene)
    d = scene.data
    d.xfrc_applied[scene.tool_body] = 1.0
    scene.before_step(0.0)
    np.testing.assert_array_equal(d.xfrc_applied[scene.tool_body], 0.0)
    d.qpos[scene.depth_qpos] = -0.004
    assert scene.metrics() == {"cut_depth": 0.004}
    # the blade 3 cm above the material: still no drag
    scene.before_step(0.001)
    np.testing.assert_array_equal(d.xfrc_applied[scene.tool_body], 0.0)
