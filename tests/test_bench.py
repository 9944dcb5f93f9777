"""``tskill bench`` runs and reports its figures (timings are checked in benchmarks, not here)."""

from __future__ import annotations

import json

from tactile_dsl.cli.app import app
from typer.testing import CliRunner

from tactile_dsl.bench import run_bench

KEYS = {
    "mj_step_us",
    "control_step_us",
    "control_to_mj_step_ratio",
    "control_step_p99_us",
    "control_step_p999_us",
    "closed_loop_step_us",
    "closed_loop_to_mj_step_ratio",
    "replayed_mj_step_us",
    "franka_path_control_step_p999_us",
    "franka_path_cycle_p999_us",
    "franka_path_cycles",
    "franka_path_cycles_over_1ms",
}


def test_bench_measures_a_panda_pressing_a_table() -> None:
    r = run_bench(repeats=2, steps=200, franka_cycles=2000)
    assert r.mj_step_us > 0 and r.control_step_us > 0
    assert r.control_step_p999_us >= r.control_step_p99_us > 0
    assert 3.0 < r.contact_force_n < 8.0  # it really is pressing
    # the closed loop includes an mj_step and a control step
    assert r.closed_loop_step_us > max(r.replayed_mj_step_us, r.control_step_us)
    # each cycle holds its control step (the stand-in's own time left out of the cycle)
    assert r.franka_path_cycle_p999_us >= r.franka_path_control_step_p999_us > 0
    assert r.franka_path_cycles == 2000 and 0 <= r.franka_path_cycles_over_1ms <= 2000


def test_bench_json_keys_are_stable() -> None:
    short = ["--repeats", "1", "--steps", "200", "--franka-cycles", "1000"]
    result = CliRunner().invoke(app, ["bench", "--json", *short])
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert set(report) >= KEYS
    # what it ran on, beside the ratios
    assert report["machine"]["cpu_model"] and report["machine"]["usable_cores"] >= 1
    assert report["validate_s"] > 0  # start-up measured by default
    assert report["start_to_first_step_s"] is None or report["start_to_first_step_s"] > 0
    text = CliRunner().invoke(app, ["bench", *short, "--no-startup"])
    assert text.exit_code == 0 and "machine: " in text.output
    assert "start-up" not in text.output
    # the targets, each with its figure (the start-up's not measured here)
    assert "targets" in text.output and "closed loop / mj_step" in text.output
    assert "not measured" in text.output
