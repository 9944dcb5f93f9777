"""The fit of one taught primitive: a segment of the demonstration encoded as a DMP (eqs. 3–7:
position and orientation weights, λ the segment's duration, the goal its last pose) and, for
P2, a force model (eqs. 8–9: a virtual stiffness where it explains the force, else a constant
f_d), with the errors of their reproduction."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..compiled import FloatArray
from ..errors import TskillError
from ..force.profile import fit_virtual_stiffness
from ..geometry import quat_conj, quat_log, quat_mul
from ..language.schema.bounds import DURATION_S
from ..motion.basis import DmpConstants
from ..motion.fit import fit_quaternion_weights, fit_weights
from ..motion.position_dmp import PositionDmp
from ..motion.quaternion_dmp import QuaternionDmp
from .demonstration import Demonstration
from .filters import moving_average

__all__ = ["PrimitiveFit", "fit_force", "fit_primitive", "n_basis_for", "significant"]

MIN_STIFFNESS_SPAN_M = 0.002  # an axis must move this far in contact for Ω to be taught [m]
MIN_STIFFNESS_R2 = 0.5  # ... and Ω (x_zf − x) explain this share of the force's variance there
FILTER_SAMPLES = 50  # P2's force is filtered over this many samples before its median


@dataclass
class PrimitiveFit:
    """One taught primitive: its segment, the fitted numbers and the fit's errors."""

    id: str
    kind: str
    start_s: float
    end_s: float
    duration: float
    n_basis: int
    goal_position: FloatArray
    goal_quaternion: FloatArray
    weights_position: FloatArray
    weights_orientation: FloatArray
    scale_position: FloatArray  # NaN: eq. 6
    scale_orientation: FloatArray
    force: dict[str, Any] | None = None  # the skill file's `force` section
    rmse_position_m: float = 0.0
    rmse_orientation_rad: float = 0.0
    rmse_force_n: float = 0.0
    mean_force_n: float = 0.0  # |f| over the segment, demonstrated [N]
    reproduced_position: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    reproduced_quaternion: FloatArray = field(default_factory=lambda: np.zeros((0, 4)))
    reproduced_force: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))


def n_basis_for(duration: float) -> int:
    """Basis functions for a segment: 15 per second (a hand's changes of speed take a few tenths
    of a second), 20 to 150."""
    return int(min(150, max(20, round(15.0 * duration))))


def fit_primitive(
    demo: Demonstration,
    span: tuple[int, int],
    pid: str,
    kind: str,
    setpoint: FloatArray | None = None,
) -> PrimitiveFit:
    """Fit one segment; ``setpoint`` (N, 3), when given, is fitted instead of the position (P1:
    the impedance set point that produced the demonstrated contact)."""
    a, b = span
    t = demo.t[a:b]
    x = (demo.position if setpoint is None else setpoint)[a:b]
    q = demo.quaternion[a:b]
    f = demo.wrench[a:b, :3]
    lam = float(t[-1] - t[0])
    if len(t) < 10 or lam < DURATION_S.low:
        raise TskillError(
            f"{demo.source}: the {kind} segment at t = {t[0]:.3f} s lasts {lam:.3f} s: too short "
            f"to teach a primitive from (a primitive lasts at least {DURATION_S.low:g} s)"
        )
    n = n_basis_for(lam)
    k = DmpConstants(n_basis=n)
    w_pos, _, s_pos = fit_weights(t, x, k)
    w_rot, _, s_rot = fit_quaternion_weights(t, q, k)
    if not (np.all(np.isfinite(w_pos)) and np.all(np.isfinite(w_rot))):
        raise TskillError(
            f"{demo.source}: the {kind} segment at t = {t[0]:.3f} s fits to weights that are "
            "not finite numbers (a pose out of range in the demonstration?); nothing was taught"
        )
    goal_x = x[-1].copy()
    pos_dmp = PositionDmp(w_pos, lam, k, s_pos)
    rot_dmp = QuaternionDmp(w_rot, lam, k, s_rot)
    n_t = len(t)
    rx = pos_dmp.rollout(x[0], x[-1], demo.dt, settle=0.0).x[:n_t]
    rq = rot_dmp.rollout(q[0], q[-1], demo.dt, settle=0.0).x[:n_t]
    m = min(len(rx), len(rq), n_t)
    rmse_x = float(np.sqrt(np.mean(np.sum((rx[:m] - x[:m]) ** 2, axis=1))))
    rel = quat_mul(rq[:m], quat_conj(q[:m]))
    ang = 2.0 * np.linalg.norm(quat_log(rel), axis=1)
    rmse_q = float(np.sqrt(np.mean(ang**2)))
    fit = PrimitiveFit(
        id=pid,
        kind=kind,
        start_s=float(t[0]),
        end_s=float(t[-1]),
        duration=lam,
        n_basis=n,
        goal_position=goal_x,
        goal_quaternion=q[-1].copy(),
        weights_position=w_pos,
        weights_orientation=w_rot,
        scale_position=s_pos,
        scale_orientation=s_rot,
        rmse_position_m=rmse_x,
        rmse_orientation_rad=rmse_q,
        mean_force_n=float(np.mean(np.linalg.norm(f, axis=1))),
        reproduced_position=rx[:m],
        reproduced_quaternion=rq[:m],
    )
    if kind == "apply_force":
        fit_force(fit, x, f, rx[:m])
    return fit


def fit_force(fit: PrimitiveFit, x: FloatArray, f: FloatArray, x_rep: FloatArray) -> None:
    model = fit_virtual_stiffness(x, f)
    moved = (x.max(axis=0) - x.min(axis=0)) >= MIN_STIFFNESS_SPAN_M
    # Ω where it explains the force: at 1 kHz any slope is "significant", so the model must also
    # account for most of the force's variation along the axis (R² ≥ MIN_STIFFNESS_R2)
    spread = f.std(axis=0)
    r2 = 1.0 - (model.rmse / np.maximum(spread, 1e-9)) ** 2
    omega = np.where(moved & (r2 >= MIN_STIFFNESS_R2), model.stiffness, 0.0)
    # the language's stiffness model has no constant force on its other axes: it is taught only
    # where its axes carry most of the demonstrated force
    held = np.median(moving_average(f, FILTER_SAMPLES), axis=0)
    stiff = omega > 0
    if np.any(stiff) and float(held[stiff] @ held[stiff]) < float(held[~stiff] @ held[~stiff]):
        omega[:] = 0.0
    if np.any(omega > 0):
        xzf = np.where(omega > 0, model.zero_force_position, x.mean(axis=0))
        fit.force = {
            "stiffness": [significant(v) for v in omega],
            "zero_force_position": [significant(v) for v in xzf],
        }
        rep = omega * (xzf - x_rep)
    else:
        # the median of the force low-pass filtered first: the held force, whatever the noise
        # (noise widens the plateau's peak, and the median of the widened distribution slides
        # towards the on and off ramps)
        fd = held
        fit.force = {"wrench": [*(significant(v, 4) for v in fd), 0.0, 0.0, 0.0], "frame": "task"}
        rep = np.broadcast_to(fd, x_rep.shape)
    m = len(x_rep)
    fit.rmse_force_n = float(np.sqrt(np.mean(np.sum((rep - f[:m]) ** 2, axis=1))))
    fit.reproduced_force = np.array(rep)


def significant(v: float, digits: int = 6) -> float:
    """A number rounded to ``digits`` significant digits, for the file."""
    v = float(v)
    if v == 0.0 or not math.isfinite(v):
        return 0.0 if not math.isfinite(v) else v
    return float(f"{v:.{digits}g}")
