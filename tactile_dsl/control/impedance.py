"""The force/impedance controller of the seed, eqs. (10)–(16).

τ_in = τ_imp + τ_frc + τ_g (eq. 10), in the Cartesian space of the tool tip, world axes, twists
[v; ω]:

- eq. (11), impedance: τ_imp = Jᵀ (K_C x̃ + D_C x̃̇ + M_C ẍ_d + C_C ẋ_d) with x̃ = x_d − x (eq. 12).
  The robot's own M_C ẍ + C_C ẋ sit on the other side of eq. (1): commanding Λ (ẍ_d − J̇ q̇)
  with the joint-space Coriolis term C q̇ compensated, the closed loop is, to first order,
  M_C x̃̈ + D_C x̃̇ + K_C x̃ = −f_ext. M_C = Λ = (J M⁻¹ Jᵀ)⁻¹, computed as a damped inverse so it
  stays finite at singularities, where the inertial feed-forward is also faded out. D_C from a
  damping ratio ζ as D_C = 2ζ K^¼ Λ^½ K^¼, Λ^½ from the eigen-decomposition of Λ⁻¹: symmetric
  positive definite for any K, and critical damping (ζ = 1) along every principal direction of
  Λ where K is isotropic (Albu-Schäffer et al.'s factorisation design gives the same there).
  Λ is not treated as diagonal: damping axis by axis with Λ_ii over-damps a light direction
  that is not a world axis (the turn about a tilted tool's axis), past the explicit loop's
  stability bound dt D Λ⁻¹ < 2. Λ ≤ 1/ε (the damped inverse) bounds D near singularities.
- eqs. (13)–(15), force: f_frc = f_d + k_p f̃ + k_i ∫ f̃ dt + k_d f̃̇, f̃ = f_d − f_ext, along the
  unit direction n of the desired force (the seed's task z axis), shaped by ρ_frc and applied
  as τ_frc = Jᵀ ρ_frc f_frc. The integral is clamped (anti-windup) and frozen while ρ_frc ≤ ½;
  the derivative acts on the filtered measurement, not the setpoint. Here f_ext is the measured
  wrench the tool exerts on the workpiece, the same sign as f_d.
- eq. (16), shaping: with d = −nᵀ x̃ the deviation beyond x_d along the force direction,
  ρ_frc = 1 for d ≤ 0 (f_dᵀ x̃ > 0), ½ (1 − cos(π (d/δ_frc − 1))) for 0 ≤ d ≤ δ_frc, 0 beyond:
  continuous at both ends (1 at d = 0, 0 at d = δ_frc).
- the seed's Fig. 5 baseline (``mode="impedance"``): impedance control alone, "the motion
  generation with an implicit force profile". The desired wrench is carried by the set point:
  x̃ is taken to x_d + K_C⁻¹ f_d, so that K_C x̃ gains exactly f_d, and there is no force
  controller (τ_frc = 0: no PID, no feed-forward, ρ_frc not applied). K_C is diagonal in world
  axes here, as f_d is written, so the shift is K_C⁻¹ f_d component by component (it points
  along f_d only where K_C is isotropic). The rotational part shifts the orientation error
  (the rotation vector of R_d Rᵀ) by K_rot⁻¹ m_d likewise: the same as turning R_d by
  exp(K_rot⁻¹ m_d) to first order, and exactly the desired moment from the spring. The
  measured force still gives f̃ for the transitions (``completed``); it enters no torque.
- M, C q̇ (+ τ_g), the tip's pose and J from a :class:`~tactile_dsl.robot.dynamics.Dynamics`:
  pinocchio's algorithms compiled into the step by default
  (:class:`~tactile_dsl.control.chain_dynamics.ChainDynamics`), libfranka's model on request
  on a robot (which compensates gravity itself: ``compensate_gravity=False``, the bias
  without τ_g).
- a null-space posture term for the 7th degree of freedom, through the dynamically consistent
  null-space projector I − Jᵀ J̄ᵀ, J̄ = M⁻¹ Jᵀ Λ.

Every step the command is limited to the Panda's |τ| ≤ τ_max and |Δτ| ≤ 1 Nm per 1 ms step
(1000 Nm/s), and the steps where each limit acted are counted. A command that is not finite is
never sent: the previous one is held and counted, and a sensor sample that is not finite
touches no state (the caller aborts after a few in a row).

The step is compiled (:mod:`tactile_dsl.control.native_law`, C++ on Eigen, ``native_law.cpp``):
on arrays this small numpy's per-call cost outweighs the arithmetic several times over. This
module keeps the law's parameters, memory and outputs in three float64 arrays at the offsets the
extension exports, so that a step passes arrays and copies nothing; with the compiled dynamics
the model terms are evaluated in the same call, with any other
:class:`~tactile_dsl.robot.dynamics.Dynamics` (libfranka's model) before it. The
tests check the compiled step against a plain numpy transcription of the equations
(``tests/control/reference_law.py``) to 1e-9 on random states.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ..compiled import ControllerGains, FloatArray
from ..errors import TskillError
from ..panda_limits import CONTROL_PERIOD_S, MAX_TORQUE_RATE_NM_S, TAU_MAX_NM
from ..robot.dynamics import Dynamics, PinocchioDynamics
from ..robot.panda import PinocchioPanda
from . import native_law as law
from .chain_dynamics import ChainDynamics, chain_supported

__all__ = [
    "CONTROL_MODES",
    "ControlMode",
    "ControllerInput",
    "ControllerMemory",
    "ControllerState",
    "ImpedanceController",
    "LawTerms",
    "LimitCounters",
    "shaping",
]

LAMBDA_DAMPING = 1e-3  # added to J M⁻¹ Jᵀ before inverting (damped inverse) [1/kg, 1/(kg m²)]
LAMBDA_MAX_TRANSLATION = 30.0  # [kg]: above this apparent mass the inertial feed-forward fades
LAMBDA_MAX_ROTATION = 3.0  # [kg m²]: the same for rotation
DERIVATIVE_FILTER_S = 0.005  # time constant of the force derivative's low-pass filter [s]

ControlMode = Literal["framework", "impedance"]
"""``framework``: the force/impedance law of eqs. (10)–(16); ``impedance``: the seed's Fig. 5
baseline, impedance control alone with f_d carried by the set point (x_d + K_C⁻¹ f_d)."""
CONTROL_MODES: tuple[ControlMode, ...] = ("framework", "impedance")


def shaping(d: float, delta: float) -> float:
    """ρ_frc of eq. (16) for the deviation d beyond x_d along the force direction [m]."""
    if d <= 0.0:
        return 1.0
    if d >= delta:
        return 0.0
    return 0.5 * (1.0 - math.cos(math.pi * (d / delta - 1.0)))


@dataclass(slots=True)
class LimitCounters:
    """Steps in which a limit changed the command, per joint, and overall."""

    torque_clipped_steps: int = 0
    torque_rate_clipped_steps: int = 0
    nonfinite_steps: int = 0
    torque_clipped_per_joint: FloatArray = field(default_factory=lambda: np.zeros(7))
    torque_rate_clipped_per_joint: FloatArray = field(default_factory=lambda: np.zeros(7))
    max_torque_ratio: float = 0.0  # max over steps and joints of |τ| / τ_max (after limits)
    max_torque_step_demanded: float = 0.0  # max over steps of |Δτ| the law asked for [Nm]


@dataclass(frozen=True, slots=True)
class ControllerMemory:
    """The controller's step-to-step memory (see :meth:`ImpedanceController.memory`)."""

    integral: float  # force integral [N]
    filtered: float | None  # low-pass filtered force along n [N]
    tau_prev: FloatArray  # the last command [Nm]
    have_prev: bool
    J_prev: FloatArray | None  # the last step's Jacobian


