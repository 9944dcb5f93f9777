"""The compiler: shipped skills compile; θ resolution, overrides and the semantic checks."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from tactile_dsl.compiled import CompiledSkill, PrimitiveKind
from tactile_dsl.errors import SkillFileError
from tactile_dsl.language.compiler import check_document, check_skill, compile_skill, load_skill
from tactile_dsl.language.conditions.contact_lost import ContactLostCondition
from tactile_dsl.language.conditions.force_above import ForceAboveCondition
from tactile_dsl.language.conditions.timeout import TimeoutCondition
from tactile_dsl.language.criteria.displacement import DisplacementCriterion
from tactile_dsl.language.source import parse_source_text

from ..conftest import ROOT, SKILLS
from ..edits import CUT, LEVER, UNSCREW, edit, problems


def messages(text: str, *overrides: str) -> list[str]:
    result = check_document(parse_source_text(text, "t.yaml"), overrides)
    return [f"{'.'.join(map(str, p.loc))}: {p.message}" for p in result.problems]


def errors(text: str, *overrides: str) -> list[str]:
    result = check_document(parse_source_text(text, "t.yaml"), overrides)
    return [f"{'.'.join(map(str, p.loc))}: {p.message}" for p in result.errors]


@pytest.mark.parametrize("path", SKILLS, ids=[p.stem for p in SKILLS])
def test_shipped_skill_compiles_without_problems(path: Path) -> None:
    result = check_skill(path)
    assert result.problems == ()
    policy = result.policy
    assert isinstance(policy, CompiledSkill)
    kinds = [p.kind for p in policy.primitives]
    assert kinds[0] is PrimitiveKind.ESTABLISH_CONTACT
    assert kinds[-1] is PrimitiveKind.BREAK_CONTACT
    assert PrimitiveKind.APPLY_FORCE in kinds
    for p in policy.primitives:
        assert p.motion.duration > 0
        assert any(isinstance(t.condition, TimeoutCondition) for t in p.transitions)
        if p.kind is PrimitiveKind.APPLY_FORCE:
            lost = [t for t in p.transitions if isinstance(t.condition, ContactLostCondition)]
            assert len(lost) == 1 and lost[0].mu == 0 and lost[0].contact_loss
            target = policy.primitives[lost[0].target.index]
            assert target.kind is PrimitiveKind.ESTABLISH_CONTACT
            assert np.linalg.norm(p.force.wrench[:3]) < policy.limits.max_contact_force
        # compiled arrays are read-only
        if p.motion.position is not None:
            with pytest.raises(ValueError, match="read-only"):
                p.motion.position[0] = 1.0


def test_lever_and_lever_inclined_share_every_primitive_parameter() -> None:
    flat, inclined = (load_skill(Path("skills") / n) for n in ("lever.yaml", "lever_inclined.yaml"))
    from tactile_dsl.language.describe import policy_to_dict

    a, b = policy_to_dict(flat), policy_to_dict(inclined)
    assert a["primitives"] == b["primitives"]
    assert a["params"] == b["params"] and a["limits"] == b["limits"]
    assert flat.scene_settings["inclination_deg"] == 0.0
    assert inclined.scene_settings["inclination_deg"] > 0.0


def test_unscrew_resolves_theta_and_matches_the_seed() -> None:
    policy = load_skill("skills/unscrew.yaml")
    turn = policy.primitive("turn")
    assert turn.force.mode == "wrench"
    np.testing.assert_allclose(turn.force.wrench, [0, 0, -5.0, 0, 0, 0])  # the seed's ≈ 5 N
    # each stroke turns the bit from bit_orientation to bit_turned: 2.4 rad about the screw axis
    engage, release = policy.primitive("engage"), policy.primitive("release")
    assert turn.motion.mode == "goal" and turn.motion.orientation is not None
    assert engage.motion.orientation is not None and release.motion.orientation is not None
    np.testing.assert_allclose(engage.motion.orientation, release.motion.orientation)
    from tactile_dsl.geometry import quat_conj, quat_mul

    rel = quat_mul(turn.motion.orientation, quat_conj(engage.motion.orientation))
    np.testing.assert_allclose(rel[1:3], 0.0, atol=1e-6)  # about the task z axis only
    assert 2 * math.atan2(rel[3], rel[0]) == pytest.approx(2.4, abs=1e-4)  # counter-clockwise
    assert release.transitions[0].target.kind == "repeat"
    assert policy.repeat is not None and policy.repeat.max_count == 12
    assert isinstance(engage.transitions[0].condition, ForceAboveCondition)
    c = policy.success
    assert isinstance(c, DisplacementCriterion) and c.at_least == 0.00135 and c.in_contact
    np.testing.assert_array_equal(c.axis, [0.0, 0.0, 1.0])
    assert c.reference == "first_contact" and c.over is None
    assert policy.check is not None and (policy.check.metric, policy.check.at_least) == (
        "screw_turns",
        3.0,
    )


def test_override_changes_theta_everywhere_it_is_used(unscrew_text: str) -> None:
    policy = compile_skill(
        unscrew_text, overrides=["params.press_force=6.5", "params.stroke_angle=2"]
    )
    np.testing.assert_allclose(policy.primitive("turn").force.wrench[2], -6.5)
    release_r = policy.primitive("release").motion.rotation
    assert release_r is not None
    np.testing.assert_allclose(release_r, [0, 0, -2.0])
    assert policy.overrides == {"press_force": 6.5, "stroke_angle": 2.0}


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("params.press_forse=6", "unknown parameter 'press_forse'; did you mean 'press_force'?"),
        (
            "params.press_force=[1, 2, 3]",
            "is a single number in the file; the override gives a list",
        ),
        ("params.press_force=strong", "is not a number or a list of numbers"),
        ("scene.pitch_mm=1", "unknown namespace 'scene'"),
        ("press_force", "expected KEY=VALUE"),
    ],
)
def test_bad_overrides_are_reported(unscrew_text: str, override: str, message: str) -> None:
    result = check_document(parse_source_text(unscrew_text, "u.yaml"), [override])
    assert not result.ok
    (p,) = result.problems
    assert message in p.message
    assert p.path == f"--set {override}"


def test_override_pushing_force_over_the_limit_is_caught(unscrew_text: str) -> None:
    assert errors(unscrew_text, "params.press_force=16") == [
        "primitives.1.force.wrench: the desired force 16 N must be below "
        "limits.max_contact_force (15 N)"
    ]


def test_all_semantic_problems_are_reported_at_once(unscrew_text: str) -> None:
    text = (
        unscrew_text.replace("first: engage", "first: trun")
        .replace("max_contact_force: 15.0", "max_contact_force: 25.0")
        .replace("{when: completed}", "{when: arrived, then: engage}")
    )
    assert errors(text) == [
        "primitives.1.transitions.1.then: 'engage' is not after this primitive: transitions jump "
        "forward; use 'repeat' to run primitives again",
        "repeat.first: unknown primitive 'trun'; did you mean 'turn'? "
        "(valid: engage, release, turn)",
        "limits.max_contact_force: 25 N must sit below limits.reflex_force (20 N), or the robot's "
        "reflex stops the skill first",
    ]


def test_transition_not_allowed_for_the_kind(unscrew_text: str) -> None:
    text = unscrew_text.replace(
        "      - {when: force_above, threshold: 2.0}", "      - {when: contact_lost}"
    )
    assert errors(text) == [
        "primitives.0.transitions.0.when: 'contact_lost' is not a transition of "
        "establish_contact; valid: arrived, force_above, timeout"
    ]


def test_dmp_weights_must_match_the_basis(unscrew_text: str) -> None:
    text = unscrew_text.replace(
        "      duration: 5.0\n",
        "      duration: 5.0\n      dmp:\n        basis_functions: 3\n"
        "        weights: {orientation: [[0, 1, 2], [0, 0, 0], [1, 1]]}\n",
    )
    assert errors(text) == [
        "primitives.1.motion.dmp.weights.orientation: expected 3 rows of 3 weights "
        "(dmp.basis_functions), got 3 rows of [2, 3]"
    ]


def test_learned_weights_are_carried_as_arrays(unscrew_text: str) -> None:
    text = unscrew_text.replace(
        "      duration: 5.0\n",
        "      duration: 5.0\n      dmp:\n        basis_functions: 2\n"
        "        weights: {orientation: [[0.5, 1], [0, 0], [1, -1]]}\n",
    )
    w = compile_skill(text).primitive("turn").motion.dmp.weights_orientation
    assert w is not None and w.shape == (3, 2)
    np.testing.assert_array_equal(w[2], [1, -1])


def test_goal_outside_the_workspace(unscrew_text: str) -> None:
    text = unscrew_text.replace("position: [0.0, 0.0, $contact_depth]", "position: [0.2, 0.0, 0.0]")
    assert errors(text) == [
        "primitives.0.motion.goal.position: goal [0.2, 0, 0] m lies outside limits.workspace "
        "[[-0.05, -0.05, -0.01], [0.05, 0.05, 0.3]]"
    ]


def test_speed_estimate_uses_the_minimum_jerk_peak(unscrew_text: str) -> None:
    # 10 mm in 0.15 s: 1.875 * 0.01 / 0.15 = 0.125 m/s > 0.1 m/s; the rotation is turned off
    text = unscrew_text.replace(
        "        rotation: {axis: [0, 0, 1], angle: -$stroke_angle}\n        frame: task\n"
        "      duration: 4.0",
        "        frame: task\n      duration: 0.15",
    )
    found = errors(text)
    assert len(found) == 1 and "peak speed would be 0.125 m/s" in found[0]


def test_unused_parameter_is_a_warning_not_an_error(unscrew_text: str) -> None:
    text = unscrew_text.replace("params:", "params:\n  leftover: 1.0", 1)
    result = check_document(parse_source_text(text, "t.yaml"))
    assert result.ok
    (w,) = result.warnings
    assert w.loc == ("params", "leftover") and "never used" in w.message


def test_contact_loss_needs_an_earlier_establish_contact() -> None:
    text = (
        Path("skills/cut.yaml")
        .read_text()
        .replace(
            "      - {when: completed}",
            "      - {when: completed}\n      - {when: contact_lost, then: lift}",
        )
    )
    assert errors(text) == [
        "primitives.1.transitions.2.then: after a contact loss the skill repeats an earlier "
        "establish_contact (Alg. 1 line 10); 'lift' is not one"
    ]


def test_contact_may_be_established_in_stages_but_not_again_after_force() -> None:
    """P1s in a row (align in front of the gap, then enter it) are one establishing phase; a P1
    after a P2, with no P3 between, is still refused."""
    lever = compile_skill(LEVER.read_text())
    assert [p.kind.symbol for p in lever.primitives] == ["P1", "P1", "P1", "P2", "P2", "P3"]
    text = (
        UNSCREW.read_text()
        .replace(
            "  - id: release\n    kind: break_contact",
            "  - id: again\n    kind: establish_contact",
            1,
        )
        .replace("repeat: {first: engage, last: release, max_count: 12}\n", "")
    )
    assert any("'again' establishes contact while already in contact" in e for e in errors(text))


def test_the_re_entry_after_a_contact_loss_is_in_the_language() -> None:
    """contact_lost's resume: 'last_contact' (Alg. 1 line 10, the default) or 'goal' (the P1's
    own goal, as the lever's nose must re-enter under a lid that may have shut)."""
    lever = compile_skill(LEVER.read_text())
    for p in lever.primitives[3:5]:  # pry, open
        (lost,) = [t for t in p.transitions if t.contact_loss]
        assert lever.primitives[lost.target.index].id == "align"
        assert not lost.resume_at_contact
    unscrew = compile_skill(UNSCREW.read_text())
    (lost,) = [t for t in unscrew.primitive("turn").transitions if t.contact_loss]
    assert lost.resume_at_contact  # written without resume: the default
    bad = LEVER.read_text().replace("resume: goal", "resume: home", 1)
    assert errors(bad) == [
        "primitives.3.transitions.2.resume: 'home' is not valid here; (valid: goal, last_contact)"
    ]


