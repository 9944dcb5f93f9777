"""The blending state machine of Alg. 1 and eqs. (17)-(20), alone: real primitive policies, a
fake controller and scripted measurements (poses, wrenches; the sensed criterion reads the
depth), one step per 1 ms; no MuJoCo, no pinocchio.

The skill: P1 ``touch`` (goal 1 cm below the task origin), P2 ``press`` (5 N down, 1 cm along x
in 0.2 s), P3 ``lift`` (2 cm up), repeated at most three times until 3 turns; every transition
is written out, so that none is implicit.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from tactile_dsl.compiled import CompiledSkill, PrimitiveKind
from tactile_dsl.language.compiler import compile_skill
from tactile_dsl.policy.blending import (
    FORCE_BLEND_S,
    LOSS_GOAL_DEPTH,
    MAX_LOSSES_IN_A_ROW,
    NO_CRITERION_REASON,
)

from .blending_plant import (
    FREE,
    IDENTITY,
    LIFT,
    LOST,
    MAKING,
    PRESS,
    PRESSING,
    REPEAT,
    TOUCH,
    X0,
    Plant,
    in_press,
    lose_contact,
    make_contact,
    quat_about_z,
    run_block,
    skill_text,
)


@pytest.fixture(scope="module")
def skill() -> CompiledSkill:
    return compile_skill(skill_text())


# ------------------------------------------------------------------ the skill under test


def test_every_transition_of_the_test_skill_is_written_out(skill: CompiledSkill) -> None:
    assert [p.kind for p in skill.primitives] == [
        PrimitiveKind.ESTABLISH_CONTACT,
        PrimitiveKind.APPLY_FORCE,
        PrimitiveKind.BREAK_CONTACT,
    ]
    table = [
        [(t.name, t.target.kind, t.target.index, t.mu, t.contact_loss) for t in p.transitions]
        for p in skill.primitives
    ]
    assert table == [
        [("force_above", "primitive", 1, 1, False), ("timeout", "fail", -1, 0, False)],
        [
            ("success", "primitive", 2, 1, False),
            ("completed", "primitive", 2, 1, False),
            ("contact_lost", "primitive", 0, 0, True),
            ("timeout", "fail", -1, 0, False),
        ],
        [("arrived", "repeat", -1, 1, False), ("timeout", "fail", -1, 0, False)],
    ]
    assert not any(t.implicit for p in skill.primitives for t in p.transitions)


# ------------------------------------------------------------------ start, P1 -> P2


def test_start_activates_the_first_primitive_from_the_measured_pose(
    skill: CompiledSkill,
) -> None:
    plant = Plant(skill)
    b = plant.blender
    assert (b.index, b.status, b.mu, b.attempts) == (0, "running", 1, [1, 0, 0])
    (rec,) = b.phases
    assert (rec.id, rec.kind, rec.start_s, rec.attempt, rec.outcome) == (
        "touch",
        "establish_contact",
        0.0,
        1,
        "",
    )
    assert math.isnan(rec.end_s)
    assert plant.controller.gains == [skill.primitives[0].gains]
    assert plant.controller.integral_resets == 1
    motion = b.policies[0].motion
    np.testing.assert_array_equal(motion.start_position, X0)
    np.testing.assert_allclose(motion.goal_position, [0.0, 0.0, -0.01], rtol=0, atol=1e-12)


def test_force_above_by_magnitude_ends_p1_and_starts_p2_from_the_measured_pose(
    skill: CompiledSkill,
) -> None:
    plant = Plant(skill)
    assert plant.run(5, wrench=[0.0, 0.0, -2.0, 0.0, 0.0, 0.0]) == [True] * 5  # not above 2 N
    assert plant.run(5, wrench=[0.0, 0.0, 0.0, 9.0, 9.0, 9.0]) == [True] * 5  # torques: no force
    x = np.array([0.001, -0.002, -0.003])
    assert plant.step([1.2, 1.6, -0.1, 0.0, 0.0, 0.0], x=x)  # |f| = 2.0025 N, at t = 10 ms
    b = plant.blender
    assert plant.history()[0] == ("touch", 1, 0.0, 0.01, "force_above", 1)
    assert (b.index, b.mu, b.attempts) == (1, 1, [1, 1, 0])
    assert (b.phases[1].id, b.phases[1].start_s, b.phases[1].kind) == ("press", 0.01, "apply_force")
    motion = b.policies[1].motion  # Alg. 1 line 8: x0 <- x_r; g = x0 + the offset
    np.testing.assert_array_equal(motion.start_position, x)
    np.testing.assert_allclose(motion.goal_position, x + [0.01, 0.0, 0.0], rtol=0, atol=1e-12)
    assert plant.controller.gains == [skill.primitives[0].gains, skill.primitives[1].gains]
    assert plant.controller.integral_resets == 2
    # entering P2 from the force-free P1, f_d takes over at once (no cross-fade)
    np.testing.assert_array_equal(plant.inp.f_d, [0.0, 0.0, -5.0, 0.0, 0.0, 0.0])


def test_force_above_along_an_axis_is_read_in_the_task_frame() -> None:
    touch = TOUCH.replace("threshold: 2.0}", "threshold: 2.0, axis: [0, 0, -1]}")
    skill = compile_skill(skill_text(touch=touch))
    half = math.sqrt(0.5)
    # the task frame turned 90° about world x: its −z axis is world +y
    plant = Plant(skill, task_position=(0.1, 0.2, 0.3), task_quaternion=(half, half, 0.0, 0.0))
    assert plant.run(3, wrench=[9.0, 0.0, 0.0, 0.0, 0.0, 0.0]) == [True] * 3  # off the axis
    assert plant.run(3, wrench=[0.0, 0.0, -9.0, 0.0, 0.0, 0.0]) == [True] * 3  # world −z
    assert plant.run(3, wrench=[0.0, -9.0, 0.0, 0.0, 0.0, 0.0]) == [True] * 3  # against it
    assert plant.run(3, wrench=[0.0, 1.9, 0.0, 0.0, 0.0, 0.0]) == [True] * 3  # short of 2 N
    assert plant.blender.index == 0
    assert plant.step([5.0, 2.1, 5.0, 0.0, 0.0, 0.0])
    assert plant.history()[0] == ("touch", 1, 0.0, 0.012, "force_above", 1)
    # P1's goal was the task pose of the file: 1 cm along task −z, world +y
    np.testing.assert_allclose(
        plant.blender.policies[0].motion.goal_position, [0.1, 0.21, 0.3], rtol=0, atol=1e-12
    )


def test_arrived_needs_both_the_position_and_the_orientation_tolerance() -> None:
    touch = TOUCH.replace(
        "{when: force_above, threshold: 2.0}",
        "{when: arrived, position_tolerance: 0.002, orientation_tolerance: 0.05}",
    )
    skill = compile_skill(skill_text(touch=touch))
    plant = Plant(skill)
    g = plant.blender.policies[0].motion.goal_position.copy()
    np.testing.assert_allclose(
        plant.blender.policies[0].motion.goal_quaternion, IDENTITY, atol=1e-12
    )
    assert plant.step(x=g + [0.0021, 0.0, 0.0])  # 2.1 mm off
    assert plant.step(x=g + [0.0012, 0.0012, 0.0012])  # 2.08 mm off
    assert plant.step(x=g + [0.0019, 0.0, 0.0], quat=quat_about_z(0.06))  # 0.06 rad off
    assert plant.step(wrench=[0.0, 0.0, -50.0, 0.0, 0.0, 0.0], x=g + [0.0, 0.0, 0.01])  # force
    assert plant.blender.index == 0
    assert plant.step(x=g + [0.0019, 0.0, 0.0], quat=-quat_about_z(0.04))  # q and −q alike
    assert plant.history()[0] == ("touch", 1, 0.0, 0.004, "arrived", 1)
    assert plant.blender.primitive.id == "press"


# ------------------------------------------------------------------ P2: completed, success


def test_completed_holds_once_the_motion_duration_has_passed(skill: CompiledSkill) -> None:
    plant = in_press(skill)
    assert plant.until_switch(wrench=PRESSING) == 200  # λ = 0.2 s after P2 began at t = 0
    assert plant.history()[1] == ("press", 1, 0.0, 0.2, "completed", 1)
    b = plant.blender
    assert (b.index, b.attempts) == (2, [1, 1, 1])
    np.testing.assert_array_equal(b.policies[2].motion.start_position, X0)
    np.testing.assert_allclose(b.policies[2].motion.goal_position, X0 + [0, 0, 0.02], atol=1e-12)


def test_completed_with_a_force_tolerance_waits_for_the_force_error() -> None:
    press = PRESS.replace("{when: completed}", "{when: completed, force_tolerance: 0.5}")
    plant = in_press(compile_skill(skill_text(press=press)))
    plant.controller.state.force_error = -0.6
    assert plant.run(250, wrench=PRESSING) == [True] * 250
    assert plant.blender.index == 1
    plant.controller.state.force_error = -0.4
    assert plant.until_switch(wrench=PRESSING) == 251
    assert plant.history()[1] == ("press", 1, 0.0, 0.251, "completed", 1)


def test_success_ends_p2_when_the_sensed_criterion_holds(skill: CompiledSkill) -> None:
    plant = in_press(skill)
    assert plant.run(30, wrench=PRESSING, depth_cm=2.999) == [True] * 30
    assert plant.step(PRESSING, depth_cm=3.0)
    assert plant.history()[1] == ("press", 1, 0.0, 0.031, "success", 1)
    assert plant.blender.primitive.id == "lift"


def test_the_force_cross_fades_into_the_next_primitive(skill: CompiledSkill) -> None:
    plant = in_press(skill)
    plant.run(200, wrench=PRESSING)  # completed at k = 200, lift from t = 0.2
    assert plant.blender.primitive.id == "lift"
    np.testing.assert_array_equal(plant.inp.f_d, PRESSING)  # at the switch, P2's f_d
    for tau_ms in range(1, 101):
        plant.step(PRESSING)  # the tool still pressing as P3 begins: eq. 9 keeps the force
        w = 0.5 - 0.5 * math.cos(math.pi * (tau_ms / 1000) / FORCE_BLEND_S) if tau_ms < 100 else 1
        np.testing.assert_allclose(plant.inp.f_d, (1 - w) * PRESSING, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(plant.inp.f_d, FREE)


# ------------------------------------------------------------------ contact loss


def test_contact_loss_is_debounced_by_min_duration(skill: CompiledSkill) -> None:
    plant = in_press(skill)
    assert plant.run(19, wrench=PRESSING) == [True] * 19
    assert plant.run(20, wrench=LOST) == [True] * 20  # below for 19 ms: not yet lost
    assert plant.run(10, wrench=PRESSING) == [True] * 10  # back in contact: the count restarts
    assert plant.until_switch(wrench=LOST) == 70  # below from k = 50, lost 20 ms later
    assert plant.history()[1] == ("press", 1, 0.0, 0.07, "contact_lost", 0)
    assert plant.blender.contact_losses == [0.07]


def test_a_contact_never_made_in_the_activation_is_not_lost(skill: CompiledSkill) -> None:
    plant = in_press(skill)  # the contact was made in P1, at the switch
    assert plant.until_switch(wrench=LOST) == 200
    assert plant.history()[1] == ("press", 1, 0.0, 0.2, "completed", 1)
    assert plant.blender.contact_losses == []


def test_contact_loss_repeats_p1_towards_the_last_contact_pose(skill: CompiledSkill) -> None:
    """Alg. 1 line 10 and eq. (20), second case: μ = 0, g <- the last pose in contact (2 mm on
    along the last contact force), x0 <- the measured pose; eq. (9) takes the force away
    within 10 ms of the measured force falling, long before the 20 ms debounce declares the
    loss."""
    plant = in_press(skill)
    wrench = np.array([0.3, 0.4, -5.0, 0.1, 0.0, 0.0])
    for k in range(1, 50):  # pressing while moving and turning
        plant.step(wrench, x=[0.0002 * k, 0.0, -0.001], quat=quat_about_z(0.002 * k))
    last_x, last_q = plant.x.copy(), plant.quat.copy()
    away = np.array([0.0098, 0.0, -0.004])
    pressing = np.array([0.0, 0.0, -5.0, 0.0, 0.0, 0.0])
    plant.step([0.0, 0.0, -0.9, 0.0, 0.0, 0.0], x=away)  # below 1 N: no longer in contact
    np.testing.assert_array_equal(plant.inp.f_d, pressing)  # one sample is no loss (filtered)
    shares = []
    for _ in range(9):
        plant.step(LOST, x=away)
        shares.append(float(plant.inp.f_d[2] / pressing[2]))
    assert shares[0] == 1.0 and shares[-1] == 0.0  # gone within 10 ms (eq. 9) ...
    assert all(a >= b for a, b in itertools.pairwise(shares))  # ... faded, not stepped
    assert any(0.0 < s < 1.0 for s in shares)
    assert plant.until_switch(wrench=LOST, x=away) == 70
    b = plant.blender
    assert plant.history()[:2] == [
        ("touch", 1, 0.0, 0.0, "force_above", 1),
        ("press", 1, 0.0, 0.07, "contact_lost", 0),
    ]
    assert plant.history()[2][:3] == ("touch", 2, 0.07) and math.isnan(b.phases[2].end_s)
    assert (b.index, b.mu, b.attempts, b.contact_losses, b.recoveries) == (
        0,
        0,
        [2, 1, 0],
        [0.07],
        0,
    )
    motion = b.policies[0].motion
    n = wrench[:3] / np.linalg.norm(wrench[:3])
    np.testing.assert_allclose(
        motion.goal_position, last_x + LOSS_GOAL_DEPTH * n, rtol=0, atol=1e-12
    )
    np.testing.assert_allclose(motion.goal_quaternion, last_q, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(motion.start_position, away)
    # the desired force was gone when the loss was declared, and stays so in P1
    np.testing.assert_array_equal(plant.inp.f_d, FREE)
    plant.run(20, wrench=LOST)
    np.testing.assert_array_equal(plant.inp.f_d, FREE)
    # contact made again: a recovery; P2 from the measured pose, its force at once
    assert plant.step(MAKING, x=last_x)
    assert plant.history()[2] == ("touch", 2, 0.07, 0.091, "force_above", 1)
    assert (b.index, b.attempts, b.recoveries, b.mu) == (1, [2, 2, 0], 1, 1)
    np.testing.assert_array_equal(b.policies[1].motion.start_position, last_x)
    np.testing.assert_array_equal(plant.inp.f_d, pressing)
    assert plant.controller.gains[-1] == skill.primitives[1].gains
    assert plant.controller.integral_resets == 4


def test_contact_lost_too_often_in_a_row_fails_the_skill(skill: CompiledSkill) -> None:
    assert MAX_LOSSES_IN_A_ROW == 5
    plant = in_press(skill)
    for _ in range(4):
        lose_contact(plant)
        make_contact(plant)
    b = plant.blender
    assert (b.status, b.recoveries, len(b.contact_losses)) == ("running", 4, 4)
    plant.run(5, wrench=PRESSING)
    while plant.step(LOST):
        pass
    assert b.status == "failed"
    assert b.reason == "press: contact lost 5 times in a row; re-establishing it did not hold"
    assert (b.recoveries, len(b.contact_losses), b.attempts) == (4, 5, [5, 5, 0])
    assert len(b.phases) == 10 and b.phases[-1].outcome == "contact_lost"
    assert b.phases[-1].mu == 0 and b.phases[-1].end_s == b.contact_losses[-1]


def test_a_completed_p2_resets_the_count_of_losses_in_a_row(skill: CompiledSkill) -> None:
    plant = in_press(skill)
    for _ in range(4):
        lose_contact(plant)
        make_contact(plant)
    plant.until_switch(wrench=PRESSING)  # completed
    lift = plant.blender.policies[2].motion.goal_position.copy()
    plant.until_switch(x=lift)  # arrived: the block again
    make_contact(plant)
    for _ in range(4):
        lose_contact(plant)
        make_contact(plant)
    b = plant.blender
    assert (b.status, len(b.contact_losses), b.recoveries, b.blocks_done) == ("running", 8, 8, 1)


# ------------------------------------------------------------------ the repeat block


def test_repeat_block_runs_again_until_max_count_then_fails(skill: CompiledSkill) -> None:
    plant = Plant(skill)
    assert run_block(plant, depth_cm=0.5)
    b = plant.blender
    assert (b.index, b.blocks_done, b.attempts, b.status) == (0, 1, [2, 1, 1], "running")
    assert run_block(plant, depth_cm=1.0)
    assert not run_block(plant, depth_cm=1.5)
    assert (b.status, b.blocks_done, b.attempts) == ("failed", 3, [3, 3, 3])
    assert b.reason == (
        "the repeated block ran 3 times and the success criterion did not hold (moved 30 mm "
        "along [0, 0, -1] from the origin, in contact: reached 0.015 m of 0.03)"
    )
    assert [(p.id, p.attempt, p.outcome, p.mu) for p in b.phases] == [
        (pid, n, outcome, 1)
        for n in (1, 2, 3)
        for pid, outcome in (("touch", "force_above"), ("press", "completed"), ("lift", "arrived"))
    ]
    # each phase begins where the one before ended, in steps of 1 ms
    for before, after in zip(b.phases, b.phases[1:], strict=False):
        assert after.start_s == before.end_s == round(after.start_s * 1000) / 1000


def test_repeat_block_ends_the_skill_when_the_sensed_criterion_holds(skill: CompiledSkill) -> None:
    plant = Plant(skill)
    assert run_block(plant, depth_cm=1.0)
    assert not run_block(plant, depth_cm=3.0)
    b = plant.blender
    assert (b.status, b.reason, b.blocks_done, len(b.phases)) == ("success", "", 2, 6)
    assert b.phases[-1].outcome == "arrived" and b.phases[-1].mu == 1


def test_repeat_block_is_left_for_the_primitive_after_it() -> None:
    after = (
        "  - id: probe\n    kind: establish_contact\n"
        "    motion: {offset: {translation: [0, 0, -0.02]}, duration: 0.2}\n"
        "    transitions:\n" + TOUCH + "\n"
        "  - id: away\n    kind: break_contact\n"
        "    motion: {offset: {translation: [0, 0, 0.01]}, duration: 0.2}\n"
        "    transitions:\n" + LIFT + "\n" + REPEAT
    )
    plant = Plant(compile_skill(skill_text(tail=after)))
    assert run_block(plant, depth_cm=3.5)
    b = plant.blender
    assert (b.primitive.id, b.blocks_done, b.attempts) == ("probe", 1, [1, 1, 1, 1, 0])
    make_contact(plant)
    goal = b.policies[4].motion.goal_position.copy()
    assert not plant.step(x=goal, depth_cm=3.5)
    assert (b.status, plant.history()[-1][0], plant.history()[-1][4]) == (
        "success",
        "away",
        "arrived",
    )


def test_the_end_without_the_criterion_fails_with_its_figures() -> None:
    plant = Plant(compile_skill(skill_text(tail="")))
    assert not run_block(plant, depth_cm=1.25)
    b = plant.blender
    assert (b.status, b.blocks_done) == ("failed", 0)
    assert b.reason == (
        "all primitives ran, but the success criterion did not hold (moved 30 mm along "
        "[0, 0, -1] from the origin, in contact: reached 0.0125 m of 0.03)"
    )


# ------------------------------------------------------------------ failing


def test_timeout_fails_the_skill(skill: CompiledSkill) -> None:
    plant = Plant(skill)
    assert plant.run(1000) == [True] * 1000
    assert not plant.step()
    b = plant.blender
    assert plant.history() == [("touch", 1, 0.0, 1.0, "timeout", 0)]
    assert (b.status, b.reason, b.mu) == ("failed", "touch: timeout", 0)


def test_timeout_counts_from_the_primitive_start() -> None:
    press = PRESS.replace("      - {when: completed}\n", "")
    plant = in_press(compile_skill(skill_text(press=press)))
    assert plant.run(999, wrench=PRESSING) == [True] * 999  # k = 1 ... 999
    assert not plant.step(PRESSING)
    assert plant.history()[1] == ("press", 1, 0.0, 1.0, "timeout", 0)
    assert plant.blender.reason == "press: timeout"


def test_fail_from_outside_closes_the_phase_as_aborted(skill: CompiledSkill) -> None:
    plant = in_press(skill)
    plant.run(22, wrench=PRESSING)
    b = plant.blender
    b.fail(0.023, "limits.max_tool_speed: 0.2 m/s")
    assert (b.status, b.reason) == ("failed", "limits.max_tool_speed: 0.2 m/s")
    assert plant.history()[-1][:5] == ("press", 1, 0.0, 0.023, "aborted")
    b.finish_phase(0.5)  # an ended phase keeps its end
    assert b.phases[-1].end_s == 0.023


def test_finish_phase_closes_an_open_phase(skill: CompiledSkill) -> None:
    plant = in_press(skill)
    plant.blender.finish_phase(0.042)
    assert plant.history()[-1] == ("press", 1, 0.0, 0.042, "", 1)


@pytest.mark.xfail(
    strict=True,
    reason="fail() leaves the aborted phase's μ at 1 (the PhaseRecord default), which the "
    "summary reports as 'succeeded'; the compiler gives every transition to 'fail' μ = 0",
)
def test_a_phase_aborted_from_outside_has_mu_zero(skill: CompiledSkill) -> None:
    plant = in_press(skill)
    plant.blender.fail(0.001, "limits")
    assert plant.blender.phases[-1].mu == 0


@pytest.mark.xfail(
    strict=True,
    reason="elapsed times are compared as differences of floats, t - t0 >= duration: a "
    "primitive started at t0 = 0.004 s completes its 0.2 s motion at 0.205 s, not 0.204 s "
    "(and a 20 ms debounce takes 21 ms for over half of all start steps)",
)
def test_a_duration_started_between_whole_milliseconds_is_met_on_time(
    skill: CompiledSkill,
) -> None:
    plant = Plant(skill)
    plant.run(4)
    plant.step(MAKING)  # P2 from t0 = 0.004
    assert plant.until_switch(wrench=PRESSING) == 204


# ------------------------------------------------------------------ a skill without a criterion


def _without_criterion(tail: str = REPEAT) -> CompiledSkill:
    text = skill_text(press=PRESS.replace("      - {when: success}\n", ""), tail=tail)
    head, _, rest = text.partition("success: {kind: displacement")
    assert rest, "the skill text has no criterion to remove"
    return compile_skill(head + rest.partition("\n")[2])


def test_without_a_criterion_the_skill_succeeds_when_its_primitives_complete() -> None:
    skill = _without_criterion(tail="")
    assert skill.success is None
    plant = Plant(skill)
    assert not run_block(plant, 4.0)  # nothing measures a task
    b = plant.blender
    assert (b.status, b.reason) == ("success", NO_CRITERION_REASON)
    assert [(p.id, p.outcome) for p in b.phases] == [
        ("touch", "force_above"),
        ("press", "completed"),
        ("lift", "arrived"),
    ]


def test_without_a_criterion_a_repeated_block_runs_max_count_times() -> None:
    plant = Plant(_without_criterion())
    b = plant.blender
    # a press past any depth ends nothing: there is no criterion to meet
    assert run_block(plant, 4.0)
    assert run_block(plant, 4.0)
    assert (b.status, b.blocks_done) == ("running", 2)
    assert not run_block(plant, 4.0)
    assert (b.status, b.blocks_done, b.attempts) == ("success", 3, [3, 3, 3])


def test_without_a_criterion_a_fail_still_fails() -> None:
    plant = Plant(_without_criterion(tail=""))
    assert plant.run(1000) == [True] * 1000  # no contact: touch times out after 1 s
    assert not plant.step()
    assert (plant.blender.status, plant.blender.reason) == ("failed", "touch: timeout")
