"""The hardware path: the preflight (its checks and record), the Franka run through the
pylibfranka stand-in, refused without a preflight of the same file and parameters, and the dry
run with zero torque commands."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from tactile_dsl.cli.app import app
from typer.testing import CliRunner, Result

from tactile_dsl.backends.base import Backend
from tactile_dsl.compiled import CompiledSkill
from tactile_dsl.errors import TskillError
from tactile_dsl.recording_reader import read_recording

from ..conftest import ROOT
from .standin import started_controls

UNSCREW = str(ROOT / "skills" / "unscrew.yaml")


def _franka_run(robot_ip: str, *args: str) -> Result:
    """``tskill run UNSCREW --backend franka --robot-ip IP ARGS...``"""
    return CliRunner().invoke(
        app, ["run", UNSCREW, "--backend", "franka", "--robot-ip", robot_ip, *args]
    )


@pytest.fixture
def store(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("TSKILL_PREFLIGHT_DIR", str(tmp_path / "preflight"))
    return tmp_path / "preflight"


@pytest.fixture(scope="module")
def unscrew_preflight(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    """One passed ``tskill preflight`` of the shipped unscrew skill (a full simulated run),
    shared by the tests that need one: its record's directory and its JSON report. This
    machine's loop timing is taken as good here (on a busy machine it fails, and a run to a
    robot address would be refused on it first); the timing verdict has its own tests below."""
    from tactile_dsl.run import preflight as preflight_module

    records = tmp_path_factory.mktemp("preflight")
    real = preflight_module.machine_timing
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("TSKILL_PREFLIGHT_DIR", str(records))
        patch.setattr(
            preflight_module,
            "machine_timing",
            lambda timing, host: {**real(timing, host), "ok": True},
        )
        r = CliRunner().invoke(app, ["preflight", UNSCREW, "--json"])
    assert r.exit_code == 0, r.output
    return records, json.loads(r.stdout)


def _passed(store: Path, preflight: tuple[Path, dict[str, Any]]) -> dict[str, Any]:
    """Put the shared preflight's record into ``store``; its report."""
    store.mkdir(parents=True, exist_ok=True)
    for f in preflight[0].glob("*.json"):
        (store / f.name).write_bytes(f.read_bytes())
    return preflight[1]


def test_unscrew_through_the_franka_backend_after_a_preflight(
    store: Path, tmp_path: Path, unscrew_preflight: tuple[Path, dict[str, Any]]
) -> None:
    r = _franka_run("sim")
    assert r.exit_code == 1 and "no passed preflight" in r.output and "Traceback" not in r.output
    report = _passed(store, unscrew_preflight)
    assert report["passed"] and len(list(store.glob("*.json"))) == 1
    margins = {c["check"]: c for c in report["checks"]}
    assert margins["contact force against the reflex threshold"]["margin"] > 0
    # simulated under the realistic plant at seeds 1-5, each passed; every check is shown at
    # the seed where its margin is least
    assert report["plant"] == "realistic"
    assert [(r["seed"], r["passed"], r["failed"]) for r in report["seeds"]] == [
        (k, True, []) for k in (1, 2, 3, 4, 5)
    ]
    assert all(c["seed"] in (1, 2, 3, 4, 5) for c in report["checks"])
    out = tmp_path / "run"
    r = _franka_run("sim", "--out", str(out), "--json")
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["backend"] == "franka" and s["success"], s["reason"]
    assert 4.0 <= s["contact_force_n"]["mean_apply"] <= 6.0
    assert s["limits"]["max_torque_ratio"] <= 1.0
    assert s["timing"]["cycles"] == round(s["sim_time_s"] * 1000)
    # the same with the robot's own dynamics model (libfranka's Model) in the controller, over
    # the first MODEL_RUN_S (a turn stroke pressed and released): the force it applies then
    from tactile_dsl.run import RobotTarget, RunOptions, run_skill

    def stop_at(p: object) -> None:
        if getattr(p, "t", 0.0) >= MODEL_RUN_S:
            raise KeyboardInterrupt  # ends the run cleanly, as SIGINT does

    options = RunOptions(
        out_dir=tmp_path / "run-model", robot=RobotTarget("sim", dynamics="libfranka")
    )
    m = run_skill(UNSCREW, options, stop_at).summary.to_dict()
    assert m["dynamics"] == "libfranka" and "interrupted" in m["reason"], m["reason"]
    assert [p["outcome"] for p in m["phases"][:2]] == ["force_above", "completed"]
    model, own = _applied_force(tmp_path / "run-model"), _applied_force(out)
    assert abs(model - own) < 0.2, (model, own)
    r = _franka_run("192.0.2.1", "--dynamics", "libfranka", "--task-pose", "0.5,0,0.2,1,0,0,0")
    assert r.exit_code == 1 and "cannot connect to the robot at 192.0.2.1" in r.output, r.output
    r = CliRunner().invoke(app, ["run", UNSCREW, "--dynamics", "libfranka"])
    assert r.exit_code == 1 and "go with --backend franka" in r.output
    # a different parameter is a different skill: its own preflight is needed
    r = _franka_run("sim", "--set", "params.press_force=6")
    assert r.exit_code == 1 and "--set params.press_force=6" in r.output


