"""The backend contract: what the 1 kHz loop reads from a robot and writes to it.

A control cycle is ``state = backend.read()`` (on hardware it blocks until the robot's next
state arrives), the controller's step on that state, then ``backend.write(tau)`` (the command
for this cycle; a simulation advances its physics by one step). ``connect()`` connects and
configures and returns the state without control; ``start()`` starts control and returns the
first state, which the first command must follow within one period; ``stop()`` ends the session
cleanly and may be called more than once.

State (:class:`BackendState`), SI units, world (robot base) frame, quaternions (w, x, y, z):
``t`` [s] since start, ``q`` [rad], ``dq`` [rad/s], ``tau_measured`` [Nm] (the joint torques the
robot measures), the tool tip's pose (``ee_position`` [m], ``ee_rotation``), and ``wrench``
[N, Nm]: the wrench the tool exerts on its surroundings, about the tip (the sign of a desired
force f_d; pressing down is −z). The arrays are the backend's own, written in place every
cycle: a caller keeps references, not copies, and the loop allocates nothing.

``compensates_gravity``: True when the robot adds its own gravity compensation to the command
(a Panda does), so the controller must leave it out; :meth:`Backend.hold_torque` is the command
that holds the arm where it is. :meth:`Backend.dynamics` may offer the robot's own model of its
dynamics (after ``connect``) for the controller to use instead of pinocchio's. ``write`` refuses
a command that is not finite or not 7 values, so that a NaN never reaches a motor.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..compiled import FloatArray
from ..errors import TskillError
from ..panda_limits import CONTROL_PERIOD_S
from ..robot.dynamics import Dynamics

__all__ = ["Backend", "BackendError", "BackendState", "bind"]


def bind(fn: Callable[[Any], float], arg: Any) -> Callable[[], float]:
    """``fn`` with its argument fixed (a task metric of a simulation's data, say)."""

    def call() -> float:
        return float(fn(arg))

    return call


class BackendError(TskillError):
    """The robot (or its stand-in) refused or stopped: a clear message, not a traceback."""


@dataclass(slots=True)
class BackendState:
    t: float = 0.0  # [s] since start
    q: FloatArray = field(default_factory=lambda: np.zeros(7))  # [rad]
    dq: FloatArray = field(default_factory=lambda: np.zeros(7))  # [rad/s]
    tau_measured: FloatArray = field(default_factory=lambda: np.zeros(7))  # [Nm]
    ee_position: FloatArray = field(default_factory=lambda: np.zeros(3))  # tool tip [m]
    ee_rotation: FloatArray = field(default_factory=lambda: np.eye(3))  # tool-tip frame
    wrench: FloatArray = field(default_factory=lambda: np.zeros(6))  # tool on the world [N, Nm]


class Backend(ABC):
    """A robot the loop runs against (see the module docstring for the contract)."""

    name: str = "backend"
    dt: float = CONTROL_PERIOD_S  # the control period [s]
    compensates_gravity: bool = False

    def __init__(
        self,
        task_position: FloatArray | None = None,
        task_quaternion: FloatArray | None = None,
    ) -> None:
        self.state = BackendState()
        self._running = False
        self._stopped = False
        self._connected = False
        # the task frame's pose in the world, as perception reports it
        self.task_position = (
            np.zeros(3) if task_position is None else np.asarray(task_position, float)
        )
        self.task_quaternion = (
            np.array([1.0, 0.0, 0.0, 0.0])
            if task_quaternion is None
            else np.asarray(task_quaternion, float)
        )

    # ------------------------------------------------------------------ the contract

    def connect(self) -> BackendState:
        """Connect and configure, and return the state without controlling the robot yet:
        what is slow (activating the first primitive, opening files) belongs between
        ``connect`` and ``start``, since the first command must follow ``start``'s state within
        one control period."""
        if self._stopped:
            raise BackendError(f"{self.name}: the session has ended; start a new backend")
        if not self._connected:
            self._connect(self.state)
            self._connected = True
        return self.state

    def start(self) -> BackendState:
        """Start control (connecting first if needed) and return the first state."""
        self.connect()
        if self._running:
            raise BackendError(f"{self.name}: already started")
        self._start()
        self._running = True
        return self.read()

    def read(self) -> BackendState:
        """The state of this control cycle (written into :attr:`state`)."""
        if not self._running:
            raise BackendError(f"{self.name}: not running (start() it first; stop() ends it)")
        self._read(self.state)
        return self.state

    def write(self, tau: FloatArray) -> None:
        """Command the joint torques ``tau`` (7,) [Nm] for this cycle."""
        if not self._running:
            raise BackendError(f"{self.name}: not running: no torque is sent")
        if np.shape(tau) != (7,):
            raise BackendError(f"{self.name}: a torque command has 7 values, got {np.shape(tau)}")
        for v in tau.tolist():
            if not math.isfinite(v):
                raise BackendError(f"{self.name}: a torque command that is not finite: never sent")
        self._write(tau)

    def stop(self) -> None:
        """End the session cleanly (idempotent)."""
        if self._running or self._connected:
            self._running = False
            self._connected = False
            self._stopped = True
            self._stop()
        self._stopped = True

    def hold_torque(self) -> FloatArray:
        """The command that holds the arm still at its current state (gravity, unless the robot
        compensates it itself)."""
        return np.zeros(7)

    def dynamics(self) -> Dynamics | None:
        """The robot's own dynamics model for the controller, once connected; None: the
        controller uses pinocchio's."""
        return None

    def metrics(self) -> dict[str, float]:
        """The task state, where the backend can measure it (a simulation can; a robot not)."""
        return {name: float(fn()) for name, fn in self.metric_functions().items()}

    def metric_functions(self) -> dict[str, Callable[[], float]]:
        """Each task-state quantity as a function to call every cycle (none on a robot)."""
        return {}

    def describe(self) -> dict[str, Any]:
        """For the run's header and summary: the backend, and its scene if it has one."""
        return {"backend": self.name}

    def __enter__(self) -> Backend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ------------------------------------------------------------------ for subclasses

    @abstractmethod
    def _connect(self, out: BackendState) -> None:
        """Connect, configure, and write the current state into ``out`` (no control yet)."""

    @abstractmethod
    def _start(self) -> None: ...

    @abstractmethod
    def _read(self, out: BackendState) -> None: ...

    @abstractmethod
    def _write(self, tau: FloatArray) -> None: ...

    @abstractmethod
    def _stop(self) -> None: ...