@dataclass(slots=True)
class ControllerInput:
    """What the controller reads each step. The caller writes into the arrays or, for x_d, R_d,
    v_d and a_d, may point them at read-only rows of a table (the controller only reads)."""

    q: FloatArray = field(default_factory=lambda: np.zeros(7))  # [rad]
    dq: FloatArray = field(default_factory=lambda: np.zeros(7))  # [rad/s]
    x_d: FloatArray = field(default_factory=lambda: np.zeros(3))  # desired tip position [m]
    R_d: FloatArray = field(default_factory=lambda: np.eye(3))  # desired tip orientation
    v_d: FloatArray = field(default_factory=lambda: np.zeros(6))  # desired twist [m/s, rad/s]
    a_d: FloatArray = field(default_factory=lambda: np.zeros(6))  # desired acceleration
    f_d: FloatArray = field(default_factory=lambda: np.zeros(6))  # desired wrench [N, Nm]
    f_ext: FloatArray = field(
        default_factory=lambda: np.zeros(6)
    )  # measured wrench on the workpiece
    q_posture: FloatArray = field(default_factory=lambda: np.zeros(7))  # null-space target [rad]
    feedforward: bool = True  # include f_d itself in f_frc (the seed's Fig. 5 drops it)


_GAIN_INDEX = np.r_[
    law.PAR_K_NS : law.PAR_DELTA_FRC + 1,
    law.PAR_FIXED_DAMPING,
    law.PAR_K : law.PAR_DAMPING_SCALE + 36,
]
_GAIN_INDEX.flags.writeable = False
"""Where a primitive's gains go in the law's parameters (the rest are the controller's own)."""