MODEL_RUN_S = 9.0  # [s]: P1, the first stroke's P2, into its P3


def _applied_force(run: Path) -> float:
    """The mean contact force magnitude over the P2 rows of the first MODEL_RUN_S [N]."""
    rec = read_recording(run)
    t, prim = rec.column("t"), rec.column("primitive")
    f = np.linalg.norm(rec.data[:, [rec.columns.index(c) for c in ("fx", "fy", "fz")]], axis=1)
    kinds = rec.header["kinds"]
    applying = np.array([kinds[int(i)] == "apply_force" for i in prim]) & (t < MODEL_RUN_S)
    assert applying.sum() > 2000
    return float(f[applying].mean())


def test_a_failing_skill_fails_its_preflight_and_is_not_recorded(store: Path) -> None:
    r = CliRunner().invoke(app, ["preflight", UNSCREW, "--set", "params.press_force=1.5", "--json"])
    assert r.exit_code == 3
    report = json.loads(r.stdout)
    # at 1.5 N the bit slips: the first seed fails, and the preflight stops there
    assert [(s["seed"], s["passed"]) for s in report["seeds"]] == [(1, False)]
    assert "skill succeeded" in report["seeds"][0]["failed"]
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
    s = json.loads(r.stdout)
    assert s["dry_run"] and not s["success"]  # nothing moved the lid
    assert len(sent) > 1000 and max(sent) == 0.0  # every command sent was zero torque
    rec = read_recording(out)
    xyz = np.column_stack([rec.column(c) for c in ("x", "y", "z")])
    # the arm floats where it was (the robot compensates its gravity; nothing else is sent)
    assert np.abs(xyz - xyz[0]).max() < 2e-3


def test_a_robot_needs_a_task_pose_and_a_real_address_fails_clearly(
    store: Path, tmp_path: Path, unscrew_preflight: tuple[Path, dict[str, Any]]
) -> None:
    # this machine's loop timing is beside the point here (on a busy machine it fails, and the
    # run would be refused on it before the address is tried: see the slow-machine test)
    assert _passed(store, unscrew_preflight)["passed"]
    r = _franka_run("192.0.2.1", "--out", str(tmp_path / "a"))
    assert r.exit_code == 1 and "--task-pose" in r.output
    r = _franka_run(
        "192.0.2.1",
        "--task-pose",
        "0.5,0,0.2,1,0,0,0",  # where the scene has it: the preflight above covers it
        "--out",
        str(tmp_path / "b"),
    )
    assert r.exit_code == 1, r.output  # no robot there: nothing ran, clearly said
    assert "cannot connect to the robot at 192.0.2.1" in r.output and "Traceback" not in r.output
    assert not (tmp_path / "b" / "recording.tsrec").exists()


