"""Building scenes through the catalogue: every scene builds with the metrics it lists, the task
pose and the disturbance move the workpiece."""

from __future__ import annotations

import importlib
import math

import numpy as np
import pytest

from tactile_dsl.errors import TskillError
from tactile_dsl.geometry import quat_to_matrix
from tactile_dsl.language.compiler import load_skill
from tactile_dsl.scene_catalog import SCENES
from tactile_dsl.sim.scenes import Scene, build_scene

from ...conftest import ROOT

TOOL = load_skill(ROOT / "skills" / "cut.yaml").tool


@pytest.mark.parametrize("name", list(SCENES))
def test_every_catalogue_scene_has_a_builder_that_builds_it(name: str) -> None:
    entry = SCENES[name]
    assert callable(importlib.import_module(entry.builder).build)
    skill_file = {"surface": "press"}.get(name, name)  # a shipped skill on the scene
    tool = load_skill(ROOT / "skills" / f"{skill_file}.yaml").tool
    scene = build_scene(name, tool)
    assert isinstance(scene, Scene)
    assert scene.name == name
    assert scene.settings == {s.name: s.default for s in entry.settings}
    # the recording's task columns follow this order
    assert list(scene.metric_functions) == [m.name for m in entry.metrics]
    metrics = scene.metrics()
    assert list(metrics) == [m.name for m in entry.metrics]
    assert all(abs(v) < 1e-9 for v in metrics.values()), metrics  # nothing done yet
    assert scene.start_q.shape == (7,)
    np.testing.assert_allclose(scene.data.qpos[:7], scene.start_q)


def test_an_unknown_scene_is_refused_with_the_valid_names() -> None:
    with pytest.raises(TskillError, match=r"unknown scene 'unscrw'; did you mean 'unscrew'\?"):
        build_scene("unscrw", TOOL)
    with pytest.raises(TskillError, match=r"scene.pitch_mm: the cut scene has no setting"):
        build_scene("cut", TOOL, {"pitch_mm": 0.5})


def test_a_task_pose_places_the_workpiece_there() -> None:
    p = np.array([0.52, 0.03, 0.21])
    q = np.array([math.cos(0.1), 0.0, math.sin(0.1), 0.0])
    scene = build_scene("cut", TOOL, {"inclination_deg": 30.0}, task_pose=(p, 2.0 * q))
    np.testing.assert_allclose(scene.task_position, p)
    np.testing.assert_allclose(scene.task_quaternion, q)  # normalised; the inclination ignored
    np.testing.assert_allclose(scene.data.mocap_pos[scene.mocap_id], p)
    np.testing.assert_allclose(scene.perceived_position, p)


def test_a_disturbance_pulls_the_workpiece_away_and_brings_it_back() -> None:
    scene = build_scene("cut", TOOL, {"inclination_deg": 20.0})
    z = quat_to_matrix(scene.task_quaternion)[:, 2]
    scene.schedule_disturbance(1.0, duration=0.3, distance=0.008)
    home = scene.task_position.copy()
    for t, away in [(0.5, 0.0), (1.2, 0.008), (1.35, 0.008), (1.85, 0.004), (3.0, 0.0)]:
        scene.before_step(t)
        np.testing.assert_allclose(
            scene.data.mocap_pos[scene.mocap_id], home - away * z, atol=1e-12, err_msg=str(t)
        )
