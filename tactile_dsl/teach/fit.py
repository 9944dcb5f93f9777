"""The fit of one taught primitive from one or several demonstrated segments (:class:`Piece`):
a DMP (eqs. 3–7: position and orientation weights, λ and the goal) and, for P2, a force model
(eqs. 8–9), with the errors of their reproduction.

- The segments are time-aligned by phase and fitted together
  (:func:`~tactile_dsl.motion.rollout_fit.fit_rollout`: the rollouts' own positions regressed,
  the goal held after λ); λ is their median duration, the goal position their median end, the
  goal orientation the mean of their ends (the task frame's absolute pose: a repeated stroke aims
  where the demonstrations did, from wherever it starts).
- The forcing's scale, axis by axis: eq. (6)'s g − x0 where the motion is a transfer (its span
  at least :data:`TRANSFER_SHARE` of the range it covers, and at least :data:`TRANSFER_MIN_M`
  or :data:`TRANSFER_MIN_RAD`: twice the 5 mm and 10° a goal may move by, a perceived pose's
  error, so that such a move stretches the shape by at most half again); elsewhere fixed at
  the range it covers (a motion that goes out and comes back, or barely drifts, is replayed
  as demonstrated whatever the goal: eq. 6 would blow a drift of a hundredth of a radian up
  into a turn when the goal turns by 10°). An axis that covers less than
  :data:`STILL_POSITION_M` (:data:`STILL_ROTATION_RAD`) is not shaped at all (its weights are
  zero: the transformation system's own critically damped move to the goal): what it would
  shape is the hand's tremor or the impedance's lag, below what the task needs.
- N, the basis functions: one per :data:`BASIS_SPACING_S` of λ (an operator's changes of speed
  take a few tenths of a second), :data:`MIN_BASIS` to :data:`MAX_BASIS` (the literature's
  25–50: more would follow the hand's tremor, not the task).
- The force (P2 only), along the normal n (:mod:`~tactile_dsl.teach.press`) only: a virtual
  stiffness Ω (x_zf − x) where, from the force's peak on, the normal force follows the normal
  position (which moved at least :data:`MIN_STIFFNESS_SPAN_M`, with Ω explaining at least
  :data:`MIN_STIFFNESS_R2` of the force's variance: a blade pressed in, whose press eases as
  the groove deepens), written from where P2 starts (the surface as touched) and bounded by
  the demonstrated peak; else the held force, a constant f_d. The tangential force is the motion's.
  A held force below P1's threshold floor (what a Panda's wrench estimate resolves) is
  commanded at the floor (:func:`~tactile_dsl.teach.press.commanded_force`).

The errors are each segment's rollout (from its own start to its own goal, with the common
weights) against the segment (the smoothed motion the fit saw), the largest over the segments.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..compiled import FloatArray
from ..errors import TskillError
from ..force.profile import fit_virtual_stiffness
from ..geometry import quat_conj, quat_log, quat_mul, quat_sign_continuous
from ..language.schema.bounds import DURATION_S
from ..motion.basis import POSITION_SCALE_FLOOR, ROTATION_SCALE_FLOOR, DmpConstants
from ..motion.position_dmp import PositionDmp
from ..motion.quaternion_dmp import QuaternionDmp
from ..motion.rollout_fit import RolloutFit, fit_rollout
from .filters import moving_average
from .press import FILTER_SAMPLES, commanded_force, normal_of

__all__ = [
    "BASIS_SPACING_S",
    "MAX_BASIS",
    "MIN_BASIS",
    "Piece",
    "PrimitiveFit",
    "fit_force",
    "fit_primitive",
    "n_basis_for",
    "significant",
]

BASIS_SPACING_S = 0.25  # a basis function per this much of λ [s]
MIN_BASIS = 10
MAX_BASIS = 40
TRANSFER_SHARE = 0.5  # an axis is scaled by eq. 6 where its span is this share of its range
TRANSFER_MIN_M = 0.01  # ... and at least this [m]
TRANSFER_MIN_RAD = 0.35  # ... or, about an axis of rotation, this [rad] (20°)
STILL_POSITION_M = 5e-4  # an axis covering less is not shaped: it moves straight to its goal
STILL_ROTATION_RAD = 0.035  # ... the same for an axis of rotation [rad] (2°)
MIN_STIFFNESS_SPAN_M = 0.002  # the normal position must move this far in contact for Ω [m]
MIN_STIFFNESS_R2 = 0.5  # ... and Ω (x_zf − x) explain this share of the force's variance there


@dataclass(frozen=True)
class Piece:
    """One demonstrated segment a primitive is fitted from: its smoothed motion (on to rest
    where the demonstration did not stop), and the demonstrated force over it."""

    source: str  # the demonstration it is from
    episode: int  # its contact episode there, from 0
    start_s: float  # where it starts in the demonstration [s]
    end_s: float  # ... and ends (before any extension to rest) [s]
    dt: float  # [s]
    position: FloatArray  # (T, 3) [m], task frame
    quaternion: FloatArray  # (T, 4) unit (w, x, y, z)
    force: FloatArray  # (T0, 3) [N] the tool on the workpiece, over [start, end]
    held: FloatArray  # (3,) the force held over it [N] (P2; zeros elsewhere)
    extended_s: float = 0.0  # how long the extension to rest is [s]

    @property
    def duration(self) -> float:
        return (len(self.position) - 1) * self.dt


@dataclass
class PrimitiveFit:
    """One taught primitive: the segments it was fitted from, the fitted numbers and the fit's
    errors and conditioning."""

    id: str
    kind: str
    pieces: list[Piece]
    duration: float  # λ [s]
    n_basis: int
    goal_position: FloatArray  # (3,) [m]
    goal_quaternion: FloatArray  # (4,)
    weights_position: FloatArray  # (3, N)
    weights_orientation: FloatArray  # (3, N)
    scale_position: FloatArray  # (3,) NaN: eq. 6
    scale_orientation: FloatArray
    ridge: float  # the regulariser's share of the normal equations' mean diagonal
    condition: float  # the larger of the position's and orientation's condition numbers
    force: dict[str, Any] | None = None  # the skill file's `force` section
    normal: FloatArray | None = None  # (3,) P2: the axis the force acts along
    held_force_n: float = 0.0  # P2: the force held along the normal, median of the pieces [N]
    force_commanded: bool = True  # P2: False where the held force is commanded at the floor
    rmse_position_m: float = 0.0
    rmse_orientation_rad: float = 0.0
    spread_position_m: float = 0.0  # several demonstrations: the joint fit's RMSE over them [m]
    rmse_force_n: float = 0.0  # P2: the model against the demonstrated normal force [N]
    mean_force_n: float = 0.0  # |f| over the segments, demonstrated [N]
    goal_spread_m: float = 0.0  # the largest distance of a segment's end from the goal [m]
    duration_range: tuple[float, float] = (0.0, 0.0)  # the segments' shortest and longest [s]
    held_range: tuple[float, float] = (0.0, 0.0)  # P2: the held normal force's range [N]
    reproduced_position: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    reproduced_force: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))

    @property
    def max_weight(self) -> float:
        """The largest |ω| of position and orientation [-]."""
        return float(
            max(np.abs(self.weights_position).max(), np.abs(self.weights_orientation).max())
        )


def n_basis_for(duration: float) -> int:
    """Basis functions for a primitive of λ = ``duration`` [s] (see the module docstring)."""
    return int(min(MAX_BASIS, max(MIN_BASIS, math.ceil(duration / BASIS_SPACING_S))))


def _orientation_motion(q: FloatArray) -> FloatArray:
    """−2 log(g ∗ q̄(t)) (T, 3) of unit quaternions q (T, 4), g their last: Ude's error, towards
    0 (:func:`~tactile_dsl.motion.rollout_fit.fit_rollout` fits it as a motion)."""
    q = quat_sign_continuous(q)
    out: FloatArray = -2.0 * quat_log(quat_mul(q[-1][None, :], quat_conj(q)))
    return out


def _mean_quaternion(qs: list[FloatArray]) -> FloatArray:
    """The normalised mean of unit quaternions on the first one's hemisphere."""
    ref = qs[0]
    acc = np.zeros(4)
    for q in qs:
        acc += q if float(q @ ref) >= 0 else -q
    out: FloatArray = acc / np.linalg.norm(acc)
    return out