def test_review_regressions_of_the_hardware_path(
    store: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    unscrew_preflight: tuple[Path, dict[str, Any]],
) -> None:
    """The end effector must be set to the tool tip (else nothing moves); SIGINT stops the robot
    with motion_finished and writes the summary; what changes the run changes the preflight's
    key; simulation-only options are refused on a robot."""
    from tactile_dsl.backends import franka_standin
    from tactile_dsl.backends.base import BackendError
    from tactile_dsl.backends.franka_backend import FrankaBackend
    from tactile_dsl.language.compiler import load_skill
    from tactile_dsl.robot.panda import build_pinocchio
    from tactile_dsl.run import RunOptions, run_on_backend
    from tactile_dsl.sim.scenes import build_scene

    skill = load_skill(UNSCREW)
    scene = build_scene("unscrew", skill.tool)
    franka_standin.serve("sim-ee", scene, build_pinocchio(skill.tool))
    # Desk's Franka Hand left as the end effector: refused before any motion
    with monkeypatch.context() as patch:  # (undo() would also drop the preflight store)
        patch.setattr(franka_standin.Robot, "set_EE", lambda self, arg0: None)
        backend = FrankaBackend("sim-ee", skill.tool, franka=franka_standin)  # type: ignore[arg-type]
        with pytest.raises(BackendError, match=r"end effector is 56\.6 mm and 0\.785 rad"):
            backend.connect()
    # SIGINT in the loop: the run ends as a failure with its summary, the motion finished
    controls = started_controls(monkeypatch)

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
    s = run_on_backend(
        UNSCREW, skill, backend, RunOptions(out_dir=out), interrupt
    ).summary.to_dict()
    assert s["success"] is False and "interrupted (SIGINT)" in s["reason"]
    assert (out / "summary.json").exists() and controls and controls[0]._finished
    # --no-feedforward is another run: its own preflight
    _passed(store, unscrew_preflight)
    r = _franka_run("sim", "--no-feedforward")
    assert r.exit_code == 1 and "--no-feedforward" in r.output
    # simulation-only options on a robot; a host merely starting with 'sim' is a robot
    for extra in (["--set", "scene.friction_scale=2"], ["--disturb", "contact-loss@5"]):
        r = _franka_run("172.16.0.2", "--task-pose", "0.5,0,0.1,1,0,0,0", *extra)
        assert r.exit_code == 1 and "simulation" in r.output, r.output
    r = _franka_run("sim-panda.lab")
    assert r.exit_code == 1 and "--task-pose" in r.output
    r = _franka_run("x", "--task-pose", "inf,0,0,1,0,0,0")
    assert r.exit_code == 1 and "finite" in r.output


def test_a_preflight_at_the_task_pose_covers_a_run_there_and_only_there(
    store: Path, tmp_path: Path
) -> None:
    """The workpiece 6 cm to the side and turned 20° about the vertical: the preflight simulates
    it there, and a run is let through only near a pose a preflight passed at."""
    pose = "0.45,0.06,0.24,0.984808,0,0,0.173648"
    r = CliRunner().invoke(app, ["preflight", UNSCREW, "--task-pose", pose, "--json"])
    assert r.exit_code == 0, r.output
    (record,) = store.glob("*.json")
    poses = json.loads(record.read_text())["task_poses"]
    assert len(poses) == 1 and poses[0]["pose"][:3] == [0.45, 0.06, 0.24]
    assert not poses[0]["scene_own"]
    r = _franka_run("sim", "--task-pose", "0.455,0.06,0.24,0.984808,0,0,0.173648")
    assert r.exit_code == 1 and "5.0 mm and 0.0° away" in r.output, r.output
    assert "tskill preflight" in r.output and "--task-pose 0.455,0.06,0.24" in r.output
    r = _franka_run("sim")  # the scene's own pose was never preflighted
    assert r.exit_code == 1 and "not at the scene's own" in r.output
    # 0.5 mm and 0.6° off: covered; the stand-in's workpiece is where the pose says
    near = "0.4505,0.06,0.24,0.983965,0,0,0.178424"
    out = tmp_path / "near"
    r = _franka_run("sim", "--task-pose", near, "--out", str(out), "--json")
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["success"] and s["outcome"]["screw_turns"] >= 3.0
    header = read_recording(out).header
    np.testing.assert_allclose(header["task_frame"]["position"], [0.4505, 0.06, 0.24])


