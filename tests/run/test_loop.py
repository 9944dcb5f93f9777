"""The one run loop against a scripted backend and commander: its guards end a run at the
cycle they should, with the reason a summary reports; the recording holds one row per cycle
run; the backend is stopped whatever ends the run. No physics: the backend holds the arm where
it is and reports the wrench a script gives."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from tactile_dsl.backends.base import Backend, BackendError, BackendState
from tactile_dsl.compiled import FloatArray
from tactile_dsl.control.impedance import ControllerInput, ImpedanceController
from tactile_dsl.language.compiler import load_skill
from tactile_dsl.recording_reader import read_recording
from tactile_dsl.robot.dynamics import PinocchioDynamics
from tactile_dsl.robot.panda import build_pinocchio
from tactile_dsl.run.loop import OVER_LIMIT_STEPS, LoopLimits, Progress, RunLoop

from ..conftest import ROOT

SKILL = load_skill(ROOT / "skills" / "unscrew.yaml")
READY = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8])  # [rad]


class ScriptedBackend(Backend):
    """Holds the arm at ``READY`` (its tip where pinocchio puts it); the wrench of cycle k is
    ``wrench(k)``; ``fail_at`` makes the write of that cycle raise."""

    name = "scripted"

    def __init__(
        self, wrench: Callable[[int], list[float]] | None = None, fail_at: int | None = None
    ) -> None:
        super().__init__()
        self.wrench = wrench or (lambda k: [0.0] * 6)
        self.fail_at = fail_at
        self.sent: list[FloatArray] = []
        self.stopped = 0
        robot = PinocchioDynamics(build_pinocchio(SKILL.tool))
        robot.update(READY, np.zeros(7))
        self.tip, self.rot = robot.x.copy(), robot.R.copy()
        self.task_position = self.tip.copy()  # the task frame at the tip: inside the workspace

    def _connect(self, out: BackendState) -> None:
        self._fill(out)

    def _start(self) -> None:
        pass

    def _fill(self, out: BackendState) -> None:
        out.t = len(self.sent) * 1e-3
        out.q[:] = READY
        out.dq[:] = 0.0
        out.ee_position[:] = self.tip
        out.ee_rotation[:] = self.rot
        out.wrench[:] = self.wrench(len(self.sent))

    def _read(self, out: BackendState) -> None:
        self._fill(out)

    def _write(self, tau: FloatArray) -> None:
        if self.fail_at is not None and len(self.sent) == self.fail_at:
            raise BackendError("the scripted robot stopped: cartesian_reflex")
        self.sent.append(tau.copy())

    def _stop(self) -> None:
        self.stopped += 1


class HoldCommander:
    """Holds the start pose for ``cycles`` cycles, then ends; ``nan_from`` makes x_d NaN."""

    def __init__(self, cycles: int = 10**9, nan_from: int | None = None) -> None:
        self.cycles, self.nan_from = cycles, nan_from
        self.steps = 0
        self.prefetched = 0  # prefetch calls: one per command sent
        self.failed: tuple[float, str] | None = None

    index = 0
    mu = 1
    rho = 1.0
    label = "hold"
    kind = "P1"
    applying = False
    activation = 1

    def start(self, t: float, state: BackendState, quat: FloatArray, inp: ControllerInput) -> None:
        inp.x_d[:] = state.ee_position
        inp.R_d[:] = state.ee_rotation

    def step(
        self,
        t: float,
        state: BackendState,
        quat: FloatArray,
        force: float,
        inp: ControllerInput,
    ) -> bool:
        if self.nan_from is not None and self.steps >= self.nan_from:
            inp.x_d[0] = math.nan
        self.steps += 1
        return self.steps <= self.cycles

    def prefetch(self) -> None:
        self.prefetched += 1

    def fail(self, t: float, reason: str) -> None:
        self.failed = (t, reason)


def _loop(
    backend: ScriptedBackend,
    commander: HoldCommander,
    out: Path | None = None,
    timeout: float = 1.0,
    workspace: tuple[FloatArray, FloatArray] | None = None,
    **kw: object,
) -> RunLoop:
    ctl = ImpedanceController(build_pinocchio(SKILL.tool), SKILL.primitives[0].gains)
    limits = LoopLimits(15.0, "limits.max_contact_force", timeout, "timed out", workspace)
    return RunLoop(backend, ctl, commander, limits, out_dir=out, **kw)  # type: ignore[arg-type]


def test_a_commander_that_ends_is_run_and_recorded_cycle_by_cycle(tmp_path: Path) -> None:
    backend, cmd = ScriptedBackend(), HoldCommander(cycles=25)
    stats = _loop(backend, cmd, tmp_path, header=lambda: {"skill": "hold"}).run()
    assert cmd.failed is None and stats.steps == 25 and len(backend.sent) == 25
    assert cmd.prefetched == 25  # once per command sent, before the next state is read
    assert stats.sim_time_s == pytest.approx(0.025, abs=1e-12)
    assert stats.timing.cycles == 25 and backend.stopped == 1
    rec = read_recording(tmp_path)
    assert len(rec.column("t")) == 25
    assert np.allclose(np.diff(rec.column("t")), 1e-3, atol=1e-12)
    # holding still at the start pose: no torque beyond gravity's, the tip on the task origin
    assert np.abs(rec.column("x")).max() < 1e-12
    assert stats.contact_force.max == 0.0


def test_the_contact_force_held_above_its_limit_ends_the_run_a_spike_does_not() -> None:
    # 20 N from cycle 10 on: the fifth cycle above the limit (cycle 14) ends the run
    backend, cmd = (
        ScriptedBackend(lambda k: [0, 0, 20.0 if k >= 10 else 0.0, 0, 0, 0]),
        HoldCommander(),
    )
    stats = _loop(backend, cmd).run()
    assert cmd.failed is not None
    t, reason = cmd.failed
    assert t == pytest.approx((10 + OVER_LIMIT_STEPS - 1) * 1e-3, abs=1e-12)
    assert (
        reason == "the contact force stayed above limits.max_contact_force (15 N) for 5 ms: 20.0 N"
    )
    assert stats.steps == 10 + OVER_LIMIT_STEPS - 1 and stats.contact_force.max == 20.0
    assert backend.stopped == 1
    # a spike of OVER_LIMIT_STEPS - 1 cycles is reported, not fatal
    spike = ScriptedBackend(lambda k: [0, 0, 30.0 if 10 <= k < 14 else 0.0, 0, 0, 0])
    cmd = HoldCommander(cycles=50)
    stats = _loop(spike, cmd).run()
    assert cmd.failed is None and stats.steps == 50 and stats.contact_force.max == 30.0


def test_the_tip_outside_the_workspace_ends_the_run_at_once() -> None:
    backend, cmd = ScriptedBackend(), HoldCommander()
    box = (np.array([0.01, -1.0, -1.0]), np.array([1.0, 1.0, 1.0]))  # the tip sits at x = 0
    stats = _loop(backend, cmd, workspace=box).run()
    assert cmd.failed is not None and cmd.failed[0] == 0.0
    assert cmd.failed[1] == "the tool tip left limits.workspace at [0.0, 0.0, 0.0] m"
    assert stats.steps == 0 and not backend.sent and backend.stopped == 1


def test_the_timeout_ends_a_run_that_would_go_on() -> None:
    backend, cmd = ScriptedBackend(), HoldCommander()
    stats = _loop(backend, cmd, timeout=0.2).run()
    assert cmd.failed == (pytest.approx(0.2, abs=1e-12), "timed out")
    assert stats.steps == 200 and len(backend.sent) == 200


def test_non_finite_controller_inputs_end_the_run_and_are_never_sent() -> None:
    backend, cmd = ScriptedBackend(), HoldCommander(nan_from=3)
    _loop(backend, cmd).run()
    assert cmd.failed is not None
    assert cmd.failed[1] == "the controller's inputs were not finite for 10 steps in a row"
    assert all(np.isfinite(tau).all() for tau in backend.sent)
    assert cmd.failed[0] == pytest.approx(12e-3, abs=1e-12)  # cycles 3..12: ten held commands


def test_a_backend_error_ends_the_run_with_its_message_and_the_backend_stopped() -> None:
    backend, cmd = ScriptedBackend(fail_at=7), HoldCommander()
    stats = _loop(backend, cmd).run()
    assert cmd.failed == (
        pytest.approx(7e-3, abs=1e-12),
        "the scripted robot stopped: cartesian_reflex",
    )
    assert stats.steps == 7 and backend.stopped == 1


def test_an_interruption_ends_the_run_cleanly_and_keeps_the_recording(tmp_path: Path) -> None:
    def interrupt(p: Progress) -> None:
        if p.t >= 0.1:
            raise KeyboardInterrupt

    backend, cmd = ScriptedBackend(), HoldCommander()
    stats = _loop(backend, cmd, tmp_path, progress=interrupt).run()
    assert cmd.failed is not None and cmd.failed[1].startswith("interrupted (SIGINT)")
    assert backend.stopped == 1 and stats.steps == 101  # progress comes after cycle 100's write
    assert len(read_recording(tmp_path).column("t")) == stats.steps


def test_a_dry_run_sends_zero_torque() -> None:
    backend, cmd = ScriptedBackend(), HoldCommander(cycles=20)
    _loop(backend, cmd, dry_run=True).run()
    assert len(backend.sent) == 20 and all(not tau.any() for tau in backend.sent)
