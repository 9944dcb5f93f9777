"""Wilson intervals and the per-cell statistics."""

from __future__ import annotations

import math

import pytest

from tactile_dsl.sweep.plan import Cell
from tactile_dsl.sweep.record import RunRecord
from tactile_dsl.sweep.stats import cell_stats, wilson


@pytest.mark.parametrize(
    ("k", "n", "low", "high"),
    [
        # Wilson's score interval at z = 1.96 (Newcombe 1998, Table I: 0/10 and 10/10 ...)
        (0, 10, 0.0, 0.2775),
        (10, 10, 0.7225, 1.0),
        (5, 5, 0.5655, 1.0),
        (1, 2, 0.0945, 0.9055),
        (81, 263, 0.2553, 0.3662),
    ],
)
def test_wilson_interval_matches_published_values(k: int, n: int, low: float, high: float):
    lo, hi = wilson(k, n)
    assert lo == pytest.approx(low, abs=5e-4) and hi == pytest.approx(high, abs=5e-4)


def test_wilson_interval_of_no_runs_says_nothing() -> None:
    assert wilson(0, 0) == (0.0, 1.0)


def _summary(
    success: bool, peak: float, over: int = 0, reason: str = "", agrees: bool = True
) -> dict:
    return {
        "success": success,
        "reason": reason,
        "sim_time_s": 10.0,
        "contact_force_n": {
            "max": peak,
            "mean_apply": 5.0,
            "std_apply": 0.1,
            "steps_over_limit": over,
        },
        "limits": {"torque_clipped_steps": 0, "torque_rate_clipped_steps": 3},
        "force_tracking": {"error_rms_percent": 4.0, "rho_mean": 1.0},
        "ground_truth": {"agrees": agrees},
    }


def test_cells_count_successes_failures_errors_and_limits() -> None:
    cells = [Cell(0, (("scene.k", 1.0),)), Cell(1, (("scene.k", 2.0),))]
    recs = [
        RunRecord("a", 0, 1, {"scene.k": 1.0}, "done", _summary(True, 6.0)),
        RunRecord("b", 0, 2, {"scene.k": 1.0}, "done", _summary(False, 9.0, over=2)),
        RunRecord("c", 0, 3, {"scene.k": 1.0}, "crashed", None, "killed by SIGKILL"),
        RunRecord("d", 1, 1, {"scene.k": 2.0}, "error", None, "refused"),
        RunRecord(
            "e", 1, 2, {"scene.k": 2.0}, "done", _summary(False, 1.0, 0, "limits.timeout", False)
        ),
        RunRecord("z", 7, 2, {"scene.k": 9.0}, "done", _summary(True, 1.0)),  # not this plan's
    ]
    a, b = cell_stats(cells, 3, recs)
    assert (a.runs, a.successes, a.crashed, a.errors) == (3, 1, 1, 0)
    assert a.rate == pytest.approx(1 / 3, abs=1e-4)
    assert (a.low, a.high) == pytest.approx(wilson(1, 3), abs=1e-4)
    assert (a.peak_force_mean_n, a.peak_force_max_n) == (7.5, 9.0)
    assert (a.over_force_limit_runs, a.torque_rate_clipped_runs, a.truth_disagrees) == (1, 2, 0)
    assert (b.runs, b.successes, b.errors, b.limit_stopped_runs, b.planned) == (2, 0, 1, 1, 3)
    assert b.truth_disagrees == 1
    assert b.rate == 0.0 and not math.isnan(b.high)