def _summary(**changes: object) -> dict[str, object]:
    """A run's summary as the preflight reads it: a clean unscrew's numbers (one run)."""
    s: dict[str, object] = {
        "skill": "unscrew",
        "skill_file": UNSCREW,
        "backend": "mujoco",
        "params": {},
        "feedforward": True,
        "dry_run": False,
        "reason": "",
        "outcome": {"screw_turns": 3.0},
        "phases": [],
        "attempts": {},
        "contact_losses": 0,
        "contact_loss_times_s": [],
        "recoveries": 0,
        "sim_time_s": 105.0,
        "wall_time_s": 9.0,
        "real_time_factor": 11.7,
        "success": True,
        "task_frame": {"position": [0.5, 0.0, 0.2], "quaternion": [1.0, 0.0, 0.0, 0.0]},
        "limits": {
            "max_torque_ratio": 0.29,
            "torque_clipped_steps": 0,
            "torque_rate_clipped_steps": 2,
            "max_torque_rate_demanded_nm_s": 1400.0,
            "nonfinite_steps": 0,
        },
        "contact_force_n": {"mean_apply": 5.0, "std_apply": 0.2, "max": 18.3},
        "motion": {
            "q_min_rad": [-0.23, -0.11, 0.19, -2.4, -0.1, 1.7, -1.2],
            "q_max_rad": [-0.19, -0.05, 0.24, -2.3, 0.1, 1.9, 1.6],
            "dq_abs_max_rad_s": [0.1, 0.1, 0.1, 0.2, 0.3, 0.3, 1.2],
            "tip_speed_max_m_s": 0.02,
            "tip_angular_speed_max_rad_s": 1.13,
            "tau_ext_abs_max_nm": [0.4, 8.3, 0.4, 4.0, 0.2, 1.5, 0.2],
            "contact_moment_max_nm": 0.03,
        },
        "timing": {
            "compute_p50_us": 49.0,
            "compute_p99_us": 170.0,
            "compute_p999_us": 290.0,
            "compute_max_us": 700.0,
            "cycles_over_1ms": 0,
            "cycles": 105000,
        },
    }
    for path, value in changes.items():
        group, name = path.split("__")
        target = s[group]
        assert isinstance(target, dict) and name in target
        target[name] = value
    return s


@pytest.mark.parametrize(
    ("change", "failed"),
    [
        ({}, None),
        ({"limits__torque_rate_clipped_steps": 600}, "steps whose torque rate"),
        (
            {"motion__tau_ext_abs_max_nm": [0.4, 8.3, 0.4, 4.0, 0.2, 1.5, 12.5]},
            "joint 7 external torque",
        ),
        ({"motion__contact_moment_max_nm": 26.0}, "contact moment"),
    ],
)
def test_the_preflight_fails_a_run_the_robot_would_stop(
    store: Path, monkeypatch: pytest.MonkeyPatch, change: dict[str, object], failed: str | None
) -> None:
    """The checks' decisions, on a summary with one quantity past the robot's limit (the run
    itself is not simulated here: the unscrew above is)."""
    from tactile_dsl.run import RunResult, RunSummary
    from tactile_dsl.run import preflight as hardware

    monkeypatch.setattr(
        hardware,
        "run_skill",
        lambda path, opts: RunResult(RunSummary.from_dict(_summary(**change)), None),
    )
    report = hardware.preflight(UNSCREW, [])
    bad = [c["check"] for c in report.checks if not c["ok"]]
    assert report.machine_ok
    if failed is None:
        assert report.passed and not bad
    else:
        assert not report.passed and len(bad) == 1 and bad[0].startswith(failed), bad
        assert not list(store.glob("*.json")) if store.exists() else True


@pytest.mark.parametrize(
    ("change", "failed"),
    [
        ({"timing__compute_p99_us": 650.0}, "loop compute time"),
        ({"timing__cycles_over_1ms": 300, "timing__compute_max_us": 14500.0}, "loop cycles"),
    ],
)
def test_a_slow_machine_fails_its_own_timing_not_the_skill(
    store: Path, monkeypatch: pytest.MonkeyPatch, change: dict[str, object], failed: str
) -> None:
    """A loop too slow for the robot's 1 kHz cycle is the machine's verdict, recorded beside the
    skill's pass: a robot run from this host is refused, the stand-in's run is not, and a
    preflight on this host that times well lifts the refusal."""
    import socket

    from tactile_dsl.run import RunResult, RunSummary, preflight_record
    from tactile_dsl.run import preflight as hardware

    slow = RunSummary.from_dict(_summary(**change))
    monkeypatch.setattr(hardware, "run_skill", lambda path, opts: RunResult(slow, None))
    report = hardware.preflight(UNSCREW, [])
    assert report.passed and not any(not c["ok"] for c in report.checks)
    bad = [c["check"] for c in report.machine["checks"] if not c["ok"]]
    assert not report.machine_ok and len(bad) == 1 and bad[0].startswith(failed), bad
    host = socket.gethostname()
    record = json.loads(next(store.glob("*.json")).read_text())
    assert record["passed"] and record["machine_timing"][host]["ok"] is False
    with pytest.raises(TskillError, match=rf"this machine \({host}\) measured a loop too slow"):
        preflight_record.require_preflight(UNSCREW, [], host=host)
    assert preflight_record.require_preflight(UNSCREW, [], host="another-host")
    assert preflight_record.require_preflight(UNSCREW, [])  # the stand-in: no timing gate
    r = _franka_run("172.16.0.2", "--task-pose", "0.5,0,0.2,1,0,0,0")
    assert r.exit_code == 1 and "too slow to drive" in r.output, r.output
    # the next preflight here times well: the robot run is no longer refused on timing
    fast = RunSummary.from_dict(_summary())
    monkeypatch.setattr(hardware, "run_skill", lambda path, opts: RunResult(fast, None))
    assert hardware.preflight(UNSCREW, []).machine_ok
    preflight_record.require_preflight(UNSCREW, [], host=host)


