"""A stand-in for ``pylibfranka`` backed by the MuJoCo simulation: the same names and call
signatures as the official bindings' ``Robot``, ``ActiveControlBase``, ``Model``, ``Torques``,
``Duration`` and ``RealtimeConfig``, and state objects carrying ``RobotState``'s field names
(the real ``RobotState`` has no Python constructor), so that the Franka backend's own code path,
the torque-control read/write loop, runs without a robot. A test checks these names and
signatures against the installed ``pylibfranka``.

What it models of the robot: ``O_F_ext_hat_K`` is the wrench the robot exerts on its
surroundings, as robot users report it (see :mod:`.franka_backend`); its end effector is Desk's
(a Franka Hand) until ``set_EE`` moves it; it compensates gravity itself (the command is added
to the gravity torque of the arm and its declared load, from pinocchio); it stops the motion with a
``ControlException`` naming libfranka's error when the command's torque rate exceeds
1000 Nm/s (``controller_torque_discontinuity``) or the estimated external force exceeds the
upper Cartesian collision threshold (``cartesian_reflex``); a connection to an address with no
simulated robot is refused like a real one (``NetworkException``).

Register a simulated robot for an address with :func:`serve`.
"""

from __future__ import annotations

import enum
import time
from collections.abc import Sequence
from typing import Annotated, Any

import mujoco
import numpy as np
import pinocchio as pin

from ..compiled import FloatArray
from ..geometry import quat_to_matrix
from ..panda_limits import MAX_TORQUE_RATE_NM_S
from ..robot.panda import PinocchioPanda
from ..sim.scenes import Scene

__all__ = [
    "ActiveControlBase",
    "CommandException",
    "ControlException",
    "Duration",
    "FrankaException",
    "Model",
    "NetworkException",
    "RealtimeConfig",
    "Robot",
    "RobotState",
    "Torques",
    "serve",
]

# pybind11's types of the bindings, sizes included (the signature test compares them)
In3 = Annotated[Sequence[float], "FixedSize(3)"]
In6 = Annotated[Sequence[float], "FixedSize(6)"]
In7 = Annotated[Sequence[float], "FixedSize(7)"]
In9 = Annotated[Sequence[float], "FixedSize(9)"]
In16 = Annotated[Sequence[float], "FixedSize(16)"]
Out7 = Annotated[list[float], "FixedSize(7)"]
Out42 = Annotated[list[float], "FixedSize(42)"]
Out49 = Annotated[list[float], "FixedSize(49)"]

_SERVED: dict[str, tuple[Scene, PinocchioPanda]] = {}
DEFAULT_UPPER_FORCE = (20.0, 20.0, 20.0, 25.0, 25.0, 25.0)  # franka_control's defaults [N, Nm]


def serve(address: str, scene: Scene, robot: PinocchioPanda) -> None:
    """Make a simulated robot answer at ``address`` (``robot``: its dynamics and tool, for the
    gravity the real robot compensates by itself and for its flange's pose)."""
    _SERVED[address] = (scene, robot)


class FrankaException(RuntimeError):  # noqa: N818 (libfranka's names)
    pass


class NetworkException(FrankaException):
    pass


class ControlException(FrankaException):
    pass


class CommandException(FrankaException):
    pass


class RealtimeConfig(enum.Enum):
    kEnforce = 0  # noqa: N815 (libfranka's names)
    kIgnore = 1  # noqa: N815


class Duration:
    def __init__(self, seconds: float) -> None:
        self._s = seconds

    def to_sec(self) -> float:
        return self._s


class Torques:
    def __init__(self, arg0: In7) -> None:
        self.tau_J = [float(v) for v in arg0]
        self.motion_finished = False


def _hand() -> list[float]:
    """F_T_NE of a Franka Hand, Desk's default end effector: 0.1034 m along the flange's z,
    turned −45° about it (column-major 4×4)."""
    c, s = np.cos(-np.pi / 4), np.sin(-np.pi / 4)
    m = np.eye(4)
    m[:2, :2] = [[c, -s], [s, c]]
    m[2, 3] = 0.1034
    return [float(v) for v in m.reshape(-1, order="F")]


