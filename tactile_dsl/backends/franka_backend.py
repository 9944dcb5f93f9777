"""A real Panda through ``pylibfranka`` (the official Python bindings of libfranka, optional extra
``tskill[franka]``), or through its simulated stand-in (:mod:`.franka_standin`) with the very
same calls.

The loop is libfranka's torque control as a read/write loop: ``Robot(ip)``,
``set_collision_behavior`` and ``set_load`` from the skill, ``start_torque_control()``, then per
1 kHz cycle ``readOnce()`` → (``RobotState``, ``Duration``) and ``writeOnce(Torques(tau))``; the
last command carries ``motion_finished``. The robot compensates gravity itself
(``compensates_gravity``). State mapping: ``q``, ``dq``, ``tau_J``; ``O_T_EE`` (column-major
4×4, the end effector set to the tool tip) for the tip's pose; ``O_F_ext_hat_K``, the estimated
external wrench at the stiffness frame (set to the tip), base frame, for the wrench the tool
exerts.

The sign of ``O_F_ext_hat_K``: libfranka's documentation says only "acting on the stiffness
frame". Robot users report it as the wrench the robot exerts on its surroundings, the opposite of
the force applied to it: pulling the tool along the K frame's z reads negative (libfranka issue
#26); an admittance controller, which needs the force on the robot, had to negate it on the real
robot but not in franka_gazebo (franka_ros issue #254). That is the wrench the tool exerts, our
convention, so it is taken as it is (``wrench_sign=+1``). It was not verified on a robot from
here: the README's dry-run check does that, and ``wrench_sign=-1`` (``tskill run
--franka-wrench on-robot``) takes a robot that reports the force applied to it.

Dynamics: pinocchio's model of the arm and the skill's tool by default; with
``dynamics="libfranka"`` the robot's own (``Robot.load_model()``: ``mass``, ``coriolis`` and
``zero_jacobian`` of the end effector, evaluated at the last ``RobotState``), the tip's pose from
``O_T_EE`` (:class:`FrankaModelDynamics`).

Every libfranka error becomes a :class:`~tactile_dsl.backends.base.BackendError` that names it
(``cartesian_reflex``, ``communication_constraints_violation``, …) and the robot is stopped.
"""

from __future__ import annotations

from collections.abc import Callable
from types import ModuleType
from typing import Any, Literal, NoReturn

import numpy as np

from ..compiled import FloatArray, ToolModel
from ..geometry import quat_to_matrix
from ..robot.dynamics import Dynamics
from .base import Backend, BackendError, BackendState

__all__ = [
    "CollisionThresholds",
    "DynamicsSource",
    "FrankaBackend",
    "FrankaModelDynamics",
    "collision_thresholds",
]

DynamicsSource = Literal["pinocchio", "libfranka"]


def _tip_transform(tool: ToolModel) -> FloatArray:
    """F_T_tip: the tool tip in the flange frame, 4×4."""
    m = np.eye(4)
    m[:3, :3] = quat_to_matrix(np.asarray(tool.tip_orientation, float))
    m[:3, 3] = np.asarray(tool.tip_position, float)
    return m


DEFAULT_TORQUE_THRESHOLDS = (20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0)  # franka_control's [Nm]
DEFAULT_FORCE_THRESHOLDS = (20.0, 20.0, 20.0, 25.0, 25.0, 25.0)  # [N, Nm]

CollisionThresholds = tuple[list[float], list[float], list[float], list[float]]
START_JOINT_TOLERANCE_RAD = 0.05  # the robot's start against the preflight's, per joint
# (the preflight keeps every joint this much further inside its limits, as the posture the
# controller holds starts from the robot's own start)
START_TIP_TOLERANCE_M = 0.02  # ... and its tool tip [m]
START_TIP_TOLERANCE_RAD = 0.1  # ... [rad]
MODEL_MASS_TOLERANCE = 0.25  # libfranka's mass matrix against pinocchio's (per entry, relative)
MODEL_JACOBIAN_TOLERANCE = 0.005  # ... and Jacobian (largest entry difference) [m, 1]


def collision_thresholds(max_contact_force: float, reflex_force: float) -> CollisionThresholds:
    """``set_collision_behavior``'s lower and upper torque and force thresholds for a skill:
    the defaults, with the Cartesian force thresholds raised to the skill's reflex force when
    deliberate contact needs more (the skill's own force limit sits below them)."""
    if not max_contact_force < reflex_force:
        raise BackendError(
            f"the skill's contact-force limit ({max_contact_force:g} N) must sit below the "
            f"reflex threshold it sets ({reflex_force:g} N)"
        )
    force = [max(reflex_force, f) for f in DEFAULT_FORCE_THRESHOLDS[:3]]
    moment = list(DEFAULT_FORCE_THRESHOLDS[3:])
    torque = list(DEFAULT_TORQUE_THRESHOLDS)
    return torque, torque, force + moment, force + moment