def test_the_timing_verdict_reads_a_recorded_trace() -> None:
    """The machine verdict on compute-time traces [ns] as the loop records them: isolated
    overruns (a host's preemption) pass, a stall every 32nd cycle (a skill's) does not."""
    from tactile_dsl.run.loop import loop_timing
    from tactile_dsl.run.preflight import machine_timing

    quiet = np.full(100_000, 60_000, dtype=np.int64)  # 60 µs a cycle
    quiet[::10_000] = 3_000_000  # ten isolated 3 ms preemptions in 100 s
    verdict = machine_timing(loop_timing(quiet), "h")
    assert verdict["ok"] and verdict["checks"][1]["value"] == 10
    periodic = np.full(100_000, 60_000, dtype=np.int64)
    periodic[::32] = 1_500_000
    verdict = machine_timing(loop_timing(periodic), "h")
    assert not verdict["ok"] and verdict["checks"][1]["value"] == 3125
    busy = np.full(100_000, 600_000, dtype=np.int64)  # 600 µs a cycle: p99 over half the period
    verdict = machine_timing(loop_timing(busy), "h")
    assert not verdict["ok"] and [c["ok"] for c in verdict["checks"]] == [False, True]


def _unscrew_on_the_standin(
    address: str, *, ground_truth: bool = False, **kw: Any
) -> tuple[CompiledSkill, Backend]:
    """The unscrew skill and a Franka backend on a stand-in robot in its scene at ``address``
    (``ground_truth``: the backend given the scene's metrics, for the summary only)."""
    from tactile_dsl.backends import franka_standin
    from tactile_dsl.backends.base import bind
    from tactile_dsl.backends.franka_backend import FrankaBackend
    from tactile_dsl.language.compiler import load_skill
    from tactile_dsl.robot.panda import build_pinocchio
    from tactile_dsl.sim.scenes import build_scene

    skill = load_skill(UNSCREW)
    scene = build_scene("unscrew", skill.tool)
    franka_standin.serve(address, scene, build_pinocchio(skill.tool))
    if ground_truth:
        kw["metrics"] = {name: bind(fn, scene.data) for name, fn in scene.metric_functions.items()}
    backend = FrankaBackend(
        address,
        skill.tool,
        franka=franka_standin,  # type: ignore[arg-type]
        task_position=scene.perceived_position,
        task_quaternion=scene.task_quaternion,
        **kw,
    )
    return skill, backend


def test_the_robot_loop_keeps_its_heap_flat(tmp_path: Path) -> None:
    """The 1 kHz loop on the Franka backend allocates nothing that outlives a cycle: traced heap
    memory, sampled every 50 cycles from 3 s to 13 s of an unscrew (a stroke: contact, primitive
    switches, the recording streamed), grows by less than 2 bytes per cycle (one float leaked
    per cycle would be 24; what may grow is per event, e.g. a record of each primitive started)."""
    import tracemalloc

    from tactile_dsl.run import RunOptions, run_on_backend

    skill, backend = _unscrew_on_the_standin("sim-heap")
    times, heap = np.zeros(1000), np.zeros(1000)  # preallocated: the sampler grows nothing
    n = np.zeros(1, dtype=np.int64)

    def sample(p: object) -> None:
        t = float(getattr(p, "t", 0.0))
        if t >= 3.0:
            times[n[0]], heap[n[0]] = t, tracemalloc.get_traced_memory()[0]
            n[0] += 1
        if t >= 13.0:
            raise KeyboardInterrupt  # ends the run cleanly, as SIGINT does

    tracemalloc.start()
    try:
        s = run_on_backend(UNSCREW, skill, backend, RunOptions(out_dir=tmp_path / "r"), sample)
    finally:
        tracemalloc.stop()
    assert (
        "interrupted" in s.summary.to_dict()["reason"] and len(s.summary.to_dict()["phases"]) >= 4
    )
    t, mem = times[: n[0]], heap[: n[0]]
    cycles = (t[-1] - t[0]) * 1000.0
    assert cycles > 9500
    growth = (mem[-1] - mem[0]) / cycles
    slope = np.polyfit(t * 1000.0, mem, 1)[0]  # [bytes per cycle]
    assert growth < 2.0 and slope < 2.0, (growth, slope, mem.min(), mem.max())