def _resampled(x: FloatArray, rows: int) -> FloatArray:
    """``x`` (T, D) linearly resampled to ``rows`` rows over the same span."""
    idx = np.linspace(0.0, len(x) - 1.0, rows)
    lo = np.floor(idx).astype(int)
    hi = np.minimum(lo + 1, len(x) - 1)
    frac = (idx - lo)[:, None]
    out: FloatArray = x[lo] * (1.0 - frac) + x[hi] * frac
    return out


def _fixed_scales(
    motions: list[FloatArray], floor: float, transfer_min: float, still: float
) -> tuple[FloatArray, np.ndarray]:
    """The fixed forcing scales (D,) of ``motions`` (NaN: eq. 6) and the axes (D,) that are
    shaped at all (see the module docstring); ``floor``: the language's scale floor."""
    span = np.median(np.array([m[-1] - m[0] for m in motions]), axis=0)
    extent = np.median(np.array([np.ptp(m, axis=0) for m in motions]), axis=0)
    transfer = (np.abs(span) >= transfer_min) & (np.abs(span) >= TRANSFER_SHARE * extent)
    out: FloatArray = np.where(transfer, np.nan, np.maximum(extent, floor))
    return out, extent >= still


@dataclass(frozen=True)
class _Motion:
    """A DMP fitted to pieces, and how well it reproduces them."""

    duration: float
    constants: DmpConstants
    position: RolloutFit
    orientation: RolloutFit
    weights_position: FloatArray
    weights_orientation: FloatArray
    rmse_position_m: float  # the largest over the pieces
    rmse_orientation_rad: float
    first_reproduced: FloatArray  # (T, 3) the first piece's reproduction


