"""Each condition's run-time check, reset and description, on a hand-filled context."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tactile_dsl.compiled import CheckContext, frozen_array
from tactile_dsl.geometry import quat_to_matrix
from tactile_dsl.language.conditions.arrived import ArrivedCondition
from tactile_dsl.language.conditions.completed import CompletedCondition
from tactile_dsl.language.conditions.contact_lost import ContactLostCondition
from tactile_dsl.language.conditions.force_above import ForceAboveCondition
from tactile_dsl.language.conditions.success import SuccessCondition
from tactile_dsl.language.conditions.timeout import TimeoutCondition


def _ctx(**values: object) -> CheckContext:
    ctx = CheckContext()
    for k, v in values.items():
        setattr(ctx, k, v)
    return ctx


def test_arrived_within_both_tolerances() -> None:
    c = ArrivedCondition(0.002, 0.05)
    ctx = _ctx(x=np.array([0.0, 0.0, 0.0015]), goal_position=np.zeros(3))
    assert c.holds(ctx, c.new_state())
    ctx.x = np.array([0.0, 0.0, 0.0025])
    assert not c.holds(ctx, None)
    ctx.x = np.zeros(3)
    half = 0.5 * 0.06  # 0.06 rad about z: outside 0.05 rad
    ctx.quat = np.array([math.cos(half), 0.0, 0.0, math.sin(half)])
    assert not c.holds(ctx, None)
    assert c.describe() == "arrived within 2 mm, 0.05 rad"


def test_completed_after_the_duration_and_within_the_force_tolerance() -> None:
    c = CompletedCondition(0.5)
    ctx = _ctx(duration=2.0, tau=1.999, force_error=0.0)
    ctx.in_contact = True
    assert not c.holds(ctx, None)
    ctx.tau = 2.0
    assert c.holds(ctx, None)
    ctx.force_error = -0.6
    assert not c.holds(ctx, None)
    assert CompletedCondition(None).holds(ctx, None)
    # out of contact eq. 9 takes f_d away and the error is 0: that is no profile achieved
    ctx.force_error, ctx.in_contact = 0.0, False
    assert not c.holds(ctx, None)
    assert CompletedCondition(None).holds(ctx, None)
    assert c.describe() == "completed, force within 0.5 N"
    assert CompletedCondition(None).describe() == "completed"


def test_force_above_along_a_task_axis_is_measured_in_the_world() -> None:
    c = ForceAboveCondition(2.0, frozen_array([0.0, 0.0, -1.0]))
    # the task frame turned by π about x: its -z is the world's +z
    rot = quat_to_matrix(np.array([0.0, 1.0, 0.0, 0.0]))
    ctx = _ctx(task_rotation=rot, wrench=np.array([0.0, 0.0, 2.5, 0.0, 0.0, 0.0]), force=2.5)
    state = c.new_state()
    c.reset(state, ctx)
    assert c.holds(ctx, state)
    ctx.wrench = np.array([0.0, 0.0, -2.5, 0.0, 0.0, 0.0])
    assert not c.holds(ctx, state)
    assert c.axis is not None
    expected = float((rot @ c.axis) @ ctx.wrench[:3])
    assert state.a0 * ctx.wrench[0] + state.a1 * ctx.wrench[1] + state.a2 * ctx.wrench[2] == (
        expected
    )
    magnitude = ForceAboveCondition(2.0, None)
    assert magnitude.holds(ctx, magnitude.new_state())
    assert c.describe() == "force above 2 N along [0, 0, -1]"


def test_contact_lost_debounces_and_forgets_at_activation() -> None:
    c = ContactLostCondition(1.0, 0.02)
    state = c.new_state()
    ctx = _ctx(t=0.0, force=0.0)
    c.reset(state, ctx)
    assert not c.holds(ctx, state)  # no contact made yet in this activation: nothing to lose
    ctx.t, ctx.force = 0.1, 3.0
    assert not c.holds(ctx, state)
    ctx.t, ctx.force = 0.2, 0.5
    assert not c.holds(ctx, state)  # below since 0.2 s
    ctx.t = 0.219
    assert not c.holds(ctx, state)
    ctx.t = 0.2201
    assert c.holds(ctx, state)
    c.reset(state, ctx)  # a new activation: the contact made before is not this one's
    ctx.t = 0.5
    assert not c.holds(ctx, state)
    assert c.describe() == "contact lost (below 1 N for 20 ms)"


@pytest.mark.parametrize(("tau", "fires"), [(2.999, False), (3.0, True)])
def test_timeout(tau: float, fires: bool) -> None:
    assert TimeoutCondition(3.0).holds(_ctx(tau=tau), None) is fires
    assert TimeoutCondition(3.0).describe() == "timeout after 3 s"


def test_success_reads_the_sensed_criterion() -> None:
    c = SuccessCondition()
    assert c.holds(_ctx(success=True), None)
    assert not c.holds(_ctx(success=False), None)
    assert c.describe() == "success criterion holds"