def test_stiffness_force_model_is_checked_at_the_goal() -> None:
    text = (
        Path("skills/lever.yaml")
        .read_text()
        .replace(
            "      wrench: [0, 0, $lift_force, 0, 0, 0]\n      frame: task\n",
            "      stiffness: [0, 0, 2000]\n      zero_force_position: [0, 0, 0.05]\n",
            1,
        )
        .replace(  # the pry to a goal in the task frame (the shipped one is an offset)
            "      offset: {translation: $to_arc_mid, frame: task}",
            "      goal: {position: [0.0606, 0.0, 0.0146]}",
            1,
        )
    )
    # at the goal z = 0.0146: 2000 * (0.05 - 0.0146) = 70.8 N
    found = errors(text)
    assert found == [
        "primitives.3.force.stiffness: at the goal the model asks for 70.8 N (eq. 8), not below "
        "limits.max_contact_force (18 N)"
    ]


def test_a_stiffness_force_bound_is_checked_against_the_contact_force_limit() -> None:
    """max_force bounds eq. 8 (and so the check at the goal); it must itself be below
    limits.max_contact_force (15 N in skills/cut.yaml)."""
    text = CUT.read_text(encoding="utf-8")
    assert errors(text, "params.press_force=15") == [
        "primitives.1.force.max_force: max_force 15 N must be below limits.max_contact_force (15 N)"
    ]
    # the draw to a goal 20 mm above x_zf, x_zf from the task frame's origin (the shipped x_zf
    # is measured from the first touch: known only once the blade has touched)
    to_goal = text.replace(
        "      zero_force_from: first_contact   # the surface as touched, not as perceived\n", "", 1
    ).replace("  line_end: [0.05, 0.0, -0.0064]", "  line_end: [0.05, 0.0, 0.0126]", 1)
    # without the bound, Ω (x_zf − x) at that goal asks for 100 N
    unbounded = to_goal.replace("      max_force: $press_force\n", "", 1)
    assert errors(unbounded) == [
        "primitives.1.force.stiffness: at the goal the model asks for 100 N (eq. 8), not below "
        "limits.max_contact_force (15 N)"
    ]
    assert errors(to_goal) == []


