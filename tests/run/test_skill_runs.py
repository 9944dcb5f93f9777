"""The simulated runner's acceptance: each skill against its MuJoCo scene, through Alg. 1.

The numbers asserted are physical outcomes of the runs (turns, lid angle, cut depth, contact
force, contact losses), with the tolerances the issue states.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tactile_dsl.recording_reader import read_recording
from tactile_dsl.run import RunOptions, RunResult, run_skill
from tactile_dsl.run.tracking import RHO_TRACKING

from ..conftest import ROOT

UNSCREW = ROOT / "skills" / "unscrew.yaml"


def _run(tmp: Path, skill: str, *overrides: str, **options: Any) -> RunResult:
    return run_skill(ROOT / "skills" / skill, RunOptions(list(overrides), out_dir=tmp, **options))


def _assert_sensed_agrees(s: dict[str, Any]) -> None:
    """The sensed criterion's verdict is the summary's success, and the scene's ground truth,
    checked beside it, agrees."""
    assert s["criterion"]["held"] == s["success"] or not s["criterion"]["held"], s["criterion"]
    assert s["ground_truth"] is not None and s["ground_truth"]["agrees"], s["ground_truth"]


def _assert_limits_respected(s: dict[str, Any]) -> None:
    lim = s["limits"]
    assert lim["max_torque_ratio"] <= 1.0
    assert lim["torque_clipped_steps"] == 0
    assert lim["nonfinite_steps"] == 0
    # the rate limit acts at switches and impacts only: a command chattering at the loop's
    # Nyquist rate (as damping axis by axis did with the tilted lever: 5921 steps) clips on
    assert lim["torque_rate_clipped_steps"] <= 50


@pytest.fixture(scope="module")
def unscrew_run(tmp_path_factory: pytest.TempPathFactory) -> RunResult:
    return _run(tmp_path_factory.mktemp("unscrew"), "unscrew.yaml")


def test_the_steps_above_the_contact_force_limit_are_counted(unscrew_run: RunResult) -> None:
    """The guard ends a run only when the force stays above max_contact_force for several steps
    in a row; the summary counts every step above it, so a touch-down's peak is not hidden."""
    cf = unscrew_run.summary.to_dict()["contact_force_n"]
    limit = 15.0  # skills/unscrew.yaml: limits.max_contact_force
    assert (cf["max"] > limit) == (cf["steps_over_limit"] > 0), cf
    assert cf["steps_over_limit"] < 5 * 30  # under OVER_LIMIT_STEPS at each of ≤ 30 primitives


def test_unscrew_touches_down_gently_and_tracks_its_force(unscrew_run: RunResult) -> None:
    """The guarded approach (5 mm/s over the last 10 mm) keeps every touch-down's peak under
    max_contact_force (15 N) with a margin of 3 N (was 18.3 N at the DMP's own 9 mm/s); P2's
    force within 5 % RMS of f_d after its first 0.5 s; nothing to warn about."""
    s = unscrew_run.summary.to_dict()
    assert s["contact_force_n"]["max"] < 15.0 - 3.0, s["contact_force_n"]
    assert s["contact_force_n"]["steps_over_limit"] == 0
    ft = s["force_tracking"]
    assert ft["desired_mean_n"] == pytest.approx(5.0, abs=1e-6)
    assert ft["error_rms_percent"] < 5.0 and ft["rho_mean"] > 0.99, ft
    assert ft["window_s"] > 30.0  # ten strokes of 5 s, less 0.6 s each
    assert s["warnings"] == []