def _gain_block(gains: ControllerGains) -> FloatArray:
    """The law's parameters at :data:`_GAIN_INDEX` for ``gains``; raises for a stiffness that
    is not 6 values."""
    p = np.zeros(law.PAR_SIZE)
    K = np.asarray(gains.stiffness, float)
    if K.shape != (6,):
        raise TskillError(f"stiffness: expected 6 values [N/m, Nm/rad], got {K.shape}")
    p[law.PAR_K : law.PAR_K + 6] = K
    # K_C⁻¹, 0 where K_C is 0 (no shift there)
    np.divide(1.0, K, out=p[law.PAR_K_INV : law.PAR_K_INV + 6], where=K > 0.0)
    p[law.PAR_FIXED_DAMPING] = 0.0 if gains.damping is None else 1.0
    if gains.damping is not None:  # else D_C comes from the inertia and PAR_D is not read
        p[law.PAR_D : law.PAR_D + 6] = np.asarray(gains.damping, float)
    k4 = np.sqrt(np.sqrt(np.maximum(K, 0.0)))
    scale = 2.0 * (gains.damping_ratio or 0.0) * np.outer(k4, k4)  # 2ζ k_i^¼ k_j^¼
    p[law.PAR_DAMPING_SCALE : law.PAR_DAMPING_SCALE + 36] = scale.reshape(-1)
    p[law.PAR_K_NS] = gains.nullspace_stiffness
    p[law.PAR_D_NS] = 2.0 * math.sqrt(gains.nullspace_stiffness)
    p[law.PAR_KP] = gains.kp
    p[law.PAR_KI] = gains.ki
    p[law.PAR_KD] = gains.kd
    p[law.PAR_INTEGRAL_LIMIT] = gains.integral_limit
    p[law.PAR_DELTA_FRC] = gains.delta_frc
    block: FloatArray = p[_GAIN_INDEX]
    block.flags.writeable = False
    return block


def _default_dynamics(robot: PinocchioPanda | Dynamics, gravity: bool) -> Dynamics:
    """``robot``'s dynamics: the compiled ones for a pinocchio chain they take."""
    if not isinstance(robot, PinocchioPanda):
        return robot
    if chain_supported(robot.model):
        return ChainDynamics(robot, gravity)
    return PinocchioDynamics(robot, gravity)