def test_load_skill_raises_with_every_problem(tmp_path: Path) -> None:
    f = tmp_path / "bad.yaml"
    f.write_text("skill: Bad Name\nversion: x\n")
    with pytest.raises(SkillFileError) as info:
        load_skill(f)
    locs = {p.loc for p in info.value.problems}
    assert locs == {
        ("skill",),
        ("version",),
        ("tool",),
        ("task_frame",),
        ("primitives",),
    }  # not success: optional (a skill without it succeeds by its primitives)


def test_readme_example_is_a_valid_skill() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    block = readme.split("```yaml\n", 1)[1].split("```", 1)[0]
    result = check_document(parse_source_text(block, "README.md"))
    assert result.problems == ()
    assert result.policy is not None
    assert [p.id for p in result.policy.primitives] == ["engage", "turn", "release"]


def test_contact_loss_threshold_must_sit_below_the_contact_threshold(unscrew_text: str) -> None:
    text = unscrew_text.replace("force_below: 1.0, min_duration", "force_below: 2.5, min_duration")
    assert errors(text) == [
        "primitives.1.transitions.2.force_below: contact_lost counts contact as lost below 2.5 N, "
        "not below the 2 N at which 'engage' counts it as made; lower force_below"
    ]


def test_simulation_section_is_checked_against_its_scene(unscrew_text: str) -> None:
    text = unscrew_text.replace(
        "settings: {pitch_mm: 0.5, turns_required: 3.0, inclination_deg: 0.0}",
        "settings: {pitch_m: 0.5, turns_required: 3.0, inclination_deg: 60.0}",
    ).replace("check: {metric: screw_turns", "check: {metric: lid_angle")
    found = errors(text)
    assert any(
        "simulation.settings.pitch_m: the unscrew scene has no setting 'pitch_m'; "
        "did you mean 'pitch_mm'" in f
        for f in found
    ), found
    assert any(
        "simulation.settings.inclination_deg: must lie in [0, 45], got 60" in f for f in found
    ), found
    assert (
        "simulation.check.metric: the unscrew scene reports 'screw_turns', not 'lid_angle'" in found
    ), found


