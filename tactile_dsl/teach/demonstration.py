"""A demonstration as teaching sees it: the tool tip's pose and the contact wrench on one uniform
time base, in the task frame, whatever it was recorded in (the sources:
:mod:`tactile_dsl.teach.sources`).

The wrench is the one the tool exerts on the workpiece (the sign of a desired force f_d: pressing
down is −z), torques about the tool tip. Quaternions (w, x, y, z), sign-continuous.

Every source is checked the same way (:func:`check_demonstration`): finite, uniformly sampled
without gaps, long enough, unit quaternions; each problem is a :class:`DemonstrationError` that
names the file and, where there is one, the time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..compiled import FloatArray
from ..errors import TskillError

__all__ = [
    "GAP_FACTOR",
    "MIN_DURATION_S",
    "Demonstration",
    "DemonstrationError",
    "check_demonstration",
]

MIN_DURATION_S = 0.5  # shorter than this is not a demonstration of anything [s]
GAP_FACTOR = 2.5  # a time step longer than this many nominal steps is a gap (a lost sample)


class DemonstrationError(TskillError):
    """A recording that cannot be taught from, and why."""


@dataclass(frozen=True)
class Demonstration:
    """Pose and wrench samples on one uniform time base, task frame."""

    source: str  # what it was read from (a path; for a bag, the topics too)
    t: FloatArray  # (N,) [s], starting at 0, uniform step dt
    position: FloatArray  # (N, 3) tool-tip position [m]
    quaternion: FloatArray  # (N, 4) tool-tip orientation (w, x, y, z)
    wrench: FloatArray  # (N, 6) the tool on the workpiece [N, Nm], about the tip
    scene: str | None = None  # the simulated scene it was recorded in, when known
    tool: dict[str, Any] | None = None  # the tool it was recorded with, when known
    meta: dict[str, Any] = field(default_factory=dict)  # anything else the source said

    @property
    def dt(self) -> float:
        """The sample period [s]: the median step (uniform once loaded, as
        :func:`~tactile_dsl.teach.sources.load_demonstration` resamples)."""
        return float(np.median(np.diff(self.t))) if len(self.t) > 1 else 0.0

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0

    @property
    def force(self) -> FloatArray:
        """|f| per sample [N]."""
        out: FloatArray = np.linalg.norm(self.wrench[:, :3], axis=1)
        return out


MAX_POSITION_M = 1e3  # [m]: a pose further from the world's origin is no Panda's
MAX_WRENCH = 1e5  # [N, Nm]: a thousand times the reflex thresholds


def check_demonstration(demo: Demonstration) -> Demonstration:
    """Raise :class:`DemonstrationError` for what teaching cannot use; return ``demo``."""
    src, t = demo.source, demo.t
    n = len(t)
    if n < 2:
        raise DemonstrationError(f"{src}: the recording has {n} sample(s): nothing to teach from")
    shapes = {"position": 3, "quaternion": 4, "wrench": 6}
    for name, width in shapes.items():
        arr = getattr(demo, name)
        if arr.shape != (n, width):
            raise DemonstrationError(
                f"{src}: {name} has shape {arr.shape}, expected ({n}, {width})"
            )
    for name, arr in (("t", t[:, None]), *((k, getattr(demo, k)) for k in shapes)):
        bad = ~np.isfinite(arr).all(axis=1)
        if bad.any():
            i = int(np.argmax(bad))
            at = f"t = {t[i]:.3f} s" if math.isfinite(t[i]) else f"sample {i}"
            raise DemonstrationError(
                f"{src}: {name} is not finite (NaN or inf) at {at}, {int(bad.sum())} sample(s) in "
                "all: a recording with holes cannot be taught from"
            )
    for name, limit, unit in (("position", MAX_POSITION_M, "m"), ("wrench", MAX_WRENCH, "N, Nm")):
        far = np.abs(getattr(demo, name)).max(axis=1) > limit
        if far.any():
            i = int(np.argmax(far))
            raise DemonstrationError(
                f"{src}: {name} beyond {limit:g} {unit} at t = {t[i]:.3f} s, "
                f"{int(far.sum())} sample(s) in all: no Panda demonstration reaches that (a "
                "damaged recording, or another unit?)"
            )
    steps = np.diff(t)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0))
        raise DemonstrationError(f"{src}: time does not increase at t = {t[i]:.6f} s")
    dt = float(np.median(steps))
    gaps = steps > GAP_FACTOR * dt
    if gaps.any():
        i = int(np.argmax(gaps))
        raise DemonstrationError(
            f"{src}: a gap of {steps[i]:.4f} s at t = {t[i]:.3f} s (the samples are {dt:.4f} s "
            f"apart elsewhere; {int(gaps.sum())} gap(s) in all): the demonstration is incomplete"
        )
    if demo.duration < MIN_DURATION_S:
        raise DemonstrationError(
            f"{src}: {demo.duration:.3f} s long, too short to teach from (at least "
            f"{MIN_DURATION_S:g} s)"
        )
    norms = np.linalg.norm(demo.quaternion, axis=1)
    if np.any(np.abs(norms - 1.0) > 1e-3):
        i = int(np.argmax(np.abs(norms - 1.0) > 1e-3))
        raise DemonstrationError(
            f"{src}: the orientation at t = {t[i]:.3f} s is not a unit quaternion "
            f"(norm {norms[i]:.4f})"
        )
    return demo