class RobotState:
    """The fields of libfranka's RobotState that a torque controller reads."""

    def __init__(self) -> None:
        self.F_T_NE = _hand()  # flange -> nominal end effector (Desk's setting)
        self.NE_T_EE = [float(v) for v in np.eye(4).reshape(-1)]  # set_EE
        self.EE_T_K = [float(v) for v in np.eye(4).reshape(-1)]  # set_K
        self.q = [0.0] * 7
        self.dq = [0.0] * 7
        self.tau_J = [0.0] * 7
        self.O_T_EE = [0.0] * 16  # column-major 4x4
        self.O_F_ext_hat_K = [0.0] * 6  # as robots report it: the wrench the robot exerts
        self.K_F_ext_hat_K = [0.0] * 6
        self.robot_mode = "kMove"
        self.current_errors: list[str] = []
        self.time = Duration(0.0)


class ActiveControlBase:
    def __init__(self, robot: Robot) -> None:
        self._robot = robot
        self._last = np.zeros(7)
        self._finished = False

    def readOnce(self) -> tuple[RobotState, Duration]:  # noqa: N802 (libfranka's name)
        r = self._robot
        start = time.perf_counter_ns()
        r._fill_state()
        r.simulated_ns += time.perf_counter_ns() - start
        return r._state, Duration(r._dt)

    def writeOnce(self, arg0: Torques) -> None:  # noqa: N802
        r = self._robot
        start = time.perf_counter_ns()
        try:
            if self._finished:
                raise CommandException("libfranka: the motion has finished")
            tau = np.asarray(arg0.tau_J, float)
            if np.abs(tau - self._last).max() > MAX_TORQUE_RATE_NM_S * r._dt * 1.0001:
                r._abort("controller_torque_discontinuity")
            self._last[:] = tau
            r._step(tau)
            if arg0.motion_finished:
                self._finished = True
        finally:
            r.simulated_ns += time.perf_counter_ns() - start


class Model:
    """The robot's dynamics at a state, from pinocchio's model of the arm and its tool. As
    libfranka's, ``zero_jacobian`` is that of the end effector the robot is configured with
    (flange ∗ F_T_NE ∗ NE_T_EE): a wrong ``set_EE`` gives a wrong Jacobian here too."""

    def __init__(self, robot: Robot) -> None:
        self._robot = robot

    def _q(self, state: RobotState) -> FloatArray:
        return np.asarray(state.q, float)

    def coriolis(self, arg0: RobotState) -> Out7:
        p = self._robot._pin
        q, dq = self._q(arg0), np.asarray(arg0.dq, float)
        c = pin.nonLinearEffects(p.model, p.data, q, dq) - pin.computeGeneralizedGravity(
            p.model, p.data, q
        )
        return [float(v) for v in c]

    def gravity(self, arg0: RobotState) -> Out7:
        p = self._robot._pin
        return [float(v) for v in pin.computeGeneralizedGravity(p.model, p.data, self._q(arg0))]

    def mass(self, arg0: RobotState) -> Out49:
        p = self._robot._pin
        m = pin.crba(p.model, p.data, self._q(arg0))
        return [float(v) for v in np.asarray(m).reshape(-1, order="F")]

    def zero_jacobian(self, *args: Any) -> Out42:
        """(state) or (frame, state); the end effector's, base-frame axes, column-major."""
        state = args[-1]
        p = self._robot._pin
        q = self._q(state)
        pin.computeJointJacobians(p.model, p.data, q)
        pin.updateFramePlacement(p.model, p.data, p.flange_frame)
        jac = pin.getFrameJacobian(p.model, p.data, p.flange_frame, pin.LOCAL_WORLD_ALIGNED)
        flange = p.data.oMf[p.flange_frame]
        f_t_ee = np.asarray(state.F_T_NE, float).reshape(4, 4, order="F") @ np.asarray(
            state.NE_T_EE, float
        ).reshape(4, 4, order="F")
        r = flange.rotation @ f_t_ee[:3, 3]  # flange -> end effector, base axes
        jac[:3] += np.cross(jac[3:].T, r).T  # v_ee = v_flange + ω × r
        return [float(v) for v in np.asarray(jac).reshape(-1, order="F")]


