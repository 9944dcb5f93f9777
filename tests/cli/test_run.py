"""``tskill run``, ``export`` and ``plot`` through typer's CliRunner: exit codes and outputs."""

from __future__ import annotations

import json
from pathlib import Path

from tactile_dsl.cli.app import EXIT_FAILED, EXIT_WARNED, app
from typer.testing import CliRunner

from ..conftest import ROOT

runner = CliRunner()
CUT = str(ROOT / "skills" / "cut.yaml")


def test_a_success_above_the_contact_force_limit_is_not_a_plain_success(tmp_path: Path) -> None:
    """The unscrew skill without its guarded approach touches down at the DMP's own speed and
    peaks above max_contact_force for a few steps (the guard stops a run only when 5 ms in a row
    stay above): the screw still turns, but the run says so and exits 4."""
    text = (ROOT / "skills" / "unscrew.yaml").read_text()
    text = text.replace("    approach: {speed: 0.005, distance: 0.018}\n", "    approach: null\n")
    skill = tmp_path / "unscrew.yaml"
    skill.write_text(text)
    args = ["run", str(skill), "--out", str(tmp_path / "run"), "--json"]
    result = runner.invoke(app, [*args, "--set", "params.rise_to_remove=0.00015"])
    assert result.exit_code == EXIT_WARNED, result.output
    summary = json.loads(result.stdout)
    assert summary["success"] is True and summary["contact_force_n"]["max"] > 15.0
    assert len(summary["warnings"]) == 1
    assert "exceeded limits.max_contact_force (15 N) for " in summary["warnings"][0]
    assert "warning: the contact force exceeded" in result.stderr


def test_run_succeeds_with_exit_0_and_writes_the_run_record(tmp_path: Path) -> None:
    result = runner.invoke(app, ["run", CUT, "--out", str(tmp_path), "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    for key in (
        "skill",
        "backend",
        "success",
        "outcome",
        "phases",
        "contact_force_n",
        "contact_losses",
        "recoveries",
        "limits",
        "sim_time_s",
        "wall_time_s",
        "real_time_factor",
    ):
        assert key in summary, key
    assert summary["backend"] == "mujoco" and summary["outcome"]["cut_depth_mm"] >= 3.0
    assert {"id", "kind", "start_s", "end_s", "attempts"} <= set(summary["phases"][0])
    assert set(summary["limits"]) >= {
        "torque_clipped_steps",
        "torque_rate_clipped_steps",
        "max_torque_ratio",
    }
    assert json.loads((tmp_path / "summary.json").read_text()) == summary
    assert (tmp_path / "plot.png").stat().st_size > 10_000


def test_run_that_fails_its_criterion_exits_3(tmp_path: Path) -> None:
    result = runner.invoke(
        app, ["run", CUT, "--out", str(tmp_path), "--set", "scene.material_threshold_n=12"]
    )
    assert result.exit_code == EXIT_FAILED
    assert "failed" in result.output


def test_invalid_input_exits_1_without_traceback(tmp_path: Path) -> None:
    for args in (
        ["run", str(ROOT / "tests" / "corpus" / "unknown_kind.yaml")],
        ["run", CUT, "--set", "scene.no_such=1", "--out", str(tmp_path)],
        ["run", CUT, "--set", "params.press_stiffnes=[0, 0, 1]", "--out", str(tmp_path)],
        ["run", CUT, "--disturb", "earthquake@3", "--out", str(tmp_path)],
        ["run", CUT, "--viewer", "--out", str(tmp_path)],
    ):
        result = runner.invoke(app, args, env={"DISPLAY": "", "WAYLAND_DISPLAY": ""})
        assert result.exit_code == 1, (args, result.output)
        assert "Traceback" not in result.output, args


def test_scene_setting_errors_name_the_valid_ones(tmp_path: Path) -> None:
    result = runner.invoke(
        app, ["run", CUT, "--set", "scene.material_treshold_n=4", "--out", str(tmp_path)]
    )
    assert result.exit_code == 1
    assert "did you mean 'material_threshold_n'" in result.output


def test_export_and_plot_a_run(tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    assert runner.invoke(app, ["run", CUT, "--out", str(run_dir)]).exit_code == 0
    csv = tmp_path / "cut.csv"
    result = runner.invoke(app, ["export", str(run_dir), "--csv", str(csv)])
    assert result.exit_code == 0, result.output
    header = csv.read_text().splitlines()[0].split(",")
    assert header == [
        "t",
        "x",
        "y",
        "z",
        "qw",
        "qx",
        "qy",
        "qz",
        "fx",
        "fy",
        "fz",
        "mx",
        "my",
        "mz",
        "fd_x",
        "fd_y",
        "fd_z",
        "primitive",
        "mu",
        "rho",
        "cut_depth",
        "cut_length",
    ]
    svg = tmp_path / "cut.svg"
    result = runner.invoke(app, ["plot", str(run_dir / "recording.tsrec"), "-o", str(svg)])
    assert result.exit_code == 0, result.output
    assert svg.read_text().lstrip().startswith("<?xml")
    assert runner.invoke(app, ["plot", str(tmp_path / "nowhere")]).exit_code == 1


def test_the_plant_is_chosen_on_the_command_line_and_recorded(tmp_path: Path) -> None:
    """--plant realistic --seed K: the summary names the plant and its knobs, and the task frame
    the policy was told is the misperceived one (3 mm off the scene's own); a knob that does
    not exist, or a plant on a robot, is refused naming it."""
    lever = str(ROOT / "skills" / "lever.yaml")
    args = ["run", lever, "--plant", "realistic", "--seed", "3", "--json"]
    r = runner.invoke(
        app, [*args, "--out", str(tmp_path / "a"), "--set", "plant.wrench_noise_n=0.2"]
    )
    assert r.exit_code in (0, 3, 4), r.output
    s = json.loads(r.stdout)
    assert s["plant"]["name"] == "realistic+" and s["plant"]["wrench_noise_n"] == 0.2
    ideal = runner.invoke(app, ["run", lever, "--json", "--out", str(tmp_path / "b")])
    true_p = json.loads(ideal.stdout)["task_frame"]["position"]
    off = sum((a - b) ** 2 for a, b in zip(s["task_frame"]["position"], true_p, strict=True))
    assert abs(off**0.5 - 0.003) < 2e-6  # rounded to 1 µm in the summary
    bad = runner.invoke(app, ["run", lever, "--set", "plant.nope=1", "--out", str(tmp_path / "c")])
    assert bad.exit_code == 1 and "plant.nope: no such plant setting" in bad.output
    robot = runner.invoke(
        app, ["run", lever, "--plant", "realistic", "--backend", "franka", "--robot-ip", "sim"]
    )
    assert robot.exit_code == 1 and "--plant and --set plant.*" in robot.output, robot.output
