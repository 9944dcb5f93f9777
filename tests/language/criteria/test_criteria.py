"""Each success criterion's evaluator against synthetic measurement signals at 1 kHz: it holds
when what it senses says so and not before, through noise, for the time asked, over the whole
span; its state is reset for a second run; the registry finds every kind."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tactile_dsl.compiled import CheckContext, frozen_array
from tactile_dsl.geometry import quat_from_axis_angle, quat_mul, quat_to_matrix
from tactile_dsl.language.compiler import compile_skill
from tactile_dsl.language.criteria import CRITERIA
from tactile_dsl.language.criteria.displacement import DisplacementCriterion, SpanBins
from tactile_dsl.language.criteria.force_held import ForceHeldCriterion
from tactile_dsl.language.criteria.free_turn import FreeTurnCriterion
from tactile_dsl.language.criteria.pose_reached import PoseReachedCriterion

from ...conftest import ROOT

Z = frozen_array([0.0, 0.0, 1.0])
TILT = quat_from_axis_angle(np.array([0.0, 1.0, 0.0]), 0.5)  # a task frame 0.5 rad about y


def _ctx(task_position: object = (0.1, -0.2, 0.3), task_quaternion: object = TILT) -> CheckContext:
    return CheckContext(
        task_position=np.asarray(task_position, float),
        task_rotation=quat_to_matrix(np.asarray(task_quaternion, float)),
    )


def _world(ctx: CheckContext, local: object) -> np.ndarray:
    """A task-frame point in the world."""
    return ctx.task_position + ctx.task_rotation @ np.asarray(local, float)


def test_the_registry_has_every_kind() -> None:
    assert set(CRITERIA) == {"force_held", "displacement", "pose_reached", "free_turn"}


# ------------------------------------------------------------------ force_held


def test_force_held_needs_the_force_without_a_break_for_its_duration() -> None:
    c = ForceHeldCriterion(5.0, None, 0.2, Z)
    ctx, state = _ctx(), c.new_state()
    c.reset(state, ctx)
    rng = np.random.default_rng(0)
    world_z = ctx.task_rotation @ Z
    held_at = None
    for k in range(600):
        ctx.t = k / 1000
        # 6 N ± 0.15 N along the task z, with one dip below 5 N at 100 ms: the count restarts
        f = 6.0 + 0.15 * rng.standard_normal() - (2.0 if k == 100 else 0.0)
        ctx.wrench = np.r_[f * world_z + [0.0, 3.0, 0.0] @ np.eye(3), 0.0, 0.0, 0.0]
        ctx.force = float(np.linalg.norm(ctx.wrench[:3]))
        if c.update(state, ctx) and held_at is None:
            held_at = ctx.t
    # 200 ms from the sample after the dip (to a cycle: times are compared as float differences)
    assert held_at == pytest.approx(0.301, abs=1.01e-3)
    assert state.holds and state.value == pytest.approx(0.2, abs=1.01e-3)


def test_force_held_within_a_tolerance_and_by_magnitude() -> None:
    banded = ForceHeldCriterion(5.0, 0.5, 0.05, None)
    ctx, state = _ctx(), banded.new_state()
    banded.reset(state, ctx)
    for k in range(200):  # 8 N: above the band, never held
        ctx.t, ctx.force = k / 1000, 8.0
        assert not banded.update(state, ctx)
    held = [False]
    for k in range(200, 260):  # 5.4 N: in the band, held from 200 ms
        ctx.t, ctx.force = k / 1000, 5.4
        held.append(banded.update(state, ctx))
    assert held.index(True) in (51, 52)  # 50 ms on, to a cycle
    banded.reset(state, ctx)  # a second run starts afresh
    assert not state.holds and state.value == -math.inf


# ------------------------------------------------------------------ displacement


def _rise(c: DisplacementCriterion, heights: np.ndarray, contact: np.ndarray) -> list[bool]:
    ctx, state = _ctx(), c.new_state()
    ctx.x = _world(ctx, [0.0, 0.0, 0.05])
    c.reset(state, ctx)
    out = []
    for k, (h, touching) in enumerate(zip(heights, contact, strict=True)):
        ctx.t, ctx.in_contact = k / 1000, bool(touching)
        ctx.x = _world(ctx, [0.001, 0.0, h])
        out.append(c.update(state, ctx))
    return out


def test_displacement_counts_a_rise_from_the_first_contact_only_in_contact() -> None:
    """A screw head at 2 mm that rises 1.5 mm under a bit that touches, lifts 12 mm off (not in
    contact: not counted) and comes back; 5 µm of noise on the measured tip."""
    c = DisplacementCriterion(Z, 0.00148, "first_contact", True, None)
    rng = np.random.default_rng(1)
    n = 3000
    head = 0.002 + np.linspace(0.0, 0.0016, n)
    contact = np.ones(n, bool)
    contact[:100] = False  # the approach, from 50 mm down
    contact[1000:1500] = False  # lifted off between strokes
    heights = np.where(contact, head, 0.014) + 5e-6 * rng.standard_normal(n)
    heights[:100] = np.linspace(0.05, 0.002, 100)
    held = _rise(c, heights, contact)
    first = held.index(True)
    # the rise from the first contact (at 2.05 mm) reaches 1.48 mm at about 0.958 n
    assert 0.95 * n < first < 0.97 * n and not any(held[1000:1500])
    c2 = DisplacementCriterion(Z, 0.00148, "first_contact", False, None)
    assert _rise(c2, heights, contact)[1000]  # counted out of contact: the lift looks like one


def test_displacement_does_not_hold_short_of_its_threshold_or_without_contact() -> None:
    c = DisplacementCriterion(Z, 0.00148, "first_contact", True, None)
    n = 2000
    heights = 0.002 + np.linspace(0.0, 0.00145, n)  # 1.45 mm: 30 µm short
    assert not any(_rise(c, heights, np.ones(n, bool)))
    assert not any(_rise(c, heights + 0.01, np.zeros(n, bool)))  # never in contact: no reference


def _cut(c: DisplacementCriterion, xs: np.ndarray, depth: np.ndarray) -> tuple[bool, float]:
    ctx, state = _ctx(), c.new_state()
    ctx.x = _world(ctx, [0.0, 0.0, 0.03])
    c.reset(state, ctx)
    held = False
    for k, (x, d) in enumerate(zip(xs, depth, strict=True)):
        ctx.t, ctx.in_contact = k / 1000, True
        ctx.x = _world(ctx, [x, 0.0, 0.001 - d])
        held = c.update(state, ctx)
    return held, state.value


def test_displacement_over_a_span_needs_every_bin() -> None:
    """A blade drawn from 0 to 50 mm: 4 mm deep over the line except where it rose to 2 mm
    around 20.5 mm; and drawn only to 30 mm."""
    over = SpanBins(frozen_array([1.0, 0.0, 0.0]), 0.0, 0.042, 42)
    c = DisplacementCriterion(frozen_array([0.0, 0.0, -1.0]), 0.003, "first_contact", True, over)
    xs = np.linspace(0.0, 0.05, 5000)
    deep = np.where(xs < 0.001, xs * 4.0, 0.004)  # pressed in over the first millimetre
    assert _cut(c, xs, deep) == (True, pytest.approx(0.004, abs=1e-4))
    # 2 mm deep over 19.7-21.3 mm: the whole of the bin [20, 21) mm (a bin keeps its deepest)
    shallow = np.where(abs(xs - 0.0205) < 0.0008, 0.002, deep)
    held, least = _cut(c, xs, shallow)
    assert not held and least == pytest.approx(0.002, abs=1e-6)
    held, least = _cut(c, xs * 0.6, deep)  # to 30 mm: the bins beyond are never seen
    assert not held and least == -math.inf


# ------------------------------------------------------------------ pose_reached


def test_pose_reached_within_its_tolerances_in_the_task_frame() -> None:
    goal_q = quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), 0.3)
    c = PoseReachedCriterion(frozen_array([0.01, 0.0, 0.02]), 0.002, frozen_array(goal_q), 0.05)
    ctx, state = _ctx(), c.new_state()
    c.reset(state, ctx)
    task_q = TILT
    ctx.x = _world(ctx, [0.0115, 0.001, 0.02])  # 1.8 mm off
    ctx.quat = quat_mul(task_q, quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), 0.36))
    assert not c.update(state, ctx)  # 0.06 rad off
    ctx.quat = quat_mul(task_q, quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), 0.34))
    assert c.update(state, ctx)
    c.reset(state, ctx)
    ctx.x = _world(ctx, [0.0125, 0.001, 0.02])  # 2.7 mm off
    assert not c.update(state, ctx) and state.value == pytest.approx(0.0027, abs=1e-4)


# ------------------------------------------------------------------ free_turn


def _turn(c: FreeTurnCriterion, rate: float, moments: np.ndarray, contact: np.ndarray) -> bool:
    ctx, state = _ctx(), c.new_state()
    z_world = ctx.task_rotation @ Z
    base = quat_mul(TILT, np.array([0.0, 1.0, 0.0, 0.0]))  # the tool pointing down the axis
    ctx.quat = base
    c.reset(state, ctx)
    held = False
    for k, (m, touching) in enumerate(zip(moments, contact, strict=True)):
        ctx.t, ctx.in_contact = k / 1000, bool(touching)
        ctx.quat = quat_mul(quat_from_axis_angle(z_world, rate * k / 1000), base)
        ctx.wrench = np.r_[0.0, 0.0, 0.0, m * z_world]
        held = c.update(state, ctx)
    return held


def test_free_turn_counts_the_turn_while_the_moment_stays_below() -> None:
    """0.5 rad/s about the task z for 4 s (2 rad): free (0.003 Nm ± 0.001) it holds at 1.5 rad;
    in the thread (0.03 Nm) never; one spike restarts the count; out of contact nothing counts."""
    c = FreeTurnCriterion(Z, 1.5, 0.01)
    rng = np.random.default_rng(2)
    n = 4000
    free = 0.003 + 0.001 * rng.standard_normal(n)
    assert _turn(c, 0.5, free, np.ones(n, bool))
    assert not _turn(c, 0.5, np.full(n, 0.03), np.ones(n, bool))
    spiked = free.copy()
    spiked[1500] = 0.05  # at 0.75 rad: 1.25 rad counted after it
    assert not _turn(c, 0.5, spiked, np.ones(n, bool))
    half = np.ones(n, bool)
    half[:2000] = False
    assert not _turn(c, 0.5, free, half)
    assert not _turn(c, -0.5, free, np.ones(n, bool))  # the other way round: not unscrewing


def test_the_shipped_skills_compile_their_sensed_criteria() -> None:
    kinds = {
        name: compile_skill((ROOT / "skills" / f"{name}.yaml").read_text(), f"{name}.yaml")
        for name in ("unscrew", "lever", "lever_inclined", "cut")
    }
    for skill in kinds.values():
        assert isinstance(skill.success, DisplacementCriterion) and skill.check is not None
    assert kinds["cut"].success.describe() == (
        "moved 3 mm along [0, 0, -1] from the first contact, in contact at 3 N or more, over "
        "0.008 to 0.042 m (34 bins)"
    )
