"""The lever scene's snap fit: a detent torque that fades to nothing over snap_angle_deg."""

from __future__ import annotations

import math

import pytest

from tactile_dsl.language.compiler import load_skill
from tactile_dsl.sim.scenes import build_scene
from tactile_dsl.sim.scenes.lever import LeverScene

from ...conftest import ROOT

TOOL = load_skill(ROOT / "skills" / "lever.yaml").tool


@pytest.mark.parametrize(
    ("opened_deg", "hold_nm"), [(1.0, 0.15), (2.0, 0.1), (4.0, 0.0), (9.0, 0.0)]
)
def test_the_snap_fit_holds_the_lid_until_it_gives(opened_deg: float, hold_nm: float) -> None:
    scene = build_scene("lever", TOOL, {"snap_torque_nm": 0.2, "snap_angle_deg": 4.0})
    assert isinstance(scene, LeverScene)
    scene.data.qpos[scene.lid_qpos] = -math.radians(opened_deg)  # opening is negative
    scene.before_step(0.0)
    assert scene.data.qfrc_applied[scene.lid_dof] == pytest.approx(hold_nm)
    assert scene.metrics()["lid_angle"] == pytest.approx(math.radians(opened_deg))