class ControllerState:
    """What the last step computed, for logging and transitions: views of the law's output
    and memory arrays, written in place by every step. ``x`` [m] and ``R`` are views of the
    dynamics' tip pose, valid until its next update."""

    __slots__ = ("R", "_mem", "error", "tau", "twist", "x")

    def __init__(self, out: FloatArray, mem: FloatArray) -> None:
        self.x: FloatArray = np.zeros(3)  # tip position [m]
        self.R: FloatArray = np.eye(3)  # tip orientation
        self.tau: FloatArray = out[law.OUT_TAU : law.OUT_TAU + 7]  # command [Nm]
        self.twist: FloatArray = out[law.OUT_TWIST : law.OUT_TWIST + 6]  # [m/s, rad/s]
        self.error: FloatArray = out[law.OUT_ERROR : law.OUT_ERROR + 6]  # x̃ [m, rad]
        self._mem = mem

    @property
    def rho(self) -> float:
        """ρ_frc of the last step."""
        return float(self._mem[law.MEM_RHO])

    @property
    def inertia_fade(self) -> float:
        """1, or less near a singularity (see LAMBDA_MAX_*)."""
        return float(self._mem[law.MEM_INERTIA_FADE])

    @property
    def force_error(self) -> float:
        """f̃ along n [N] of the last step."""
        return float(self._mem[law.MEM_FORCE_ERROR])


class LawTerms:
    """The intermediate terms of the last step (views, overwritten by the next): J̇ q̇ (6,)
    [m/s², rad/s²], the task-space wrench f of eq. (11) with the force terms (6,) [N, Nm], Λ
    (6, 6) [kg, kg m²] and D_C (6, 6)."""

    __slots__ = ("damping", "jdot_dq", "lam", "wrench")

    def __init__(self, out: FloatArray) -> None:
        self.jdot_dq: FloatArray = out[law.OUT_JDQ : law.OUT_JDQ + 6]
        self.wrench: FloatArray = out[law.OUT_WRENCH : law.OUT_WRENCH + 6]
        self.lam: FloatArray = out[law.OUT_LAMBDA : law.OUT_LAMBDA + 36].reshape(6, 6)
        self.damping: FloatArray = out[law.OUT_DAMPING : law.OUT_DAMPING + 36].reshape(6, 6)