def _franka_error(exc: BaseException) -> str:
    """libfranka's message, which names the error (e.g. ["cartesian_reflex"])."""
    text = str(exc).strip() or type(exc).__name__
    return f"{type(exc).__name__}: {text}"


class FrankaBackend(Backend):
    name = "franka"
    compensates_gravity = True

    def __init__(
        self,
        address: str,
        tool: ToolModel,
        *,
        thresholds: CollisionThresholds | None = None,
        franka: ModuleType | None = None,
        task_position: FloatArray | None = None,
        task_quaternion: FloatArray | None = None,
        metrics: dict[str, Callable[[], float]] | None = None,
        dynamics: DynamicsSource = "pinocchio",
        wrench_sign: float = 1.0,
        start_q: FloatArray | None = None,
    ) -> None:
        """``franka``: the module with libfranka's classes (default: ``pylibfranka``; the tests
        pass :mod:`~tactile_dsl.backends.franka_standin`). ``metrics``: the task state where
        something measures it (the stand-in's simulation does; a robot alone does not).
        ``dynamics``: the controller's model, pinocchio's or the robot's own. ``wrench_sign``:
        +1 when ``O_F_ext_hat_K`` is the wrench the robot exerts (see above), −1 when it is the
        wrench applied to the robot. ``start_q``: the joint angles the preflight started the arm
        at [rad]; the robot must start near them (:data:`START_JOINT_TOLERANCE_RAD`, and its tip
        within :data:`START_TIP_TOLERANCE_M` and :data:`START_TIP_TOLERANCE_RAD`), or nothing
        moves."""
        super().__init__(task_position, task_quaternion)
        if dynamics not in ("pinocchio", "libfranka"):
            raise BackendError(f"dynamics must be 'pinocchio' or 'libfranka', not {dynamics!r}")
        self.dynamics_source: DynamicsSource = dynamics
        if wrench_sign not in (1.0, -1.0):
            raise BackendError(f"wrench_sign must be +1 or -1, not {wrench_sign!r}")
        self.wrench_sign = float(wrench_sign)
        self.start_q = None if start_q is None else np.asarray(start_q, float).copy()
        self.model_agreement: dict[str, float] = {}
        self._model: Any = None
        self._dynamics: FrankaModelDynamics | None = None
        self.robot_state: Any = None  # the last RobotState read
        self._metrics = metrics or {}
        if franka is None:
            try:
                import pylibfranka as franka_module
            except ImportError:
                raise BackendError(
                    "the franka backend needs pylibfranka: pip install 'tskill[franka]'"
                ) from None
            franka = franka_module
        self.franka = franka
        self.address = address
        self.tool = tool
        self.thresholds = thresholds or collision_thresholds(15.0, DEFAULT_FORCE_THRESHOLDS[0])
        self._robot: Any = None
        self._control: Any = None
        self._t = 0.0
        self._last = np.zeros(7)  # the last command sent [Nm]
        self._command: Any = None  # one Torques, refilled every cycle
        self._pose = np.zeros(16)  # O_T_EE as read; views of its translation and rotation:
        self._pose_t = self._pose[12:15]
        self._pose_r = self._pose.reshape(4, 4, order="F")[:3, :3]

    @property
    def robot(self) -> Any:
        """The connected ``franka.Robot`` (None before ``connect`` and after ``stop``)."""
        return self._robot

    def metric_functions(self) -> dict[str, Callable[[], float]]:
        return dict(self._metrics)

    def describe(self) -> dict[str, Any]:
        return {
            "backend": self.name,
            "robot": self.address,
            "dynamics": self.dynamics_source,
            "franka_wrench": "exerted" if self.wrench_sign > 0 else "on-robot",
            **({"model_agreement": self.model_agreement} if self.model_agreement else {}),
        }

    def dynamics(self) -> Dynamics | None:
        return self._dynamics

    def _connect(self, out: BackendState) -> None:
        f = self.franka
        try:
            self._robot = f.Robot(self.address)
        except Exception as exc:  # libfranka's NetworkException and the like
            raise BackendError(
                f"franka: cannot connect to the robot at {self.address}: {_franka_error(exc)}. "
                "Check the network (a direct link, the robot's IP), that FCI is enabled in Desk "
                "and the brakes are open."
            ) from None
        try:
            lo_t, hi_t, lo_f, hi_f = self.thresholds
            self._robot.set_collision_behavior(lo_t, hi_t, lo_f, hi_f)
            t = self.tool
            inertia = np.diag(np.asarray(t.inertia, float)).reshape(-1).tolist()
            self._robot.set_load(float(t.mass), [float(v) for v in t.center_of_mass], inertia)
            # the end effector at the tool tip: NE_T_EE = (F_T_NE)⁻¹ F_T_tip, the stiffness frame
            # K at the end effector (O_F_ext_hat_K about the tip)
            s0 = self._robot.read_once()
            f_t_ne = np.asarray(s0.F_T_NE, float).reshape(4, 4, order="F")
            ne_t_ee = np.linalg.solve(f_t_ne, _tip_transform(t))
            self._robot.set_EE(ne_t_ee.reshape(-1, order="F").tolist())
            self._robot.set_K(np.eye(4).reshape(-1).tolist())
            state = self._robot.read_once()
            if self.dynamics_source == "libfranka":
                self._model = self._robot.load_model()
        except Exception as exc:
            self._abort(exc, "being configured")
        self._map(state, out)
        robot = self._check_end_effector(out)
        self._check_start(out, robot)
        if self._model is not None:
            self._dynamics = FrankaModelDynamics(self, self._model)
            self._dynamics.update(out.q, out.dq)
            self._check_model(out, robot)

    def _refuse(self, message: str) -> NoReturn:
        """Refuse the session before any motion: the robot stopped, the connection dropped."""
        self._running = False
        self._stopped = True
        try:
            if self._robot is not None:
                self._robot.stop()
        except Exception:  # the refusal is what to report
            pass
        finally:
            self._robot = None
        raise BackendError(message)

    def _check_start(self, out: BackendState, robot: Any) -> None:
        """The arm must start where the preflight started it: its motion (a goal-mode P1's speed
        scales with the distance to go) and its joints' margins were checked from there."""
        if self.start_q is None:
            return
        import pinocchio as pin

        worst = int(np.argmax(np.abs(out.q - self.start_q)))
        dq = float(abs(out.q[worst] - self.start_q[worst]))
        pin.forwardKinematics(robot.model, robot.data, self.start_q)
        pin.updateFramePlacement(robot.model, robot.data, robot.tip_frame)
        tip = robot.data.oMf[robot.tip_frame]
        dx = float(np.linalg.norm(out.ee_position - tip.translation))
        dr = float(np.linalg.norm(pin.log3(out.ee_rotation @ tip.rotation.T)))
        if (
            dq > START_JOINT_TOLERANCE_RAD
            or dx > START_TIP_TOLERANCE_M
            or dr > START_TIP_TOLERANCE_RAD
        ):
            target = ", ".join(f"{v:.4f}" for v in self.start_q)
            self._refuse(
                f"franka: the arm is not where the preflight started it (joint {worst + 1} is "
                f"{dq:.3f} rad off; the tool tip {dx * 1e3:.0f} mm and {dr:.3f} rad): move it to "
                f"q = [{target}] rad (within {START_JOINT_TOLERANCE_RAD:g} rad a joint, the tip "
                f"within {START_TIP_TOLERANCE_M * 1e3:g} mm), e.g. in Desk; nothing was moved"
            )

    def _check_model(self, out: BackendState, robot: Any) -> None:
        """The robot's own model must agree with pinocchio's, which the preflight simulated:
        mass matrix within :data:`MODEL_MASS_TOLERANCE` (each entry against √(M_ii M_jj)),
        Jacobian within
        :data:`MODEL_JACOBIAN_TOLERANCE`, at the state it starts from."""
        from ..robot.dynamics import PinocchioDynamics

        assert self._dynamics is not None
        ours = PinocchioDynamics(robot, includes_gravity=False)
        ours.update(out.q, out.dq)
        theirs = self._dynamics
        # each entry against √(M_ii M_jj): the wrist's small entries, where the tool's load
        # shows, count as much as the shoulder's large ones
        scale = np.sqrt(np.outer(np.diag(ours.M), np.diag(ours.M)))
        mass = float(np.abs(theirs.M - ours.M).__truediv__(scale).max())
        jac = float(np.abs(theirs.J - ours.J).max())
        self.model_agreement = {"mass_rel": round(mass, 4), "jacobian_max": round(jac, 6)}
        if mass > MODEL_MASS_TOLERANCE or jac > MODEL_JACOBIAN_TOLERANCE:
            self._refuse(
                f"franka: the robot's dynamics model differs from the one the preflight ran "
                f"(mass matrix by {mass:.0%} of √(M_ii M_jj), Jacobian by {jac:.4f}; within "
                f"{MODEL_MASS_TOLERANCE:.0%} and {MODEL_JACOBIAN_TOLERANCE:g} counts): the "
                "preflight does not cover it. Check the tool's mass and inertia (set_load) and "
                "the end effector in Desk, or run with --dynamics pinocchio; nothing was moved"
            )

    def _check_end_effector(self, out: BackendState) -> Any:
        """The robot's O_T_EE must be the tool tip of our model, or every command is wrong."""
        import pinocchio as pin

        from ..robot.panda import build_pinocchio

        robot = build_pinocchio(self.tool)
        pin.forwardKinematics(robot.model, robot.data, out.q)
        pin.updateFramePlacement(robot.model, robot.data, robot.tip_frame)
        tip = robot.data.oMf[robot.tip_frame]
        dx = float(np.linalg.norm(out.ee_position - tip.translation))
        dr = float(np.linalg.norm(pin.log3(out.ee_rotation @ tip.rotation.T)))
        if dx > 1e-3 or dr > 0.01:
            self._refuse(
                f"franka: the robot's end effector is {dx * 1e3:.1f} mm and {dr:.3f} rad from the "
                f"tool tip of the skill ({self.tool.name}): check the end-effector settings in "
                "Desk and the skill's tool; nothing was moved"
            )
        return robot

    def _start(self) -> None:
        try:
            self._control = self._robot.start_torque_control()
        except Exception as exc:
            self._abort(exc, "starting torque control")

    def _abort(self, exc: BaseException, doing: str) -> None:
        self._running = False
        self._stopped = True
        try:
            if self._robot is not None:
                self._robot.stop()
        except Exception:  # the robot is stopping anyway; the first error is the one to report
            pass
        raise BackendError(f"franka: the robot stopped while {doing}: {_franka_error(exc)}")

    def _read(self, out: BackendState) -> None:
        try:
            state, period = self._control.readOnce()
        except Exception as exc:
            self._abort(exc, "reading its state")
        self._t += period.to_sec()
        self._map(state, out)

    def _map(self, state: Any, out: BackendState) -> None:
        self.robot_state = state
        out.t = self._t
        out.q[:] = state.q
        out.dq[:] = state.dq
        out.tau_measured[:] = state.tau_J
        self._pose[:] = state.O_T_EE  # column-major 4×4, into a kept buffer
        out.ee_position[:] = self._pose_t
        out.ee_rotation[:] = self._pose_r
        out.wrench[:] = state.O_F_ext_hat_K  # the wrench the robot exerts (see above) ...
        if self.wrench_sign < 0.0:  # ... or, on a robot that reports the one applied to it
            out.wrench *= -1.0

    def _write(self, tau: FloatArray) -> None:
        self._last[:] = tau
        cmd = self._command
        if cmd is None:
            cmd = self._command = self.franka.Torques(tau.tolist())
        else:
            cmd.tau_J = tau.tolist()
        try:
            self._control.writeOnce(cmd)
        except Exception as exc:
            self._abort(exc, "taking a torque command")

    def _stop(self) -> None:
        """The last command, repeated with ``motion_finished``, ends the motion (no torque step);
        then the robot is stopped."""
        try:
            if self._control is not None:
                last = self.franka.Torques(self._last.tolist())
                last.motion_finished = True
                self._control.writeOnce(last)
        except Exception:  # a motion already aborted cannot be finished: stop it regardless
            pass
        finally:
            self._control = None
            if self._robot is not None:
                self._robot.stop()