def test_a_wrench_read_with_the_wrong_sign_is_stopped_by_the_force_limit(tmp_path: Path) -> None:
    """Why the dry-run sign check matters: read with the opposite sign, pressing looks like
    pulling: the touch, which waits for a press along the screw's axis, never sees it, and the
    run ends on its timeout, the bit held on the head by the impedance alone (below the force
    limit)."""
    from tactile_dsl.run import RunOptions, run_on_backend

    # the stand-in reports what the robot exerts, as robots do; read as the force on the robot
    skill, backend = _unscrew_on_the_standin("sim-sign", wrench_sign=-1.0)
    s = run_on_backend(
        UNSCREW, skill, backend, RunOptions(out_dir=tmp_path / "r")
    ).summary.to_dict()
    assert s["success"] is False and s["reason"] == "engage: timeout"
    assert not any(p["kind"] == "apply_force" for p in s["phases"])  # no force was applied
    assert s["contact_force_n"]["max"] < 15.0
    assert s["franka_wrench"] == "on-robot"


@pytest.mark.parametrize(
    ("body", "said"),
    [
        ({"passed": True, "task_poses": []}, "lists no task pose"),
        ({"passed": True}, "written by an older tskill"),
        (
            {
                "passed": False,
                "task_poses": [{"pose": [0.5, 0, 0.2, 1, 0, 0, 0], "scene_own": True}],
            },
            "not a passed",
        ),
        ({"passed": True, "task_poses": [{"pose": [0.5, 0, 0.2], "scene_own": True}]}, "malformed"),
        ({"passed": True, "task_poses": [{"pose": ["a"] * 7, "scene_own": False}]}, "seven finite"),
        (
            {
                "passed": True,
                "task_poses": [{"pose": [10**400, 0, 0.2, 1, 0, 0, 0], "scene_own": True}],
            },
            "seven finite",
        ),
    ],
)
def test_a_damaged_preflight_record_is_refused_clearly_and_rewritten(
    store: Path, monkeypatch: pytest.MonkeyPatch, body: dict[str, object], said: str
) -> None:
    from tactile_dsl.run import RunResult, RunSummary, preflight_record
    from tactile_dsl.run import preflight as hardware

    key = preflight_record.preflight_key(UNSCREW, [])
    store.mkdir(parents=True, exist_ok=True)
    (store / f"{key}.json").write_text(json.dumps(body))
    for pose in ([], ["--task-pose", "0.5,0,0.2,1,0,0,0"]):
        r = _franka_run("sim", *pose)
        assert r.exit_code == 1 and said in r.output and "Traceback" not in r.output, r.output
        assert "tskill preflight" in r.output
    # the next pass writes a good record over it
    monkeypatch.setattr(
        hardware, "run_skill", lambda path, opts: RunResult(RunSummary.from_dict(_summary()), None)
    )
    assert hardware.preflight(UNSCREW, []).passed
    assert (
        preflight_record.require_preflight(UNSCREW, [], task_pose=(0.5, 0, 0.2, 1, 0, 0, 0)) == key
    )


@pytest.fixture
def termination_stops_runs() -> Any:
    """SIGTERM and SIGHUP raise as the command line makes them (restored afterwards)."""
    import signal

    from tactile_dsl.signals import stop_on_termination

    saved = {s: signal.getsignal(s) for s in (signal.SIGTERM, signal.SIGHUP)}
    stop_on_termination()
    yield
    for s, handler in saved.items():
        signal.signal(s, handler)


