"""The contract every backend passes (as dm_env's test mixin does for environments): a test
class for a backend derives from :class:`BackendContract` and says how to make one.

Each test is a physical or protocol property: the state's shapes and finiteness, time advancing
by one period per command, arrays reused (nothing allocated per cycle), the tool-tip pose that
pinocchio's forward kinematics gives for the reported joint angles, no wrench in free space and
the tool's push read with the sign of the wrench it exerts,
the arm held still by the hold command, refusal of non-finite or malformed commands, and a clean,
idempotent stop after which nothing is read or sent.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from tactile_dsl.backends.base import Backend, BackendError
from tactile_dsl.compiled import ToolModel
from tactile_dsl.robot.panda import build_pinocchio


class BackendContract:
    """Mixin: subclasses define ``make_backend`` (fresh, not started, the tool away from any
    contact) and ``tool``."""

    tool: ToolModel

    def make_backend(self) -> Backend:
        raise NotImplementedError

    @pytest.fixture
    def backend(self) -> Backend:
        b = self.make_backend()
        yield b
        b.stop()

    def test_start_gives_a_finite_state_of_the_contract_shapes(self, backend: Backend) -> None:
        s = backend.start()
        shapes = {"q": (7,), "dq": (7,), "tau_measured": (7,), "ee_position": (3,)}
        for name, shape in {**shapes, "ee_rotation": (3, 3), "wrench": (6,)}.items():
            arr = getattr(s, name)
            assert arr.shape == shape, name
            assert np.all(np.isfinite(arr)), name
        np.testing.assert_allclose(s.ee_rotation @ s.ee_rotation.T, np.eye(3), atol=1e-9)

    def test_time_advances_one_period_per_command(self, backend: Backend) -> None:
        t0 = backend.start().t
        for k in range(1, 11):
            backend.write(backend.hold_torque())
            assert backend.read().t == pytest.approx(t0 + k * backend.dt, abs=1e-9)

    def test_state_arrays_are_reused_not_reallocated(self, backend: Backend) -> None:
        s = backend.start()
        ids = {n: id(getattr(s, n)) for n in ("q", "dq", "ee_position", "ee_rotation", "wrench")}
        backend.write(backend.hold_torque())
        s2 = backend.read()
        assert s2 is s
        assert {n: id(getattr(s2, n)) for n in ids} == ids

    def test_tool_tip_pose_is_the_forward_kinematics_of_q(self, backend: Backend) -> None:
        s = backend.start()
        robot = build_pinocchio(self.tool)
        pin.forwardKinematics(robot.model, robot.data, s.q)
        pin.updateFramePlacement(robot.model, robot.data, robot.tip_frame)
        tip = robot.data.oMf[robot.tip_frame]
        np.testing.assert_allclose(s.ee_position, tip.translation, atol=1e-6)
        np.testing.assert_allclose(s.ee_rotation, tip.rotation, atol=1e-6)

    def test_no_wrench_in_free_space_and_the_hold_command_holds(self, backend: Backend) -> None:
        s = backend.start()
        q0 = s.q.copy()
        for _ in range(200):
            backend.write(backend.hold_torque())
            s = backend.read()
        assert np.linalg.norm(s.wrench[:3]) < 0.5  # [N]
        assert np.abs(s.q - q0).max() < 2e-3  # [rad] after 0.2 s
        assert np.abs(s.dq).max() < 0.05  # [rad/s]

    def test_pressing_down_reads_as_the_tool_pressing_down(self, backend: Backend) -> None:
        """The wrench's sign, physically: a Cartesian push straight down (Jᵀ f on top of the
        hold command, with damping: 3 N down at under 1 cm/s until contact, so that the
        touch-down stays below the reflex threshold, then 6 N) brings the tool onto what lies
        below it (the scene's workpiece, 4 cm under the tip), and the wrench read back is the
        tool pressing down, about 6 N, with the sign of a desired force f_d = (0, 0, −6)."""
        from tactile_dsl.robot.dynamics import PinocchioDynamics

        dyn = PinocchioDynamics(build_pinocchio(self.tool))
        s = backend.start()
        force = np.zeros(6)
        posture = s.q.copy()
        damping = 400.0 * np.array([1, 1, 1, 0.02, 0.02, 0.02])  # [N s/m, N m s/rad]
        touched = None
        for k in range(6500):
            dyn.update(s.q, s.dq)
            if touched is None and s.wrench[2] < -1.0:
                touched = k
            ramp = 0.0 if touched is None else min(1.0, (k - touched) / 300)
            force[2] = -3.0 * min(1.0, k / 300) - 3.0 * ramp  # within the robot's torque rate
            wrench = force - damping * (dyn.J @ s.dq)
            tau = backend.hold_torque() + dyn.J.T @ wrench + 2.0 * (posture - s.q) - 0.5 * s.dq
            backend.write(tau)
            s = backend.read()
        assert touched is not None
        assert s.wrench[2] == pytest.approx(-6.0, abs=1.0), s.wrench  # [N] pressing down
        assert np.linalg.norm(s.wrench[:2]) < 1.5
        assert np.abs(s.dq).max() < 0.02  # at rest on the workpiece

    def test_malformed_or_nonfinite_commands_are_refused(self, backend: Backend) -> None:
        backend.start()
        bad = backend.hold_torque()
        bad[3] = np.nan
        with pytest.raises(BackendError, match="not finite"):
            backend.write(bad)
        with pytest.raises(BackendError, match="7 values"):
            backend.write(np.zeros(6))
        # nothing was sent: the session goes on, the arm where it was
        q = backend.read().q.copy()
        backend.write(backend.hold_torque())
        s = backend.read()
        assert np.all(np.isfinite(s.q)) and np.abs(s.q - q).max() < 1e-3

    def test_stop_is_clean_and_idempotent(self, backend: Backend) -> None:
        backend.start()
        backend.stop()
        backend.stop()
        with pytest.raises(BackendError, match="not running"):
            backend.read()
        with pytest.raises(BackendError, match="not running"):
            backend.write(np.zeros(7))
        with pytest.raises(BackendError, match="ended"):
            backend.start()