INCONSISTENT_CASES = [
    # a negative virtual stiffness through θ
    (
        CUT,
        "press_stiffness: [0.0, 0.0, 5000.0]",
        "press_stiffness: [0.0, 0.0, -5000.0]",
        "force.stiffness: element 2: must lie in [0, 100000] N/m, got "
        "$press_stiffness = [0, 0, -5000]",
    ),
    # a desired force below the contact-loss threshold loses contact by design
    (
        UNSCREW,
        "value: 5.0\n    unit: N",
        "value: 0.5\n    unit: N",
        "the desired force 0.5 N is not above the force below which contact_lost counts "
        "contact as lost (1 N)",
    ),
    # a primitive that can only fail
    (
        UNSCREW,
        "      - {when: force_above, threshold: 2.0}\n"
        "      - {when: timeout, after: 8.0, then: fail}",
        "      - {when: timeout, after: 8.0, then: fail}",
        "'engage' has no transition that leads on",
    ),
    # motion longer than the skill's timeout, without a repeat block
    (LEVER, "      duration: 2.0\n", "      duration: 500.0\n", "the skill would always time out"),
]


@pytest.mark.parametrize(
    ("path", "old", "new", "expected"),
    INCONSISTENT_CASES,
    ids=[c[3][:40] for c in INCONSISTENT_CASES],
)
def test_inconsistent_skill_is_reported_at_its_position(
    path: Path, old: str, new: str, expected: str
) -> None:
    found = problems(edit(path, old, new))
    assert any(expected in p for p in found), found
    assert all(p.startswith("t.yaml:") for p in found), found


