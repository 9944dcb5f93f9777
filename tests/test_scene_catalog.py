"""The scene catalogue: settings checks, the summary's outcome, and the schema derived from it."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest

from tactile_dsl.errors import TskillError
from tactile_dsl.language.schema import json_schema
from tactile_dsl.scene_catalog import (
    METRIC_UNITS,
    SCENE_METRICS,
    SCENE_NAMES,
    SCENE_SETTINGS,
    SCENES,
    SUCCESS_METRICS,
    outcome_of,
    resolve_settings,
)

from .conftest import ROOT


def test_scene_settings_are_range_checked() -> None:
    for scene, name, value in [
        ("unscrew", "pitch_mm", 0.0),
        ("lever", "snap_angle_deg", 0.0),
        ("lever", "snap_torque_nm", -1.0),
        ("cut", "material_threshold_n", -5.0),
        ("cut", "inclination_deg", 60.0),
    ]:
        with pytest.raises(TskillError, match=f"scene.{name}: must lie in"):
            resolve_settings(scene, {name: value})
    with pytest.raises(TskillError, match="must be a finite number"):
        resolve_settings("unscrew", {"pitch_mm": float("nan")})


def test_settings_resolve_to_the_defaults_overlaid() -> None:
    s = resolve_settings("unscrew", {"pitch_mm": 0.7})
    assert s["pitch_mm"] == 0.7
    assert s["turns_required"] == 3.0
    assert set(s) == {x.name for x in SCENE_SETTINGS["unscrew"]}
    with pytest.raises(TskillError, match="the cut scene has no setting 'pitch_mm'"):
        resolve_settings("cut", {"pitch_mm": 0.5})


def test_the_outcome_reports_each_metric_under_its_key_and_unit() -> None:
    out = outcome_of(
        {
            "screw_turns": 1.23456789,
            "screw_out": 1.0,
            "lid_angle": math.pi / 4,
            "cut_depth": 0.0030694581,
            "not_a_metric": 2.5,
        }
    )
    assert out == {
        "screw_turns": 1.234568,
        "screw_out": 1.0,
        "lid_angle_deg": 45.0,
        "cut_depth_mm": 3.069458,
        "not_a_metric": 2.5,
    }


def test_every_metric_has_a_unit_an_outcome_key_and_one_owner() -> None:
    names = [m.name for e in SCENES.values() for m in e.metrics]
    assert len(names) == len(set(names)), "a metric name is reported by two scenes"
    keys = [m.outcome_key for e in SCENES.values() for m in e.metrics]
    assert len(keys) == len(set(keys)), "two metrics share an outcome key"
    for entry in SCENES.values():
        assert entry.metrics, entry.name
        assert sum(m.success for m in entry.metrics) <= 1, entry.name
        assert sum(m.true_force for m in entry.metrics) <= 1, entry.name
        success = entry.success_metric
        assert SCENE_METRICS.get(entry.name) == (success.name if success else None)
        for m in entry.metrics:
            assert m.unit and m.outcome_key and m.description, m
            assert math.isfinite(m.outcome_scale) and m.outcome_scale > 0, m
            assert METRIC_UNITS[m.name] == m.unit
    assert SCENE_NAMES == tuple(SCENES) == tuple(SCENE_SETTINGS)


def test_the_schemas_enums_are_the_catalogues() -> None:
    defs = json_schema()["$defs"]
    assert defs["Simulation"]["properties"]["scene"]["enum"] == list(SCENE_NAMES)
    metric = defs["TruthCheck"]["properties"]["metric"]
    assert metric["enum"] == [m.name for m in SUCCESS_METRICS]
    for m in SUCCESS_METRICS:
        assert f"'{m.name}' [{m.unit}]" in metric["description"]


def test_the_catalogue_and_the_compiler_do_not_load_mujoco() -> None:
    code = (
        "import sys, tactile_dsl.scene_catalog, tactile_dsl.language.compiler; "
        "assert 'mujoco' not in sys.modules, 'mujoco loaded'"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)