def test_the_readme_example_touches_down_gently_and_tracks_its_force(tmp_path: Path) -> None:
    """The README's example skill (relative turns, a 2.5 s P1; it peaked at 23.5 N before the
    guarded approach): the first contact's peak under its max_contact_force (15 N) by 3 N and
    its P2 force within 5 % of f_d."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    skill = tmp_path / "unscrew.yaml"
    skill.write_text(readme.split("```yaml\n", 1)[1].split("```", 1)[0])
    s = run_skill(skill, RunOptions(out_dir=tmp_path / "run")).summary.to_dict()
    assert s["success"], s["reason"]
    assert s["contact_force_n"]["max"] < 15.0 - 3.0, s["contact_force_n"]
    assert s["force_tracking"]["error_rms_percent"] < 5.0, s["force_tracking"]
    assert s["warnings"] == []


def test_unscrew_takes_the_screw_out_over_repeated_strokes(unscrew_run: RunResult) -> None:
    s = unscrew_run.summary.to_dict()
    assert s["success"], s["reason"]
    assert s["outcome"]["screw_turns"] >= 3.0
    assert s["outcome"]["screw_out"] == 1.0  # the thread (3 turns at the default) ran out
    turns = [p for p in s["phases"] if p["id"] == "turn"]
    assert len(turns) >= 3  # joint 7's ±2.9 rad: several strokes
    assert 4.0 <= s["contact_force_n"]["mean_apply"] <= 6.0  # the seed's ≈ 5 N, ±1 N
    assert s["contact_losses"] == 0
    _assert_limits_respected(s)
    _assert_sensed_agrees(s)
    assert s["criterion"]["value"] >= 0.00135  # the head's rise sensed [m]: rise_to_remove


def test_the_thread_runs_out_after_turns_required(tmp_path: Path) -> None:
    """With a 2-turn thread the screw comes loose after 2 turns: it stops rising with the
    turn (the bit meets its head at 2 × 0.5 mm from then on) and the turns stop counting, so the
    skill, which asks for 3, fails and says why."""
    r = _run(tmp_path, "unscrew.yaml", "scene.turns_required=2")
    s = r.summary.to_dict()
    assert s["outcome"]["screw_out"] == 1.0
    assert s["outcome"]["screw_turns"] == 2.0
    assert not s["success"] and "the success criterion did not hold" in s["reason"]
    # sensed: the head stopped rising at 1 mm (2 turns of 0.5 mm), short of 1.35 mm
    assert 0.00095 < s["criterion"]["value"] < 0.00105, s["criterion"]
    _assert_sensed_agrees(s)
    assert r.out_dir is not None
    rec = read_recording(r.out_dir)
    out = rec.column("task.screw_out") > 0.5
    force = -rec.column("fz")
    pressing = out & (force > 3.0)  # the bit on the loose head, after the thread ran out
    assert pressing.sum() > 1000
    head = rec.column("z")[pressing]  # tip height in the task frame [m]
    assert abs(float(np.median(head)) - 2 * 0.5e-3) < 0.3e-3, np.median(head)
    assert float(head.max() - head.min()) < 0.5e-3  # it no longer rises (3 turns: +0.5 mm)


def test_run_record_has_every_control_step(unscrew_run: RunResult) -> None:
    out = unscrew_run.out_dir
    assert out is not None
    rec = read_recording(out)
    s = json.loads((out / "summary.json").read_text())
    assert len(rec.data) == round(s["sim_time_s"] * 1000)
    np.testing.assert_allclose(np.diff(rec.column("t")), 1e-3, atol=1e-9)
    assert (out / "plot.png").stat().st_size > 10_000
    # the commanded torques never change by more than 1 Nm per 1 ms step
    tau = rec.data[:, [rec.columns.index(f"tau{i}") for i in range(1, 8)]]
    assert np.abs(np.diff(tau, axis=0)).max() <= 1.0 + 1e-9


def test_unscrew_with_too_little_axial_force_does_not_come_out(tmp_path: Path) -> None:
    # the scene's slip threshold: breakaway 0.03 Nm over ~0.0135 Nm/N at the bit ≈ 2.2 N
    s = _run(tmp_path, "unscrew.yaml", "params.press_force=1.5").summary.to_dict()
    assert not s["success"]
    assert s["outcome"]["screw_turns"] < 2.5
    _assert_sensed_agrees(s)


@pytest.fixture(scope="module")
def disturbed_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[RunResult, Path]:
    """The unscrew skill with the screw taken away twice, at 5.0 s and 7.5 s (both in the first
    turn stroke's P2), and its run directory."""
    out = tmp_path_factory.mktemp("disturbed")
    return _run(out, "unscrew.yaml", disturb_at=[5.0, 7.5]), out


def test_contact_loss_is_recovered(disturbed_run: tuple[RunResult, Path]) -> None:
    result, out = disturbed_run  # what happens around the first loss (the second is 2.5 s on)
    s = result.summary.to_dict()
    assert s["contact_losses"] >= 1 and s["recoveries"] >= 1
    assert s["success"], s["reason"]
    lost_at = s["contact_loss_times_s"][0]
    assert 5.0 < lost_at < 5.3
    rec = read_recording(out)
    t, rho = rec.column("t"), rec.column("rho")
    i = int(lost_at * 1000)
    # eq. (9): the force is taken away once the measured force says no contact, within 10 ms
    # of its falling below the contact_lost threshold (1 N), long before the 20 ms debounce
    # declares the loss; faded, not stepped
    fd = np.abs(rec.column("fd_z"))
    force = np.sqrt(rec.column("fx") ** 2 + rec.column("fy") ** 2 + rec.column("fz") ** 2)
    fell = int(np.argmax((t > 5.0) & (force < 1.0)))
    assert fd[fell - 1] == pytest.approx(5.0, abs=0.05)
    gone = fell + int(np.argmax(fd[fell:] < 0.01))
    assert gone - fell <= 10 and gone < i and np.all(fd[gone:i] < 0.01), (fell, gone, i)
    assert np.abs(np.diff(fd[fell - 5 : gone + 5])).max() < 2.0  # N per ms: a 3 ms fade
    # f_d went before the tool could run on beyond x_d after the screw (it was pulled 8 mm in
    # 50 ms): ρ_frc (eq. 16), which fades the force of a tool running on, had nothing to do
    assert np.all(rho[fell - 20 : i] > 0.99)
    tau = rec.data[:, [rec.columns.index(f"tau{k}") for k in range(1, 8)]]
    assert np.abs(np.diff(tau[i - 500 : i + 1500], axis=0)).max() <= 1.0 + 1e-9  # no jump
    assert t[-1] > lost_at
    _assert_limits_respected(s)


def test_without_feedforward_the_force_is_held_worse(
    unscrew_run: RunResult, tmp_path: Path
) -> None:
    """The seed (Fig. 5) saw contact fail without the feed-forward term. Here the force PID
    still holds contact and the screw comes out, but the force wanders: we assert that."""
    with_ff = unscrew_run.summary.to_dict()["contact_force_n"]
    s = _run(tmp_path, "unscrew.yaml", feedforward=False).summary.to_dict()
    without = s["contact_force_n"]
    assert without["std_apply"] > 2.0 * with_ff["std_apply"]
    assert abs(without["mean_apply"] - 5.0) > abs(with_ff["mean_apply"] - 5.0)
    print(
        f"feed-forward: {with_ff['mean_apply']:.2f} ± {with_ff['std_apply']:.2f} N; "
        f"without: {without['mean_apply']:.2f} ± {without['std_apply']:.2f} N, "
        f"success {s['success']}"
    )


@pytest.mark.parametrize(
    ("skill", "overrides"),
    [
        ("lever.yaml", ()),
        ("lever_inclined.yaml", ()),
        ("lever.yaml", ("scene.inclination_deg=15",)),
        ("lever.yaml", ("scene.inclination_deg=30",)),
    ],
    ids=["flat", "inclined-file", "15deg", "30deg"],
)
def test_lever_opens_the_lid_flat_and_inclined(
    tmp_path: Path, skill: str, overrides: tuple[str, ...]
) -> None:
    s = _run(tmp_path, skill, *overrides).summary.to_dict()
    assert s["success"], s["reason"]
    assert s["outcome"]["lid_angle_deg"] >= 29.8
    _assert_sensed_agrees(s)
    assert s["contact_losses"] == 0
    _assert_limits_respected(s)
    assert s["contact_force_n"]["max"] < 18.0 - 3.0  # limits.max_contact_force, with a margin
    # the hook runs ahead of its set point as the lid gives: ρ_frc fades f_d by design (eq.
    # 16; its mean about 0.5), and the error, reported beside ρ, is not warned about
    assert s["force_tracking"]["rho_mean"] < RHO_TRACKING, s["force_tracking"]
    assert s["warnings"] == []


def test_cut_reaches_its_depth_only_where_the_press_exceeds_the_threshold(tmp_path: Path) -> None:
    """The draw presses with at most 12.5 N (max_force): the default material (5 N) is cut to
    depth; material whose threshold, 13 N, is above the press is not cut: only the drawn blade's
    rounded end, pressing the material ahead down as it moves, marks it (0.37 mm measured)."""
    s = _run(tmp_path / "a", "cut.yaml").summary.to_dict()
    assert s["success"], s["reason"]
    assert s["outcome"]["cut_depth_mm"] >= 3.0
    _assert_limits_respected(s)
    _assert_sensed_agrees(s)
    hard = _run(tmp_path / "b", "cut.yaml", "scene.material_threshold_n=13").summary.to_dict()
    assert not hard["success"]
    _assert_sensed_agrees(hard)
    assert hard["outcome"]["cut_depth_mm"] < 0.5
    assert hard["contact_force_n"]["max"] < 15.0


def test_a_long_contact_loss_is_recovered_on_arriving_at_the_last_contact_pose(
    tmp_path: Path,
) -> None:
    """After a long loss the repeated P1 waits at g (2 mm into the last contact pose) and
    re-establishes contact by its own threshold once the workpiece is back."""
    from tactile_dsl.backends.mujoco_backend import MuJoCoBackend
    from tactile_dsl.run import prepare, run_on_backend

    options = RunOptions(out_dir=tmp_path)
    skill, scene = prepare(UNSCREW, options)
    scene.schedule_disturbance(5.0, duration=4.0)  # the screw is away for 4 s
    s = run_on_backend(UNSCREW, skill, MuJoCoBackend(scene), options).summary.to_dict()
    assert s["contact_losses"] >= 1 and s["recoveries"] >= 1
    engage_after_loss = next(p for p in s["phases"] if p["id"] == "engage" and p["start_s"] > 5.0)
    assert engage_after_loss["outcome"] == "force_above"  # it pressed again once the screw was back
    assert engage_after_loss["end_s"] > 9.0
    assert s["success"], s["reason"]


def test_several_disturbances_each_take_effect(disturbed_run: tuple[RunResult, Path]) -> None:
    s = disturbed_run[0].summary.to_dict()
    assert len(s["contact_loss_times_s"]) >= 2
    assert 7.5 < s["contact_loss_times_s"][1] < 7.8
    assert s["success"], s["reason"]


def test_the_cut_drags_against_the_blade_and_not_in_the_air(tmp_path: Path) -> None:
    """The drag is contact friction and the material ahead of the blade, nothing scripted: the
    blade drawn in the groove is resisted along the cut (on the 15° inclined material too); the
    blade in the air (before the touch, lifted out, and while the workpiece is pulled away in a
    contact loss) feels no force at all (|f| < 1 mN)."""
    result = _run(tmp_path, "cut.yaml", "scene.inclination_deg=15")
    s = result.summary.to_dict()
    assert s["success"], s["reason"]
    rec = read_recording(tmp_path)
    prim, fx, vx, z = rec.column("primitive"), rec.column("fx"), rec.column("vx"), rec.column("z")
    force = np.sqrt(fx**2 + rec.column("fy") ** 2 + rec.column("fz") ** 2)
    drawing = (prim == 1) & (vx > 1e-3)
    assert drawing.sum() > 1000
    assert np.median(fx[drawing]) > 0.5  # the blade pushes the material along +x: resisted
    in_air = z > 0.005  # the blade's edge 6 mm above the surface or more (task frame)
    assert in_air.sum() > 1000 and force[in_air].max() < 1e-3
    d = tmp_path / "d"
    draw = next(p for p in s["phases"] if p["id"] == "draw")
    at = draw["start_s"] + 2.0
    disturbed = _run(d, "cut.yaml", disturb_at=[at]).summary.to_dict()
    assert disturbed["contact_losses"] >= 1 and disturbed["success"], disturbed["reason"]
    lost = disturbed["contact_loss_times_s"][0]
    rec = read_recording(d)
    t = rec.column("t")
    away = (t > lost) & (t < at + 0.3)  # the workpiece held 8 mm away (0.3 s)
    assert away.sum() > 100
    assert np.abs(rec.column("fx")[away]).max() < 1e-3
