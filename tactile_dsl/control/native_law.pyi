"""Type stubs of the compiled control step (native_law.cpp): the offsets of its parameter
(PAR_*), memory (MEM_*) and output (OUT_*) arrays, the chain's dynamics and the law."""

import numpy as np
from numpy.typing import NDArray

_A = NDArray[np.float64]

class Chain:
    """A serial chain's dynamics (native_chain.hpp): M, the bias, J, the tip's pose."""

    def __init__(
        self, parents: _A, axes: _A, placements: _A, inertias: _A, tip: _A, gravity: _A
    ) -> None: ...
    def update(self, q: _A, dq: _A) -> None: ...
    @property
    def M(self) -> _A: ...
    @property
    def bias(self) -> _A: ...
    @property
    def J(self) -> _A: ...
    @property
    def x(self) -> _A: ...
    @property
    def R(self) -> _A: ...

class Law:
    """The law bound to its parameter, memory and output arrays."""

    def __init__(self, par: _A, mem: _A, out: _A) -> None: ...
    def use_chain(self, chain: Chain | None) -> None: ...
    def step(
        self,
        q: _A,
        dq: _A,
        x_d: _A,
        R_d: _A,
        v_d: _A,
        a_d: _A,
        f_d: _A,
        f_ext: _A,
        q_posture: _A,
        feedforward: bool,
    ) -> None: ...
    def step_with(
        self,
        M: _A,
        bias: _A,
        J: _A,
        x: _A,
        R: _A,
        q: _A,
        dq: _A,
        x_d: _A,
        R_d: _A,
        v_d: _A,
        a_d: _A,
        f_d: _A,
        f_ext: _A,
        q_posture: _A,
        feedforward: bool,
    ) -> None: ...

PAR_DT: int
PAR_ALPHA_D: int
PAR_K_NS: int
PAR_D_NS: int
PAR_KP: int
PAR_KI: int
PAR_KD: int
PAR_INTEGRAL_LIMIT: int
PAR_DELTA_FRC: int
PAR_MAX_TORQUE_STEP: int
PAR_IMPLICIT: int
PAR_FIXED_DAMPING: int
PAR_LAMBDA_DAMPING: int
PAR_LAMBDA_MAX_T: int
PAR_LAMBDA_MAX_R: int
PAR_K: int
PAR_K_INV: int
PAR_D: int
PAR_DAMPING_SCALE: int
PAR_TAU_MAX: int
PAR_SIZE: int
MEM_INTEGRAL: int
MEM_FILTERED: int
MEM_HAVE_FILTERED: int
MEM_HAVE_PREV: int
MEM_HAVE_J_PREV: int
MEM_CONSECUTIVE_NONFINITE: int
MEM_TORQUE_CLIPPED: int
MEM_RATE_CLIPPED: int
MEM_NONFINITE: int
MEM_MAX_TORQUE_RATIO: int
MEM_MAX_STEP_DEMANDED: int
MEM_RHO: int
MEM_INERTIA_FADE: int
MEM_FORCE_ERROR: int
MEM_TORQUE_CLIPPED_JOINT: int
MEM_RATE_CLIPPED_JOINT: int
MEM_TAU_PREV: int
MEM_J_PREV: int
MEM_SIZE: int
OUT_TAU: int
OUT_TWIST: int
OUT_ERROR: int
OUT_JDQ: int
OUT_WRENCH: int
OUT_LAMBDA: int
OUT_DAMPING: int
OUT_SIZE: int