class ImpedanceController:
    """The force/impedance law, one ``step`` per 1 ms control period."""

    def __init__(
        self,
        robot: PinocchioPanda | Dynamics,
        gains: ControllerGains,
        *,
        dt: float = CONTROL_PERIOD_S,
        compensate_gravity: bool = True,
        tau_max: tuple[float, ...] = TAU_MAX_NM,
        max_torque_step: float = MAX_TORQUE_RATE_NM_S * CONTROL_PERIOD_S,
        mode: ControlMode = "framework",
    ) -> None:
        """``robot``: the dynamics, or the pinocchio model to take them from (with τ_g in the
        bias where ``compensate_gravity``); ``mode``: the law (:data:`ControlMode`)."""
        if mode not in CONTROL_MODES:
            raise TskillError(f"control mode {mode!r}: expected one of {', '.join(CONTROL_MODES)}")
        self.mode = mode
        self.dt = dt
        self.compensate_gravity = compensate_gravity
        self._par = np.zeros(law.PAR_SIZE)
        self._mem = np.zeros(law.MEM_SIZE)
        self._out = np.zeros(law.OUT_SIZE)
        self._law = law.Law(self._par, self._mem, self._out)  # the arrays bound once
        p = self._par
        p[law.PAR_DT] = dt
        p[law.PAR_ALPHA_D] = dt / (dt + DERIVATIVE_FILTER_S)
        p[law.PAR_IMPLICIT] = 1.0 if mode == "impedance" else 0.0
        p[law.PAR_LAMBDA_DAMPING] = LAMBDA_DAMPING
        p[law.PAR_LAMBDA_MAX_T] = LAMBDA_MAX_TRANSLATION
        p[law.PAR_LAMBDA_MAX_R] = LAMBDA_MAX_ROTATION
        self.tau_max = np.asarray(tau_max, float)
        self.max_torque_step = max_torque_step
        self._tau_prev = self._mem[law.MEM_TAU_PREV : law.MEM_TAU_PREV + 7]
        self._J_prev = self._mem[law.MEM_J_PREV : law.MEM_J_PREV + 42].reshape(6, 7)
        self.state = ControllerState(self._out, self._mem)
        self.terms = LawTerms(self._out)
        # on hardware (gravity left to the robot) the first command is limited against zero;
        # in simulation the caller sets the starting command with reset(τ_hold)
        self._mem[law.MEM_HAVE_PREV] = 0.0 if compensate_gravity else 1.0
        self.use_dynamics(_default_dynamics(robot, compensate_gravity))
        # id -> (the gains, their parameters at _GAIN_INDEX): the gains kept so the id stays theirs
        self._gain_blocks: dict[int, tuple[ControllerGains, FloatArray]] = {}
        self.set_gains(gains)

    @property
    def tau_max(self) -> FloatArray:
        """|τ| ≤ τ_max per joint [Nm] (a copy; assign to change it)."""
        return self._par[law.PAR_TAU_MAX : law.PAR_TAU_MAX + 7].copy()

    @tau_max.setter
    def tau_max(self, value: FloatArray) -> None:
        limits = np.asarray(value, float)
        if limits.shape != (7,) or not np.all(limits > 0.0):
            raise TskillError(f"tau_max: expected 7 positive limits [Nm], got {value}")
        self._par[law.PAR_TAU_MAX : law.PAR_TAU_MAX + 7] = limits

    @property
    def max_torque_step(self) -> float:
        """|Δτ| ≤ this per step [Nm]."""
        return float(self._par[law.PAR_MAX_TORQUE_STEP])

    @max_torque_step.setter
    def max_torque_step(self, value: float) -> None:
        self._par[law.PAR_MAX_TORQUE_STEP] = value

    def use_dynamics(self, dynamics: Dynamics) -> None:
        """Take M, the bias, the tip's pose and J from ``dynamics`` (before the first step, e.g.
        once a robot has connected and its model is loaded)."""
        if dynamics.includes_gravity != self.compensate_gravity:
            has = "include" if dynamics.includes_gravity else "leave out"
            wants = "compensates it" if self.compensate_gravity else "leaves it to the robot"
            raise TskillError(f"the {dynamics.name} dynamics {has} gravity; the controller {wants}")
        self.dynamics = dynamics
        # the compiled dynamics are evaluated inside the compiled step (one call per step)
        self._chained = isinstance(dynamics, ChainDynamics)
        self._law.use_chain(dynamics.chain if isinstance(dynamics, ChainDynamics) else None)
        # references to its arrays, which every update overwrites in place
        self.state.x = dynamics.x
        self.state.R = dynamics.R
        self._mem[law.MEM_HAVE_J_PREV] = 0.0

    def set_gains(self, gains: ControllerGains) -> None:
        """Switch gains (e.g. at a primitive change); the force integral is kept.

        The law's gain parameters of each ``gains`` object are worked out once and kept: a
        switch inside the 1 kHz loop (a primitive's activation) is one copy."""
        self._par[_GAIN_INDEX] = self.prepare_gains(gains)
        self.gains = gains

    def prepare_gains(self, gains: ControllerGains) -> FloatArray:
        """The law's parameters for ``gains``, worked out on the first call for these gains
        (before the loop: what ``set_gains`` switches to then is ready)."""
        cached = self._gain_blocks.get(id(gains))
        if cached is None or cached[0] is not gains:
            cached = (gains, _gain_block(gains))
            self._gain_blocks[id(gains)] = cached
        return cached[1]

    @property
    def counters(self) -> LimitCounters:
        """The limits' counters so far (a snapshot)."""
        m = self._mem
        return LimitCounters(
            torque_clipped_steps=int(m[law.MEM_TORQUE_CLIPPED]),
            torque_rate_clipped_steps=int(m[law.MEM_RATE_CLIPPED]),
            nonfinite_steps=int(m[law.MEM_NONFINITE]),
            torque_clipped_per_joint=m[
                law.MEM_TORQUE_CLIPPED_JOINT : law.MEM_TORQUE_CLIPPED_JOINT + 7
            ].copy(),
            torque_rate_clipped_per_joint=m[
                law.MEM_RATE_CLIPPED_JOINT : law.MEM_RATE_CLIPPED_JOINT + 7
            ].copy(),
            max_torque_ratio=float(m[law.MEM_MAX_TORQUE_RATIO]),
            max_torque_step_demanded=float(m[law.MEM_MAX_STEP_DEMANDED]),
        )

    @property
    def consecutive_nonfinite(self) -> int:
        """Steps in a row whose inputs or result were not finite (their command held)."""
        return int(self._mem[law.MEM_CONSECUTIVE_NONFINITE])

    def reset(self, tau: FloatArray | None = None) -> None:
        """Forget the force integral and, optionally, set the command the rate limit starts from."""
        m = self._mem
        m[law.MEM_INTEGRAL] = 0.0
        m[law.MEM_HAVE_FILTERED] = 0.0
        m[law.MEM_HAVE_J_PREV] = 0.0
        if tau is not None:
            self._tau_prev[:] = tau
            m[law.MEM_HAVE_PREV] = 1.0

    def memory(self) -> ControllerMemory:
        """What the law carries from step to step (force integral and filter, the last command
        and J), to be put back with :meth:`restore`, e.g. to replay from a saved state."""
        m = self._mem
        return ControllerMemory(
            float(m[law.MEM_INTEGRAL]),
            float(m[law.MEM_FILTERED]) if m[law.MEM_HAVE_FILTERED] else None,
            self._tau_prev.copy(),
            bool(m[law.MEM_HAVE_PREV]),
            self._J_prev.copy() if m[law.MEM_HAVE_J_PREV] else None,
        )

    def restore(self, memory: ControllerMemory) -> None:
        m = self._mem
        m[law.MEM_INTEGRAL] = memory.integral
        m[law.MEM_HAVE_FILTERED] = 0.0 if memory.filtered is None else 1.0
        m[law.MEM_FILTERED] = 0.0 if memory.filtered is None else memory.filtered
        self._tau_prev[:] = memory.tau_prev
        m[law.MEM_HAVE_PREV] = 1.0 if memory.have_prev else 0.0
        m[law.MEM_HAVE_J_PREV] = 0.0 if memory.J_prev is None else 1.0
        if memory.J_prev is not None:
            self._J_prev[:] = memory.J_prev

    def reset_force_integral(self) -> None:
        """At the start of a primitive: a new force phase, with its own integral and filter."""
        self._mem[law.MEM_INTEGRAL] = 0.0
        self._mem[law.MEM_HAVE_FILTERED] = 0.0

    # ------------------------------------------------------------------ the step

    def step(self, inp: ControllerInput) -> FloatArray:
        """Compute and limit the joint torque command [Nm]. The returned array belongs to the
        controller and is overwritten by the next step."""
        if self._chained:
            self._law.step(
                inp.q,
                inp.dq,
                inp.x_d,
                inp.R_d,
                inp.v_d,
                inp.a_d,
                inp.f_d,
                inp.f_ext,
                inp.q_posture,
                inp.feedforward,
            )
            return self.state.tau
        dyn = self.dynamics
        dyn.update(inp.q, inp.dq)
        self._law.step_with(
            dyn.M,
            dyn.bias,
            dyn.J,
            dyn.x,
            dyn.R,
            inp.q,
            inp.dq,
            inp.x_d,
            inp.R_d,
            inp.v_d,
            inp.a_d,
            inp.f_d,
            inp.f_ext,
            inp.q_posture,
            inp.feedforward,
        )
        return self.state.tau
