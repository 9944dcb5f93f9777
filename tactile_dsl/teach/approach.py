"""P1 as taught: the demonstrated approach up to the contact point, carried on past it along
the approach to rest at the goal (:mod:`~tactile_dsl.teach.press`: DEPTH_FACTOR thresholds of
impedance force deep), and the guarded approach that meets the workpiece as the demonstration
did.

- The **contact point** is the tool tip where the contact began (the segmentation's onset,
  where the force ramp meets zero), the **contact velocity** the tip's mean velocity over the
  :data:`CONTACT_WINDOW_S` before it (noise averages out over that span, the approach's speed
  does not change much in it).
- The extension (:func:`~tactile_dsl.teach.extend.brake`) starts at the contact point with the
  contact velocity and comes to rest after travelling the depth d along the normal: it lasts
  T = 2 d / v_n (v_n the contact velocity along the normal), and the goal is the contact point
  + v T / 2, d along n.
- The guard (the language's ``approach``): at most the contact speed (at least
  :data:`MIN_GUARD_SPEED`, at most :data:`MAX_GUARD_SPEED`) over the last d + the stretch the
  demonstration itself approached slowly (at up to 1.5 × the contact speed) +
  :data:`GUARD_MARGIN_M` (a workpiece met that much earlier than demonstrated, as a task frame
  perceived a few mm off would put it, is still met at the demonstrated speed).
- A demonstration's first approach starts from wherever the tool was, its later ones from
  where the last retreat left it. Where the first starts more than :data:`REACH_TOLERANCE_M`
  from the later ones' (median) start, the group's P1 is fitted from the later approaches
  alone, which all start at rest from one place; the first run of the taught P1 starts from
  wherever the tool is too (the DMP generalises its start x0, eq. 6, and the guard slows its
  end to the contact speed whatever the distance).
- P1 fails on a timeout of :data:`TIMEOUT_FACTOR` × (λ + the guarded distance at the guard's
  speed): the longest it can take to reach its goal, twice over.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..compiled import FloatArray
from .extend import brake
from .fit import Piece
from .segment import Episode
from .structure import Taught

__all__ = [
    "CONTACT_WINDOW_S",
    "GUARD_MARGIN_M",
    "MAX_GUARD_SPEED",
    "MIN_GUARD_SPEED",
    "REACH_TOLERANCE_M",
    "TIMEOUT_FACTOR",
    "Guard",
    "contact_velocity",
    "guard_timeout",
    "p1_piece",
    "starts_elsewhere",
]

CONTACT_WINDOW_S = 0.2  # [s]
MIN_GUARD_SPEED = 0.001  # [m/s]
MAX_GUARD_SPEED = 0.01  # [m/s]: the language's default is 5 mm/s; a faster touch is a knock
GUARD_MARGIN_M = 0.005  # [m]
SLOW_FACTOR = 1.5  # the demonstration approached slowly at up to this times the contact speed
TIMEOUT_FACTOR = 2.0  # P1 fails after this times its λ and its guarded stretch's time
REACH_TOLERANCE_M = 0.005  # a first approach starting further than this from the others' ...


@dataclass(frozen=True)
class Guard:
    """The guarded approach of a taught P1: ``speed`` [m/s] over the last ``distance`` [m]."""

    speed: float
    distance: float


def contact_velocity(t: Taught, onset: int) -> FloatArray:
    """The tip's mean velocity (3,) [m/s] over the CONTACT_WINDOW_S before sample ``onset``."""
    k = max(1, min(onset, round(CONTACT_WINDOW_S / t.demo.dt)))
    pos = t.smoothed.position
    out: FloatArray = (pos[onset] - pos[onset - k]) / (k * t.demo.dt)
    return out


def p1_piece(
    t: Taught, index: int, ep: Episode, normal: FloatArray, depth: float
) -> tuple[Piece, Guard]:
    """P1 of episode ``ep`` (the ``index``-th of ``t``) as a piece to fit, carried on ``depth``
    [m] past the contact point along ``normal``, and the guard it asks for."""
    demo, sm = t.demo, t.smoothed
    a, c = ep.p1[0], ep.p2[0]
    v = contact_velocity(t, c)
    v_n = float(v @ normal)
    speed = float(np.linalg.norm(v))
    if v_n < MIN_GUARD_SPEED:
        # the demonstration met the surface sideways, or had stopped: on along the normal
        v = normal * MIN_GUARD_SPEED
        v_n = speed = MIN_GUARD_SPEED
    duration = 2.0 * depth / v_n
    ext = brake(sm.position[c], v, duration, demo.dt)
    position = np.vstack((sm.position[a : c + 1], ext))
    quaternion = np.vstack((sm.quaternion[a : c + 1], np.tile(sm.quaternion[c], (len(ext), 1))))
    # how far back from the contact the demonstration approached slowly
    slow = sm.speed[a : c + 1] <= SLOW_FACTOR * max(speed, MIN_GUARD_SPEED)
    fast = np.flatnonzero(~slow)
    first_slow = a + (int(fast[-1]) + 1 if len(fast) else 0)
    stretch = float(
        np.sum(np.linalg.norm(np.diff(sm.position[first_slow : c + 1], axis=0), axis=1))
    )
    guard = Guard(
        speed=float(np.clip(speed, MIN_GUARD_SPEED, MAX_GUARD_SPEED)),
        distance=depth + stretch + GUARD_MARGIN_M,
    )
    piece = Piece(
        source=demo.source,
        episode=index,
        start_s=float(demo.t[a]),
        end_s=float(demo.t[c]),
        dt=demo.dt,
        position=position,
        quaternion=quaternion,
        force=demo.wrench[a : c + 1, :3].copy(),
        held=np.zeros(3),
        extended_s=len(ext) * demo.dt,
    )
    return piece, guard


def guard_timeout(duration: float, guard: Guard) -> float:
    """P1's timeout [s] for λ = ``duration`` [s] and its ``guard``."""
    return TIMEOUT_FACTOR * (duration + guard.distance / guard.speed)


def starts_elsewhere(t: Taught, ep: Episode, start: FloatArray) -> bool:
    """Whether episode ``ep``'s approach starts more than REACH_TOLERANCE_M from ``start`` (3,)
    (the later approaches' start)."""
    first = t.smoothed.position[ep.p1[0]]
    return float(np.linalg.norm(first - start)) > REACH_TOLERANCE_M
