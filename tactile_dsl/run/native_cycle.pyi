"""Type stubs of the run loop's compiled per-cycle arithmetic (native_cycle.cpp): the offsets of
its tally (T_*), the guards' verdicts (GUARD_*) and the cycle's calls."""

import numpy as np
from numpy.typing import NDArray

_A = NDArray[np.float64]

class Cycle:
    """The loop's per-cycle arithmetic, bound to its arrays (kept alive by it)."""

    def __init__(
        self,
        tally: _A,
        x: _A,
        wrench: _A,
        q: _A,
        dq: _A,
        twist: _A,
        f_d: _A,
        quat: _A,
        row: _A,
        task_position: _A,
        task_quaternion: _A,
        task_rotation: _A,
        box_low: _A,
        box_high: _A,
        force_limit: float,
        contact_force: float,
        over_steps: int,
    ) -> None: ...
    def pre(self) -> float: ...
    def guard(self, applying: bool) -> int: ...
    def post(self, J: _A) -> float: ...
    def row(self, t: float, x_d: _A, tau: _A, primitive: float, mu: float, rho: float) -> None: ...

T_FORCE: int
T_MAX_FORCE: int
T_N_CONTACT: int
T_SUM_CONTACT: int
T_N_APPLY: int
T_SUM_APPLY: int
T_SQ_APPLY: int
T_OVER: int
T_N_OVER: int
T_MOMENT_MAX: int
T_SPEED_MAX: int
T_ANGULAR_MAX: int
T_FD_NORM: int
T_LOCAL: int
T_Q_MIN: int
T_Q_MAX: int
T_DQ_MAX: int
T_TAU_EXT_MAX: int
T_SIZE: int
GUARD_OK: int
GUARD_FORCE: int
GUARD_WORKSPACE: int
ROW_BASE: int