class Robot:
    def __init__(
        self, robot_ip_address: str, realtime_config: RealtimeConfig = RealtimeConfig.kEnforce
    ) -> None:
        if robot_ip_address not in _SERVED:
            raise NetworkException(
                f"libfranka: Connection to FCI refused ({robot_ip_address}: no simulated robot "
                "is served there)"
            )
        self._scene, self._pin = _SERVED[robot_ip_address]
        tool = self._pin.tool
        self._f_t_tip = np.eye(4)
        self._f_t_tip[:3, :3] = quat_to_matrix(np.asarray(tool.tip_orientation, float))
        self._f_t_tip[:3, 3] = np.asarray(tool.tip_position, float)
        self._dt = float(self._scene.model.opt.timestep)
        self._state = RobotState()
        self._upper_force = np.array(DEFAULT_UPPER_FORCE)
        self._load: tuple[float, list[float], list[float]] | None = None
        self._control: ActiveControlBase | None = None
        self._wrench = np.zeros(6)
        self._rot9 = np.zeros(9)
        self._t = 0.0
        # the time this stand-in has spent being the robot (its physics and state, in readOnce
        # and writeOnce) [ns], so that a benchmark can leave it out of the cycle it times
        self.simulated_ns = 0

    # -- the robot's own state and physics
    def _fill_state(self) -> None:
        sc, s = self._scene, self._state
        d = sc.data
        s.q = d.qpos[:7].tolist()
        s.dq = d.qvel[:7].tolist()
        s.tau_J = d.qfrc_actuator[:7].tolist()
        # the end effector the robot is configured with: flange ∗ F_T_NE ∗ NE_T_EE, the flange
        # from the simulated tool tip
        tip = np.eye(4)
        tip[:3, :3], tip[:3, 3] = d.site_xmat[sc.tip_site].reshape(3, 3), d.site_xpos[sc.tip_site]
        flange = tip @ np.linalg.inv(self._f_t_tip)
        f_t_ne = np.asarray(s.F_T_NE, float).reshape(4, 4, order="F")
        ne_t_ee = np.asarray(s.NE_T_EE, float).reshape(4, 4, order="F")
        s.O_T_EE = (flange @ f_t_ne @ ne_t_ee).reshape(-1, order="F").tolist()
        sc.sensor.read(d, self._wrench)  # the wrench the tool exerts on the world, at the tip
        s.O_F_ext_hat_K = self._wrench.tolist()  # (see franka_backend on the sign)
        s.time = Duration(self._t)

    def _abort(self, error: str) -> None:
        self._control = None
        raise ControlException(f'libfranka: Motion aborted by reflex! ["{error}"]')

    def _step(self, tau: FloatArray) -> None:
        sc = self._scene
        d = sc.data
        p = self._pin
        gravity = pin.computeGeneralizedGravity(p.model, p.data, d.qpos[:7].copy())
        sc.before_step(self._t)
        d.ctrl[:] = tau + gravity
        mujoco.mj_step(sc.model, d)
        mujoco.mj_kinematics(sc.model, d)  # O_T_EE of the new q (mj_step leaves the old poses)
        self._t += self._dt
        sc.sensor.read(d, self._wrench)
        if np.any(np.abs(self._wrench) > self._upper_force):
            self._abort("cartesian_reflex")

    # -- pylibfranka's Robot
    def start_torque_control(self) -> ActiveControlBase:
        if self._control is not None:
            raise ControlException("libfranka: a motion is already running")
        self._control = ActiveControlBase(self)
        return self._control

    def read_once(self) -> RobotState:
        self._fill_state()
        return self._state

    def set_collision_behavior(
        self,
        lower_torque_thresholds: In7,
        upper_torque_thresholds: In7,
        lower_force_thresholds: In6,
        upper_force_thresholds: In6,
    ) -> None:
        self._upper_force = np.asarray(upper_force_thresholds, float)

    def set_load(self, arg0: float, arg1: In3, arg2: In9) -> None:
        self._load = (float(arg0), list(arg1), list(arg2))

    def set_EE(self, arg0: In16) -> None:  # noqa: N802 (libfranka's name)
        self._state.NE_T_EE = [float(v) for v in arg0]

    def set_K(self, arg0: In16) -> None:  # noqa: N802
        self._state.EE_T_K = [float(v) for v in arg0]

    def load_model(self) -> Model:
        return Model(self)

    def stop(self) -> None:
        self._control = None

    def automatic_error_recovery(self) -> None:
        self._control = None