def test_apply_force_after_break_contact_is_refused() -> None:
    # insert P1, pry P2, open P2, withdraw P3 (jumps to again), touch P1, again P2, away P3
    tail = (
        "    transitions: [{when: arrived, then: again}]\n"
        "  - id: touch\n    kind: establish_contact\n    motion: {offset: {}, duration: 1.0}\n"
        "  - id: again\n    kind: apply_force\n    motion: {offset: {}, duration: 1.0}\n"
        "    force: {wrench: [0, 0, 6, 0, 0, 0]}\n"
        "  - id: away\n    kind: break_contact\n"
        "    motion: {offset: {translation: [0, 0, 0.01]}, duration: 1.0}\n"
    )
    old = "      offset: {translation: [0.03, 0.0, 0.03], frame: task}\n      duration: 2.0\n"
    found = problems(edit(LEVER, old, old + tail))
    assert len(found) == 1, found
    assert "after 'withdraw' the tool is out of contact, but 'again' starts in contact" in found[0]


def test_contact_hysteresis_check_reads_referenced_thresholds() -> None:
    text = edit(
        UNSCREW, "{when: force_above, threshold: 2.0}", "{when: force_above, threshold: $thr}"
    )
    text = text.replace("params:                           # θ", "params:\n  thr: 0.5\n  # θ", 1)
    found = problems(text)
    assert any("not below the 0.5 N at which 'engage' counts it as made" in p for p in found), found


def test_offset_rotation_over_pi_keeps_its_winding() -> None:
    text = (
        UNSCREW.read_text()
        .replace("value: 2.6", "value: 3.5")
        .replace("      duration: 5.0\n", "      duration: 7.0\n")
        .replace("      duration: 4.0\n", "      duration: 7.0\n")
    )
    result = check_document(parse_source_text(text, "t.yaml"))
    assert result.policy is not None, [p.format() for p in result.problems]
    r = result.policy.primitive("turn").motion.rotation
    assert r is not None and abs(r[2] - 3.5) < 1e-12  # not wrapped to 3.5 - 2π


