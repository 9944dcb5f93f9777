"""The hardware path: the preflight (its checks and record), the Franka run through the
pylibfranka stand-in, refused without a preflight of the same file and parameters, and the dry
run with zero torque commands."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from tactile_dsl.cli.app import app
from typer.testing import CliRunner

from tactile_dsl.recording import read_recording

from .conftest import ROOT

UNSCREW = str(ROOT / "skills" / "unscrew.yaml")


@pytest.fixture
def store(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("TSKILL_PREFLIGHT_DIR", str(tmp_path / "preflight"))
    return tmp_path / "preflight"


def test_unscrew_through_the_franka_backend_after_a_preflight(store: Path, tmp_path: Path) -> None:
    r = CliRunner().invoke(app, ["run", UNSCREW, "--backend", "franka", "--robot-ip", "sim"])
    assert r.exit_code == 1 and "no passed preflight" in r.output and "Traceback" not in r.output
    r = CliRunner().invoke(app, ["preflight", UNSCREW, "--json"])
    assert r.exit_code == 0, r.output
    report = json.loads(r.output)
    assert report["passed"] and len(list(store.glob("*.json"))) == 1
    margins = {c["check"]: c for c in report["checks"]}
    assert margins["contact force against the reflex threshold"]["margin"] > 0
    out = tmp_path / "run"
    r = CliRunner().invoke(
        app,
        ["run", UNSCREW, "--backend", "franka", "--robot-ip", "sim", "--out", str(out), "--json"],
    )
    assert r.exit_code == 0, r.output
    s = json.loads(r.output)
    assert s["backend"] == "franka" and s["success"], s["reason"]
    assert 4.0 <= s["contact_force_n"]["mean_apply"] <= 6.0
    assert s["limits"]["max_torque_ratio"] <= 1.0
    assert s["timing"]["cycles"] == round(s["sim_time_s"] * 1000)
    # the same with the robot's own dynamics model (libfranka's Model) in the controller
    r = CliRunner().invoke(
        app,
        ["run", UNSCREW, "--backend", "franka", "--robot-ip", "sim", "--dynamics", "libfranka"]
        + ["--out", str(tmp_path / "run-model"), "--json"],
    )
    assert r.exit_code == 0, r.output
    m = json.loads(r.output)
    assert m["success"] and m["dynamics"] == "libfranka", m["reason"]
    assert abs(m["contact_force_n"]["mean_apply"] - s["contact_force_n"]["mean_apply"]) < 0.2
    r = CliRunner().invoke(app, ["run", UNSCREW, "--dynamics", "libfranka"])
    assert r.exit_code == 1 and "go with --backend franka" in r.output
    # a different parameter is a different skill: its own preflight is needed
    r = CliRunner().invoke(
        app,
        [
            "run",
            UNSCREW,
            "--backend",
            "franka",
            "--robot-ip",
            "sim",
            "--set",
            "params.press_force=6",
        ],
    )
    assert r.exit_code == 1 and "--set params.press_force=6" in r.output


def test_a_failing_skill_fails_its_preflight_and_is_not_recorded(store: Path) -> None:
    r = CliRunner().invoke(app, ["preflight", UNSCREW, "--set", "params.press_force=1.5"])
    assert r.exit_code == 3
    assert "EXCEEDED" in r.output
    assert not list(store.glob("*.json")) if store.exists() else True


def test_the_dry_run_commands_zero_torque(
    store: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from tactile_dsl.backends import franka_standin

    sent: list[float] = []
    real_write = franka_standin.ActiveControlBase.writeOnce

    def write(self: franka_standin.ActiveControlBase, arg0: franka_standin.Torques) -> None:
        sent.append(max(abs(v) for v in arg0.tau_J))
        real_write(self, arg0)

    monkeypatch.setattr(franka_standin.ActiveControlBase, "writeOnce", write)
    lever = str(ROOT / "skills" / "lever.yaml")
    assert CliRunner().invoke(app, ["preflight", lever]).exit_code == 0
    out = tmp_path / "dry"
    r = CliRunner().invoke(
        app,
        [
            "run",
            lever,
            "--backend",
            "franka",
            "--robot-ip",
            "sim",
            "--dry-run",
            "--out",
            str(out),
            "--json",
        ],
    )
    s = json.loads(r.output)
    assert s["dry_run"] and not s["success"]  # nothing moved the lid
    assert len(sent) > 1000 and max(sent) == 0.0  # every command sent was zero torque
    rec = read_recording(out)
    xyz = np.column_stack([rec.column(c) for c in ("x", "y", "z")])
    # the arm floats where it was (the robot compensates its gravity; nothing else is sent)
    assert np.abs(xyz - xyz[0]).max() < 2e-3


def test_a_robot_needs_a_task_pose_and_a_real_address_fails_clearly(
    store: Path, tmp_path: Path
) -> None:
    assert CliRunner().invoke(app, ["preflight", UNSCREW]).exit_code == 0
    r = CliRunner().invoke(
        app,
        [
            "run",
            UNSCREW,
            "--backend",
            "franka",
            "--robot-ip",
            "192.0.2.1",
            "--out",
            str(tmp_path / "a"),
        ],
    )
    assert r.exit_code == 1 and "--task-pose" in r.output
    r = CliRunner().invoke(
        app,
        [
            "run",
            UNSCREW,
            "--backend",
            "franka",
            "--robot-ip",
            "192.0.2.1",
            "--task-pose",
            "0.5,0,0.1,1,0,0,0",
            "--out",
            str(tmp_path / "b"),
        ],
    )
    assert r.exit_code == 1, r.output  # no robot there: nothing ran, clearly said
    assert "cannot connect to the robot at 192.0.2.1" in r.output and "Traceback" not in r.output
    assert not (tmp_path / "b" / "recording.tsrec").exists()


def test_review_regressions_of_the_hardware_path(
    store: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The end effector must be set to the tool tip (else nothing moves); SIGINT stops the robot
    with motion_finished and writes the summary; what changes the run changes the preflight's
    key; simulation-only options are refused on a robot."""
    from tactile_dsl.backends import franka_standin
    from tactile_dsl.backends.base import BackendError
    from tactile_dsl.backends.franka_backend import FrankaBackend
    from tactile_dsl.compiler import load_skill
    from tactile_dsl.robot.panda import build_pinocchio
    from tactile_dsl.runner import RunOptions, run_on_backend
    from tactile_dsl.sim.scenes import build_scene

    skill = load_skill(UNSCREW)
    scene = build_scene("unscrew", skill.tool)
    franka_standin.serve("sim-ee", scene, build_pinocchio(skill.tool))
    # Desk's Franka Hand left as the end effector: refused before any motion
    monkeypatch.setattr(franka_standin.Robot, "set_EE", lambda self, arg0: None)
    backend = FrankaBackend("sim-ee", skill.tool, franka=franka_standin)  # type: ignore[arg-type]
    with pytest.raises(BackendError, match=r"end effector is 56\.6 mm and 0\.785 rad"):
        backend.connect()
    monkeypatch.undo()
    # SIGINT in the loop: the run ends as a failure with its summary, the motion finished
    controls: list[object] = []
    real_start = franka_standin.Robot.start_torque_control

    def start(self: franka_standin.Robot) -> franka_standin.ActiveControlBase:
        c = real_start(self)
        controls.append(c)
        return c

    monkeypatch.setattr(franka_standin.Robot, "start_torque_control", start)

    def interrupt(p: object) -> None:
        if getattr(p, "t", 0.0) > 0.5:
            raise KeyboardInterrupt

    backend = FrankaBackend(
        "sim-ee",
        skill.tool,
        franka=franka_standin,  # type: ignore[arg-type]
        task_position=scene.perceived_position,
        task_quaternion=scene.task_quaternion,
    )
    out = tmp_path / "interrupted"
    s = run_on_backend(UNSCREW, skill, backend, RunOptions(out_dir=out), interrupt).summary
    assert s["success"] is False and "interrupted (SIGINT)" in s["reason"]
    assert (out / "summary.json").exists() and controls and controls[0]._finished
    # --no-feedforward is another run: its own preflight
    assert CliRunner().invoke(app, ["preflight", UNSCREW]).exit_code == 0
    r = CliRunner().invoke(
        app, ["run", UNSCREW, "--backend", "franka", "--robot-ip", "sim", "--no-feedforward"]
    )
    assert r.exit_code == 1 and "--no-feedforward" in r.output
    # simulation-only options on a robot; a host merely starting with 'sim' is a robot
    for extra in (["--set", "scene.friction_scale=2"], ["--disturb", "contact-loss@5"]):
        r = CliRunner().invoke(
            app,
            [
                "run",
                UNSCREW,
                "--backend",
                "franka",
                "--robot-ip",
                "172.16.0.2",
                "--task-pose",
                "0.5,0,0.1,1,0,0,0",
                *extra,
            ],
        )
        assert r.exit_code == 1 and "simulation" in r.output, r.output
    r = CliRunner().invoke(
        app, ["run", UNSCREW, "--backend", "franka", "--robot-ip", "sim-panda.lab"]
    )
    assert r.exit_code == 1 and "--task-pose" in r.output
    r = CliRunner().invoke(
        app,
        [
            "run",
            UNSCREW,
            "--backend",
            "franka",
            "--robot-ip",
            "x",
            "--task-pose",
            "inf,0,0,1,0,0,0",
        ],
    )
    assert r.exit_code == 1 and "finite" in r.output
