"""A sweep resumed with its grid widened or its keys reordered counts each kept run under the
cell of its values, not the index it was made under; the same --set in another order resumes."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from tactile_dsl.sweep import build_plan, parse_vary, run_sweep
from tactile_dsl.sweep.executors.base import Executor, OnDone, OnStart
from tactile_dsl.sweep.plan import RunSpec
from tactile_dsl.sweep.record import RunRecord

from ..conftest import ROOT

PRESS = ROOT / "skills" / "press.yaml"


class Fake(Executor):
    """Runs in this process: success when the stiffness is below 10 kN/m."""

    name = "fake"

    def __init__(self) -> None:
        self.made: list[RunSpec] = []

    @property
    def workers(self) -> int:
        return 1

    def describe(self) -> str:
        return "in-process"

    def run(self, specs: Sequence[RunSpec], on_start: OnStart, on_done: OnDone) -> None:
        for spec in specs:
            on_start(spec)
            self.made.append(spec)
            k = dict(spec.values)["scene.stiffness_n_m"]
            summary = {
                "success": k < 10000,
                "reason": "",
                "sim_time_s": 8.0,
                "contact_force_n": {"max": k / 1000, "mean_apply": 10.0, "steps_over_limit": 0},
                "limits": {"torque_clipped_steps": 0, "torque_rate_clipped_steps": 0},
            }
            on_done(
                RunRecord(spec.run_id, spec.cell, spec.seed, dict(spec.values), "done", summary)
            )


def _plan(*varies: str, fixed: tuple[str, ...] = ()):
    return build_plan(PRESS, [parse_vary(v) for v in varies], (1, 2), "realistic", fixed)


def test_kept_runs_count_under_their_values_in_a_widened_grid(tmp_path: Path) -> None:
    first = Fake()
    run_sweep(_plan("scene.stiffness_n_m=5000,20000"), first, tmp_path)
    assert len(first.made) == 4
    again = Fake()
    r = run_sweep(_plan("scene.stiffness_n_m=1000,5000,20000"), again, tmp_path)
    assert (r.held, r.made, len(again.made)) == (4, 2, 2)
    for cell in r.stats:
        k = cell.values["scene.stiffness_n_m"]
        assert cell.runs == 2 and cell.successes == (2 if k < 10000 else 0)
        assert cell.peak_force_max_n == k / 1000
    assert all(rec.cell == r.plan.cells[i // 2].index for i, rec in enumerate(r.records))


def test_the_same_set_in_another_order_resumes(tmp_path: Path) -> None:
    a = ("plant.wrench_noise_n=0.1", "scene.damping_ns_m=50")
    run_sweep(_plan("scene.stiffness_n_m=5000", fixed=a), Fake(), tmp_path)
    again = Fake()
    r = run_sweep(_plan("scene.stiffness_n_m=5000", fixed=a[::-1]), again, tmp_path)
    assert (r.held, again.made) == (2, [])