class FrankaModelDynamics(Dynamics):
    """libfranka's model of the robot, evaluated at the state the backend read last: M from
    ``mass`` and J from ``zero_jacobian`` (column-major, read into transposed buffers, so that
    M and J are views and nothing is allocated), the bias C q̇ from ``coriolis`` (the robot
    compensates gravity itself), the tip's pose from ``O_T_EE`` (the end effector is the tool
    tip)."""

    name = "libfranka"

    def __init__(self, backend: FrankaBackend, model: Any) -> None:
        super().__init__(includes_gravity=False)
        self.backend = backend
        self.model = model
        self._mass_t = np.zeros((7, 7))  # column-major 7×7 read row by row: Mᵀ (= M)
        self._jac_t = np.zeros((7, 6))  # column-major 6×7 read row by row: Jᵀ
        self._mass_flat = self._mass_t.reshape(-1)
        self._jac_flat = self._jac_t.reshape(-1)
        self.M = self._mass_t.T
        self.J = self._jac_t.T
        self.x = backend._pose_t
        self.R = backend._pose_r

    def update(self, q: FloatArray, dq: FloatArray) -> None:
        """At the backend's last state (``q`` and ``dq`` are that state's)."""
        state, model = self.backend.robot_state, self.model
        try:
            self._mass_flat[:] = model.mass(state)
            self._jac_flat[:] = model.zero_jacobian(state)
            self.bias[:] = model.coriolis(state)
        except Exception as exc:
            self.backend._abort(exc, "evaluating its dynamics model")
