"""The surface scene: the plate's stiffness is its setting, its friction holds below μ F_n and
gives above it, and its metrics (the true normal force, the path slid, the deflection) are what
the contact does.

The probe is pressed by a floating arm: each step the joints get their bias forces (gravity,
Coriolis) plus Jᵀ of a chosen force at the tool tip, an orientation hold and joint damping, so
that at rest the plate holds exactly that force."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from tactile_dsl.geometry import quat_to_matrix
from tactile_dsl.language.compiler import load_skill
from tactile_dsl.sim.scenes import build_scene
from tactile_dsl.sim.scenes.base import Q_TOOL_DOWN
from tactile_dsl.sim.scenes.surface import TIP_RADIUS, SurfaceScene

from ...conftest import ROOT

TOOL = load_skill(ROOT / "skills" / "press.yaml").tool


def press(
    scene: SurfaceScene, force_task: np.ndarray, steps: int, hold_nm_rad: float = 0.0
) -> None:
    """Push the tool tip with ``force_task`` (3,) [N] in the task frame for ``steps`` ms, its
    orientation held at the start's (pointing down the plate's normal) by ``hold_nm_rad``
    [Nm/rad] (0: free; a tangential push would roll the ball rather than slide it)."""
    m, d = scene.model, scene.data
    rot = scene.task_rotation  # task -> world
    f_world = rot @ force_task
    jac_p, jac_r = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    r0 = rot @ quat_to_matrix(Q_TOOL_DOWN)
    for k in range(steps):
        mujoco.mj_jacSite(m, d, jac_p, jac_r, scene.tip_site)
        r = d.site_xmat[scene.tip_site].reshape(3, 3)
        e = r @ r0.T
        err = 0.5 * np.array([e[2, 1] - e[1, 2], e[0, 2] - e[2, 0], e[1, 0] - e[0, 1]])
        d.qfrc_applied[:7] = (
            d.qfrc_bias[:7]
            + jac_p[:, :7].T @ f_world
            - jac_r[:, :7].T @ (hold_nm_rad * err)
            - 8.0 * d.qvel[:7]
        )
        scene.before_step(k * 1e-3)
        mujoco.mj_step(m, d)


def tip_in_task(scene: SurfaceScene) -> np.ndarray:
    """The tool tip (the ball's centre) in the task frame [m]."""
    p = scene.data.site_xpos[scene.tip_site] - scene.task_position
    return scene.task_rotation.T @ p


@pytest.mark.parametrize(
    ("stiffness", "inclination", "tolerance"),
    [(1e3, 0.0, 0.005), (1e4, 0.0, 0.005), (1e4, 30.0, 0.005), (2e5, 0.0, 0.05)],
)
def test_the_plates_measured_stiffness_is_its_setting(
    stiffness: float, inclination: float, tolerance: float
) -> None:
    """Pressed with 5 and then 15 N, the ball sinks by ΔF / k: within 0.5 % (the contact's own
    compliance, ~4.5e6 N/m in series, makes 0.2 % at 1e4 N/m), within 5 % at the range's top
    (2e5 N/m: 4.3 % softer)."""
    scene = build_scene(
        "surface", TOOL, {"stiffness_n_m": stiffness, "inclination_deg": inclination}
    )
    assert isinstance(scene, SurfaceScene)
    depth = []
    for f in (5.0, 15.0):
        press(scene, np.array([0.0, 0.0, -f]), 6000 if f == 5.0 else 3000)
        depth.append(-(tip_in_task(scene)[2] - TIP_RADIUS))  # the ball's bottom below the top
        m = scene.metrics()
        assert m["contact_force"] == pytest.approx(f, rel=1e-3)
        assert m["plate_deflection"] == pytest.approx(f / stiffness, rel=1e-3)
    measured = 10.0 / (depth[1] - depth[0])
    assert measured == pytest.approx(stiffness, rel=tolerance)
    assert measured <= stiffness  # the contact in series only softens it


def test_the_plate_rests_with_its_top_at_the_task_origin_untouched() -> None:
    scene = build_scene("surface", TOOL, {"inclination_deg": 45.0, "stiffness_n_m": 100.0})
    press(scene, np.zeros(3), 500)  # the arm held where it starts, 40 mm above
    m = scene.metrics()
    assert m == {"contact_force": 0.0, "contact_path": 0.0, "plate_deflection": pytest.approx(0.0)}
    assert abs(m["plate_deflection"]) < 1e-6  # gravity compensated, even on the softest spring


@pytest.mark.parametrize("mu", [0.3, 0.6])
def test_friction_holds_below_mu_times_the_normal_force_and_gives_above(mu: float) -> None:
    """At 10 N normal, a tangential push of 0.8 μ F_n moves the probe under 0.5 mm in 1 s (the
    soft contact's friction creeps, about 0.1-0.3 mm/s there); 1.5 μ F_n slides it more than
    5 mm in 0.5 s, and the path slid counts it (within 2 %)."""
    s = {"friction_coefficient": mu / 1.5, "friction_scale": 1.5}  # the two multiply
    scene = build_scene("surface", TOOL, s)
    assert isinstance(scene, SurfaceScene)
    press(scene, np.array([0.0, 0.0, -10.0]), 3000, 20.0)
    x0 = tip_in_task(scene)[:2].copy()
    path0 = scene.metrics()["contact_path"]
    press(scene, np.array([0.8 * mu * 10.0, 0.0, -10.0]), 1000, 20.0)
    held = float(np.linalg.norm(tip_in_task(scene)[:2] - x0))
    assert held < 5e-4
    x1 = tip_in_task(scene)[:2].copy()
    path1 = scene.metrics()["contact_path"]
    press(scene, np.array([1.5 * mu * 10.0, 0.0, -10.0]), 500, 20.0)
    slid = float(np.linalg.norm(tip_in_task(scene)[:2] - x1))
    assert slid > 0.005
    assert scene.metrics()["contact_path"] - path1 == pytest.approx(slid, rel=0.02)
    assert path1 - path0 == pytest.approx(held, abs=1e-5)