def _fit_motion(pieces: list[Piece], kind: str) -> _Motion:
    lam = float(np.median([p.duration for p in pieces]))
    k = DmpConstants(n_basis=n_basis_for(lam))
    motions = [p.position for p in pieces]
    fixed, shaped = _fixed_scales(motions, POSITION_SCALE_FLOOR, TRANSFER_MIN_M, STILL_POSITION_M)
    pos_fit = fit_rollout(motions, lam, k, POSITION_SCALE_FLOOR, fixed=fixed)
    rot_motions = [_orientation_motion(p.quaternion) for p in pieces]
    fixed_rot, shaped_rot = _fixed_scales(
        rot_motions, ROTATION_SCALE_FLOOR, TRANSFER_MIN_RAD, STILL_ROTATION_RAD
    )
    rot_fit = fit_rollout(rot_motions, lam, k, ROTATION_SCALE_FLOOR, fixed=fixed_rot)
    w_pos = np.where(shaped[:, None], pos_fit.weights, 0.0)
    w_rot = np.where(shaped_rot[:, None], rot_fit.weights, 0.0)
    if not (np.all(np.isfinite(w_pos)) and np.all(np.isfinite(w_rot))):
        raise TskillError(
            f"{pieces[0].source}: the {kind} segment at t = {pieces[0].start_s:.3f} s fits to "
            "weights that are not finite numbers (a pose out of range in the demonstration?); "
            "nothing was taught"
        )
    pos_dmp = PositionDmp(w_pos, lam, k, pos_fit.fixed_scale)
    rot_dmp = QuaternionDmp(w_rot, lam, k, rot_fit.fixed_scale)
    rmse_x = rmse_q = 0.0
    first_rep = np.zeros((0, 3))
    for i, p in enumerate(pieces):
        rows = len(p.position)
        rx = pos_dmp.rollout(p.position[0], p.position[-1], settle=0.0).x
        rq = rot_dmp.rollout(p.quaternion[0], p.quaternion[-1], settle=0.0).x
        rx, rq = _resampled(rx, rows), _resampled(rq, rows)
        rq /= np.linalg.norm(rq, axis=1, keepdims=True)
        err_x = float(np.sqrt(np.mean(np.sum((rx - p.position) ** 2, axis=1))))
        rel = quat_mul(rq, quat_conj(quat_sign_continuous(p.quaternion)))
        ang = 2.0 * np.linalg.norm(quat_log(rel), axis=1)
        rmse_x = max(rmse_x, err_x)
        rmse_q = max(rmse_q, float(np.sqrt(np.mean(ang**2))))
        if i == 0:
            first_rep = rx
    return _Motion(lam, k, pos_fit, rot_fit, w_pos, w_rot, rmse_x, rmse_q, first_rep)


