"""Type stubs of the compiled unit rollout of a discrete DMP (native_dmp.cpp)."""

import numpy as np
from numpy.typing import NDArray

_A = NDArray[np.float64]

def unit_rollout(
    w: _A,
    c: _A,
    d: _A,
    alpha_z: float,
    beta_z: float,
    alpha_s: float,
    dt: float,
    duration: float,
    rk4: bool,
    ys: _A,
    zs: _A,
) -> None:
    """Integrate the unit DMP of weights ``w`` (D, N) into ``ys`` and ``zs`` (n, D)."""
