"""skills/press.yaml on the surface scene: success by its sensed criterion (the measured force
held), the true contact force (the scene's) tracking f_d within 5 % RMS under the ideal plant
and 10 % under the realistic one, reported beside the measured force; no limit of the Panda is
exceeded."""

from __future__ import annotations

import pytest

from tactile_dsl.run import RunOptions, run_skill
from tactile_dsl.run.summary import RunSummary

from ..conftest import ROOT

PRESS = ROOT / "skills" / "press.yaml"


def _run(plant: str | None, seed: int = 0) -> RunSummary:
    return run_skill(PRESS, RunOptions(out_dir=None, plant=plant, seed=seed)).summary


def _within_limits(s: RunSummary) -> None:
    assert s.success is True and s.warnings == []
    assert s.contact_force_n.steps_over_limit == 0 and s.contact_force_n.max < 15.0
    assert s.limits.torque_clipped_steps == 0 and s.limits.nonfinite_steps == 0
    assert s.contact_losses == 0


def test_ideal_the_true_force_tracks_within_5_percent_and_equals_the_measured() -> None:
    s = _run(None)
    _within_limits(s)
    true, measured = s.true_force_tracking, s.force_tracking
    assert true is not None and measured is not None
    assert true.desired_mean_n == pytest.approx(10.0, abs=1e-3)
    assert true.error_rms_percent < 5.0
    # the ideal plant's wrench is MuJoCo's exact contact wrench: the two agree
    assert true.error_mean_n == pytest.approx(measured.error_mean_n, abs=0.01)
    assert true.error_rms_n == pytest.approx(measured.error_rms_n, abs=0.01)
    # success is sensed: the measured force into the plate held within 9-11 N for 2 s
    assert s.criterion is not None and s.criterion.held and s.criterion.kind == "force_held"
    assert s.ground_truth is None  # the surface scene has no success metric to check it with


@pytest.mark.parametrize("seed", [1, 2])
def test_realistic_the_true_force_tracks_within_10_percent_beside_the_biased_measured(
    seed: int,
) -> None:
    s = _run("realistic", seed)
    _within_limits(s)
    true, measured = s.true_force_tracking, s.force_tracking
    assert true is not None and measured is not None
    assert true.error_rms_percent < 10.0
    # the wrench estimate's 1 N bias: the force the controller holds on its measurement is
    # off the true one by its component along the normal, which shows between the two
    assert abs(true.error_mean_n - measured.error_mean_n) > 0.1