def test_skill_level_problem_is_reported_once() -> None:
    found = problems(edit(UNSCREW, "delta_frc: 0.005", "delta_frc: $contact_depth"))
    assert len(found) == 1 and "gains.delta_frc" in found[0]


def test_transitions_are_checked_in_the_order_written_then_the_defaults() -> None:
    cut = load_skill("skills/cut.yaml")
    p2 = next(p for p in cut.primitives if p.kind is PrimitiveKind.APPLY_FORCE)
    # written: success, completed; appended: the default contact_lost, then the default timeout
    assert [(t.name, t.implicit) for t in p2.transitions] == [
        ("success", False),
        ("completed", False),
        ("contact_lost", True),
        ("timeout", True),
    ]


def test_a_primitive_without_transitions_gets_its_kinds_end_then_the_defaults() -> None:
    text = Path("skills/cut.yaml").read_text()
    start = text.index("    transitions:\n      - {when: success}")
    end = text.index("      - {when: completed}\n", start) + len("      - {when: completed}\n")
    policy = compile_skill(text[:start] + text[end:])
    p2 = next(p for p in policy.primitives if p.kind is PrimitiveKind.APPLY_FORCE)
    assert [(t.name, t.implicit) for t in p2.transitions] == [
        ("completed", True),
        ("contact_lost", True),
        ("timeout", True),
    ]


def test_a_timeout_shorter_than_the_guarded_approach_is_a_warning() -> None:
    text = (ROOT / "skills" / "unscrew.yaml").read_text()
    short = text.replace(
        "{when: timeout, after: 8.0, then: fail}", "{when: timeout, after: 5.0, then: fail}", 1
    )
    assert messages(short) == [
        "primitives.0.transitions.1.after: the timeout after 5 s may end 'engage' before its "
        "guarded approach is through: λ = 4 s plus up to 18 mm at 5 mm/s is 7.6 s"
    ]
    assert messages(text) == []


# ------------------------------------------------------------------ success is optional

_LEVER_TEXT = LEVER.read_text(encoding="utf-8")
NO_CRITERION = edit(
    LEVER, _LEVER_TEXT[_LEVER_TEXT.index("success:\n") : _LEVER_TEXT.index("\nsimulation:")], ""
)


def test_a_skill_without_success_validates_and_compiles_with_none() -> None:
    text = NO_CRITERION.replace("      - {when: success}\n", "").replace(
        "      - {when: success}                 # the lid already open (a retry after a loss)\n",
        "",
    )
    result = check_document(parse_source_text(text, "t.yaml"))
    assert result.errors == ()
    assert result.policy is not None and result.policy.success is None
    press = load_skill(ROOT / "skills" / "press.yaml")  # a sensed criterion, no ground truth
    assert press.success is not None and press.success.kind == "force_held"
    assert press.check is None and press.scene == "surface"


def test_when_success_without_a_criterion_is_an_error_at_its_when() -> None:
    lines = [
        n
        for n, text in enumerate(NO_CRITERION.splitlines(), 1)
        if text.strip().startswith("- {when: success}")
    ]
    prims = load_skill(ROOT / "skills" / "lever.yaml").primitives
    index = [i for i, p in enumerate(prims) if p.id in ("pry", "open")]
    assert problems(NO_CRITERION) == [
        f"t.yaml:{line}:16: primitives.{i}.transitions.0.when: the skill has no success "
        "criterion (`success`) for this transition to check; without one the skill succeeds "
        "when its primitives complete"
        for line, i in zip(lines, index, strict=True)
    ]


def test_a_check_on_a_scene_without_a_ground_truth_metric_is_an_error() -> None:
    text = (ROOT / "skills" / "press.yaml").read_text(encoding="utf-8")
    bad = text.rstrip("\n") + "\n  check: {metric: screw_turns, at_least: 1.0}\n"
    assert errors(bad) == [
        "simulation.check.metric: the surface scene has no ground-truth metric a check may be "
        "written on"
    ]
