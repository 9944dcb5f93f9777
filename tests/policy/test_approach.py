"""A P1's guarded approach: its DMP slowed in time near the goal, the path unchanged."""

from __future__ import annotations

import numpy as np

from tactile_dsl.control.impedance import ControllerInput
from tactile_dsl.language.compiler import compile_skill
from tactile_dsl.policy.primitive import PrimitivePolicy

SKILL = """
skill: approach
version: 1.0.0
tool: {{name: t, tip: [0, 0, 0.1], mass: 0.2}}
task_frame: part
primitives:
  - id: touch
    kind: establish_contact
    motion: {{goal: {{position: [0, 0, -0.004]}}, duration: 1.0}}
    {approach}
    transitions: [{{when: force_above, threshold: 2.0}}]
  - id: press
    kind: apply_force
    motion: {{offset: {{translation: [0, 0, 0]}}, duration: 1.0}}
    force: {{wrench: [0, 0, -5, 0, 0, 0]}}
  - id: lift
    kind: break_contact
    motion: {{offset: {{translation: [0, 0, 0.05]}}, duration: 1.0}}
limits: {{max_contact_force: 15.0, max_tool_speed: 0.2}}
success: {{kind: displacement, axis: [0, 0, 1], at_least: 0.0015, in_contact: true}}
"""
X0 = np.array([0.0, 0.0, 0.1])  # 10.4 cm above the goal, covered in 1 s [m]
Q0 = np.array([0.0, 1.0, 0.0, 0.0])


def _roll(
    approach: str, seconds: float = 6.0, acc: list[np.ndarray] | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x_d (T, 3), ẋ_d (T, 3) and the DMP's time s (T,) [s], one sample per 1 ms (ẍ_d into
    ``acc``, when given)."""
    p = compile_skill(SKILL.format(approach=approach)).primitives[0]
    pol = PrimitivePolicy(p)
    pol.activate(X0, Q0, np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
    inp = ControllerInput()
    xs, vs, ss = [], [], []
    for k in range(int(seconds * 1000)):
        pol.command(k / 1000, np.eye(3), False, inp)
        xs.append(inp.x_d.copy())
        vs.append(inp.v_d[:3].copy())
        if acc is not None:
            acc.append(inp.a_d[:3].copy())
        ss.append(pol.guard.s if pol.guard is not None else k / 1000)
    return np.array(xs), np.array(vs), np.array(ss)


def test_the_default_guard_holds_5_mm_s_over_the_last_10_mm() -> None:
    x, v, _ = _roll("")
    left = np.linalg.norm(x - [0.0, 0.0, -0.004], axis=1)
    speed = np.linalg.norm(v, axis=1)
    guarded = left <= 0.01
    assert speed[guarded].max() <= 0.005 + 1e-9
    # x_d moves on smoothly between the tables' rows: about 5 µm a step in the guarded zone
    # (ṡ is set from the step before, and the tables' rows are one Euler step apart)
    step = np.linalg.norm(np.diff(x, axis=0), axis=1)
    assert step[guarded[1:]].max() <= 6e-6
    assert np.abs(np.diff(speed)).max() < 2e-3  # [m/s per ms]: it brakes, the speed never steps
    assert left[-1] < 1e-4  # and still arrives


def test_the_guard_changes_the_timing_not_the_path() -> None:
    guarded, _, s = _roll("")
    free, v_free, t_free = _roll("approach: null", seconds=2.5)
    assert np.linalg.norm(v_free, axis=1).max() > 0.15  # the DMP alone: 19 cm/s at its peak
    assert np.all(np.diff(s) > 0) and s[-1] < 6.0  # the DMP's time runs on, slowed
    # the guarded motion is the DMP's at its time s: the same path, run slower
    np.testing.assert_allclose(guarded[:, :2], 0.0, atol=1e-12)
    np.testing.assert_allclose(guarded[:, 2], np.interp(s, t_free, free[:, 2]), rtol=0, atol=1e-9)
    # far from the goal it runs at the DMP's own speed
    np.testing.assert_array_equal(guarded[:100], free[:100])


def test_the_guard_is_in_the_language() -> None:
    x, v, _ = _roll("approach: {speed: 0.002, distance: 0.02}", seconds=15.0)
    left = np.linalg.norm(x - [0.0, 0.0, -0.004], axis=1)
    assert np.linalg.norm(v, axis=1)[left <= 0.02].max() <= 0.002 + 1e-9


def test_the_commanded_acceleration_is_the_derivative_of_the_commanded_velocity() -> None:
    """ẍ_d = ṡ² ẍ(s) + s̈ ẋ(s): while the guard brakes the motion (1 m/s²) the feed-forward
    carries the deceleration, not only the DMP's own acceleration slowed down (without the s̈
    term the error would be the whole 1 m/s²). s̈ is low-passed over 10 ms, so the feed-forward
    lags the braking's onset and end by about that."""
    acc: list[np.ndarray] = []
    _, v, _ = _roll("", acc=acc)
    a = np.array(acc)
    central = (v[2:, 2] - v[:-2, 2]) / 2e-3  # the motion is along z
    err = np.abs(central - a[1:-1, 2])
    braking = np.abs(central) > 0.5  # [m/s²]: where the guard decelerates
    assert braking.sum() > 20
    # [m/s²], against 1 m/s² of braking: within 10 % but where the braking steps on and off
    assert np.median(err[braking]) < 0.05
    assert np.sum(err[braking] > 0.1) <= 40  # ms: the filter's 10 ms at each end, and more
