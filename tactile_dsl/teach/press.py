"""How a taught skill presses: the surface normal, the force P2 held along it, P1's contact
threshold and how far past the contact point P1 aims (the seed's §4.1: P1 establishes
contact, P2 applies the force profile along the normal, the motion does the rest).

- The **held force** of a P2 segment is the median of its force low-pass filtered first (the
  held plateau, whatever the noise; noise widens the plateau's peak, and the median of the
  widened distribution slides towards the on and off ramps).
- The **normal** n is the task frame's axis nearest the held force's direction, signed as the
  force (the tool on the workpiece: pressing down is −z). The taught force acts along n only:
  a drag the demonstration shows along the surface (a blade drawn through material) is the
  motion's, left to the impedance, never commanded.
- P1's **threshold** is :data:`THRESHOLD_SHARE` of the force held along n (met once the press
  is well on, long before P2's force), never below :data:`THRESHOLD_FLOOR_N`: a Panda's
  external-wrench estimate is off by up to about 2 N at rest (datasheet: 0.8 N accuracy;
  1.4–2.2 N offsets that change with the configuration, franka_ros issue 404), so a lower
  threshold could fire in the air.
- P2 has **lost contact** when the force stays below :data:`LOST_SHARE` of the held force (at
  least :data:`LOST_MIN_N`) for :data:`LOST_FOR_S`: well under the press, and long enough that
  a ripple of the held force (a blade's drawn edge, a screw's thread) is not a loss.
- P2 **commands** the held force, but at least :data:`THRESHOLD_FLOOR_N`: a lighter press
  (a lid carried with a fraction of a newton) could not be told from the estimate's bias, and a
  force loop on it would chase the bias; the excess is harmless, eq. (16)'s ρ_frc fading it
  once the tool runs δ_frc ahead of its motion.
- P1 aims :data:`DEPTH_FACTOR` × threshold / k_n past the contact point along n (k_n the
  translational stiffness along n), plus the perception's margin at the contact point
  (:func:`~tactile_dsl.teach.perception.perception_margin`): at rest there, the impedance alone
  presses with that many times the threshold, so the threshold is met quasi-statically even by
  a surface the perceived task frame puts as far off as a camera's estimate may be, and then
  (1 − 1/DEPTH_FACTOR) of the impedance's depth further still.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..compiled import FloatArray
from .demonstration import Demonstration
from .filters import moving_average
from .perception import perception_margin

__all__ = [
    "DEPTH_FACTOR",
    "FILTER_SAMPLES",
    "LOST_FOR_S",
    "LOST_MIN_N",
    "LOST_SHARE",
    "THRESHOLD_FLOOR_N",
    "THRESHOLD_SHARE",
    "Press",
    "commanded_force",
    "contact_lost_below",
    "held_force",
    "normal_of",
    "p1_depth",
    "p1_threshold",
]

FILTER_SAMPLES = 50  # the force is filtered over this many samples before its median
THRESHOLD_SHARE = 0.4  # P1's threshold: this share of the force P2 held along the normal
THRESHOLD_FLOOR_N = 2.0  # ... and never below this [N] (see the module docstring)
DEPTH_FACTOR = 3.0  # P1 aims this many thresholds' worth of impedance force past contact
LOST_SHARE = 0.2  # P2 has lost contact below this share of its held force ...
LOST_MIN_N = 0.1  # ... never below this [N] ...
LOST_FOR_S = 0.1  # ... for this long [s]


@dataclass(frozen=True)
class Press:
    """How a group of episodes presses: the normal n (3,), the force held along it [N], P1's
    threshold from it [N] and P1's depth past the contact point [m]."""

    normal: FloatArray
    held_n: float
    threshold: float
    depth: float


def held_force(demo: Demonstration, span: tuple[int, int]) -> FloatArray:
    """The force (3,) [N] held over the samples [a, b): the median of the filtered force."""
    a, b = span
    f = demo.wrench[a:b, :3]
    out: FloatArray = np.median(moving_average(f, min(FILTER_SAMPLES, len(f))), axis=0)
    return out


def normal_of(force: FloatArray) -> FloatArray:
    """The task frame's axis (3,) nearest the direction of ``force``, signed as it (+z for no
    force at all)."""
    k = int(np.argmax(np.abs(force)))
    out = np.zeros(3)
    out[k] = 1.0 if force[k] >= 0 else -1.0
    if not np.any(force):
        out[:] = (0.0, 0.0, 1.0)
    return out


def p1_threshold(held_along_normal: float) -> float:
    """P1's force_above threshold along the normal [N], from the force P2 held along it."""
    return max(THRESHOLD_FLOOR_N, THRESHOLD_SHARE * abs(held_along_normal))


def p1_depth(threshold: float, stiffness_along_normal: float, reach_m: float = 0.0) -> float:
    """How far past the contact point P1 aims [m]: DEPTH_FACTOR thresholds over the stiffness
    along the normal [N/m], plus the perception's margin at a contact point ``reach_m`` [m] from
    the task frame's origin."""
    if not (math.isfinite(stiffness_along_normal) and stiffness_along_normal > 0):
        raise ValueError("the stiffness along the normal must be positive")
    return DEPTH_FACTOR * threshold / stiffness_along_normal + perception_margin(reach_m)


def commanded_force(held_along_normal: float) -> float:
    """The press P2 commands along the normal [N]: the force it held, at least
    THRESHOLD_FLOOR_N (a lighter one could not be told from the wrench estimate's bias; eq.
    16's ρ_frc fades the excess once the tool runs δ_frc ahead of its motion)."""
    return max(THRESHOLD_FLOOR_N, abs(held_along_normal))


def contact_lost_below(held_along_normal: float) -> float:
    """P2's contact_lost ``force_below`` [N], from the force it held along the normal (not the
    commanded one: a light workpiece pushes back with no more than it held, however hard P2
    presses)."""
    return max(LOST_MIN_N, LOST_SHARE * abs(held_along_normal))