def fit_primitive(pieces: list[Piece], pid: str, kind: str) -> PrimitiveFit:
    """Fit one primitive to ``pieces`` (at least one). Of pieces from several demonstrations,
    the reported RMSE is the largest of each demonstration's own fit (how well the DMP can
    reproduce what was shown), the joint fit's the spread: what the demonstrations disagree
    on, which no one motion reproduces."""
    if not pieces:
        raise ValueError("a primitive needs a segment to be fitted from")
    for p in pieces:
        if len(p.position) < 10 or p.duration < DURATION_S.low:
            raise TskillError(
                f"{p.source}: the {kind} segment at t = {p.start_s:.3f} s lasts "
                f"{p.duration:.3f} s: too short to teach a primitive from (a primitive lasts "
                f"at least {DURATION_S.low:g} s)"
            )
    durations = [p.duration for p in pieces]
    joint = _fit_motion(pieces, kind)
    sources = list(dict.fromkeys(p.source for p in pieces))
    own = (
        [_fit_motion([p for p in pieces if p.source == s], kind) for s in sources]
        if len(sources) > 1
        else [joint]
    )
    ends = np.array([p.position[-1] for p in pieces])
    goal_x = np.median(ends, axis=0)
    goal_q = _mean_quaternion([quat_sign_continuous(p.quaternion)[-1] for p in pieces])
    fit = PrimitiveFit(
        id=pid,
        kind=kind,
        pieces=pieces,
        duration=joint.duration,
        n_basis=joint.constants.n_basis,
        goal_position=goal_x,
        goal_quaternion=goal_q,
        weights_position=joint.weights_position,
        weights_orientation=joint.weights_orientation,
        scale_position=joint.position.fixed_scale,
        scale_orientation=joint.orientation.fixed_scale,
        ridge=joint.position.ridge,
        condition=max(joint.position.condition, joint.orientation.condition),
        rmse_position_m=max(m.rmse_position_m for m in own),
        rmse_orientation_rad=max(m.rmse_orientation_rad for m in own),
        spread_position_m=joint.rmse_position_m if len(sources) > 1 else 0.0,
        mean_force_n=float(np.mean([np.mean(np.linalg.norm(p.force, axis=1)) for p in pieces])),
        goal_spread_m=float(np.max(np.linalg.norm(ends - goal_x, axis=1))),
        duration_range=(min(durations), max(durations)),
        reproduced_position=joint.first_reproduced,
    )
    if kind == "apply_force":
        fit_force(fit)
    return fit


def fit_force(fit: PrimitiveFit) -> None:
    """P2's force model along the normal (see the module docstring), into ``fit``."""
    held = np.median(np.array([p.held for p in fit.pieces]), axis=0)
    n = normal_of(held)
    axis = int(np.argmax(np.abs(n)))
    along = [float(p.held @ n) for p in fit.pieces]
    fit.normal = n
    fit.held_force_n = float(np.median(along))
    fit.held_range = (min(along), max(along))
    # (x, f) from where each piece's normal force peaked on (before it, the press is still
    # being put on against a workpiece that does not yet yield: a rise at one place, which no
    # stiffness explains), relative to the piece's start (where the replayed P2 starts: x_zf
    # is written from there, `zero_force_from: first_contact`, the surface as touched)
    xs_l, fs_l, peaks = [], [], []
    for p in fit.pieces:
        f_n = moving_average(p.force, min(FILTER_SAMPLES, len(p.force))) @ n
        k = int(np.argmax(f_n))
        peaks.append(float(f_n[k]))
        xs_l.append(p.position[k : len(p.force)] - p.position[0])
        fs_l.append(p.force[k:])
    xs, fs = np.vstack(xs_l), np.vstack(fs_l)
    omega = 0.0
    if len(xs) >= 3 and float(np.ptp(xs[:, axis])) >= MIN_STIFFNESS_SPAN_M:
        model = fit_virtual_stiffness(xs, fs)
        spread = float(fs[:, axis].std())
        r2 = 1.0 - (float(model.rmse[axis]) / max(spread, 1e-9)) ** 2
        omega = float(model.stiffness[axis]) if r2 >= MIN_STIFFNESS_R2 else 0.0
    press = commanded_force(fit.held_force_n)
    fit.force_commanded = press == abs(fit.held_force_n)
    x_rep = fit.reproduced_position - fit.pieces[0].position[0]
    f_dem = fit.pieces[0].force[:, axis]
    if omega > 0 and fit.force_commanded:
        stiffness = [0.0, 0.0, 0.0]
        stiffness[axis] = significant(omega)
        xzf = [0.0, 0.0, 0.0]
        xzf[axis] = significant(float(model.zero_force_position[axis]))
        fit.force = {
            "stiffness": stiffness,
            "zero_force_position": xzf,
            "zero_force_from": "first_contact",
            # never harder than the demonstration pressed
            "max_force": significant(max(peaks), 3),
        }
        rep_n = np.clip(omega * (xzf[axis] - x_rep[:, axis]), -max(peaks), max(peaks))
    else:
        f_d = press * np.sign(fit.held_force_n or 1.0) * n
        fit.force = {
            "wrench": [*(significant(float(v), 4) for v in f_d), 0.0, 0.0, 0.0],
            "frame": "task",
        }
        rep_n = np.full(len(x_rep), float(f_d[axis]))
    m = min(len(rep_n), len(f_dem))
    fit.rmse_force_n = float(np.sqrt(np.mean((rep_n[:m] - f_dem[:m]) ** 2)))
    rep = np.zeros((len(rep_n), 3))
    rep[:, axis] = rep_n
    fit.reproduced_force = rep


def significant(v: float, digits: int = 6) -> float:
    """A number rounded to ``digits`` significant digits, for the file."""
    v = float(v)
    if v == 0.0 or not math.isfinite(v):
        return 0.0 if not math.isfinite(v) else v
    return float(f"{v:.{digits}g}")