@pytest.mark.usefixtures("termination_stops_runs")
def test_sigterm_takes_the_clean_stop_of_ctrl_c_on_the_franka_path(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import os
    import signal

    from tactile_dsl.run import RunOptions, run_on_backend

    controls = started_controls(monkeypatch)
    skill, backend = _unscrew_on_the_standin("sim-term")
    sent: list[float] = []

    def terminate(p: Any) -> None:
        if p.t > 0.5 and not sent:
            sent.append(p.t)
            os.kill(os.getpid(), signal.SIGTERM)

    out = tmp_path / "terminated"
    s = run_on_backend(UNSCREW, skill, backend, RunOptions(out_dir=out), terminate).summary
    assert s.success is False and s.reason == "interrupted (SIGTERM): the robot was stopped"
    assert controls and controls[0]._finished  # the last command carried motion_finished
    written = json.loads((out / "summary.json").read_text())
    assert written["reason"] == s.reason and abs(written["sim_time_s"] - sent[0]) < 0.01
    assert len(read_recording(out).column("t")) == round(s.sim_time_s * 1000)


def test_a_second_ctrl_c_during_the_clean_stop_still_leaves_the_summary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The second Ctrl-C comes while the robot is being stopped: it is held until the summary
    is written, then ends the command (as a KeyboardInterrupt)."""
    import os
    import signal

    from tactile_dsl.run import RunOptions, run_on_backend

    controls = started_controls(monkeypatch)
    skill, backend = _unscrew_on_the_standin("sim-twice")
    real_stop = type(backend)._stop

    def stop_while_interrupted(self: Any) -> None:
        os.kill(os.getpid(), signal.SIGINT)  # the user presses Ctrl-C again
        real_stop(self)

    monkeypatch.setattr(type(backend), "_stop", stop_while_interrupted)

    def interrupt(p: Any) -> None:
        if p.t > 0.3:
            raise KeyboardInterrupt

    out = tmp_path / "twice"
    with pytest.raises(KeyboardInterrupt):
        run_on_backend(UNSCREW, skill, backend, RunOptions(out_dir=out), interrupt)
    written = json.loads((out / "summary.json").read_text())
    assert written["reason"] == "interrupted (SIGINT): the robot was stopped"
    assert controls and controls[0]._finished
    assert len(read_recording(out).column("t")) == round(written["sim_time_s"] * 1000)


def test_a_hangup_the_process_was_started_ignoring_stays_ignored() -> None:
    """Under nohup (SIGHUP ignored) the command line keeps ignoring it; SIGTERM still stops."""
    import signal

    from tactile_dsl.signals import stop_on_termination

    saved = {s: signal.getsignal(s) for s in (signal.SIGTERM, signal.SIGHUP)}
    try:
        signal.signal(signal.SIGHUP, signal.SIG_IGN)
        stop_on_termination()
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
        assert signal.getsignal(signal.SIGTERM) not in (signal.SIG_DFL, signal.SIG_IGN)
    finally:
        for s, handler in saved.items():
            signal.signal(s, handler)


def test_the_robot_path_stops_the_repeat_block_on_the_sensed_criterion(tmp_path: Path) -> None:
    """On the Franka backend (the stand-in serving pylibfranka's code path) the skill decides
    from what the robot measures: the repeated block stops two blocks (its after_success) after
    the one whose stroke sensed the screw's rise (1.35 mm in contact), well before max_count
    (12); the scene's ground truth, read only for the summary, agrees (the screw turned out, 3
    turns)."""
    from tactile_dsl.run import RunOptions, run_on_backend

    skill, backend = _unscrew_on_the_standin("sim-sensed", ground_truth=True)
    s = run_on_backend(UNSCREW, skill, backend, RunOptions(out_dir=tmp_path / "r")).summary
    d = s.to_dict()
    assert d["backend"] == "franka" and d["success"] is True, d["reason"]
    assert d["criterion"]["held"] and d["criterion"]["value"] >= 0.00135
    turns = [p for p in d["phases"] if p["id"] == "turn"]
    assert skill.repeat is not None and skill.repeat.after_success == 2
    # the rise was sensed before the 12th block; the two after it then ran
    assert len(turns) - skill.repeat.after_success < skill.repeat.max_count
    assert d["attempts"]["release"] == len(turns)  # each block ran whole
    gt = d["ground_truth"]
    assert gt["metric"] == "screw_turns" and gt["meets"] and gt["agrees"], gt
