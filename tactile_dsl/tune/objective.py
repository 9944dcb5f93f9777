"""What ``tskill tune`` minimises, measured on a candidate's runs (never modelled).

Each objective maps a candidate's run records to a key that sorts best first; candidates are
compared by their keys alone (CMA-ES is comparison-based: it is told each generation's ranks,
so a lexicographic objective needs no weights). The :data:`OBJECTIVES` registry:

- ``lexicographic`` (the default): the success rate first, and among equal rates the sensed
  criterion's mean progress (how far each run got towards its success criterion: the value
  over the target, at most 1, a run that raised 0; to 0.001), then P2's force-tracking RMS
  error [% of f_d, to 0.1 %], then the mean simulated time [s, to 0.1 s]. The progress is the
  success rate made continuous: a success rate is flat (0 everywhere) until a candidate
  succeeds once, and a narrow band of θ that succeeds (the press's force held within 9-11 N
  under a noisy wrench) is found by following it, where the tracking error points elsewhere;
- ``success``: the success rate alone; ``tracking``: the tracking error alone (a candidate
  whose runs have no P2 long enough to judge sorts last); ``time``: the time alone.

A run that raised or crashed is a failed run with no tracking and no time. P2's tracking counts
only where the force was meant to be tracked (ρ_frc's mean at least
:data:`~tactile_dsl.run.tracking.RHO_TRACKING`): where eq. 16 fades the force out by design (the
lever's lift), its error says nothing of the θ.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from ..run.tracking import RHO_TRACKING
from ..sweep.record import RunRecord

__all__ = ["OBJECTIVES", "Measured", "Objective", "measure"]

Key = tuple[float, ...]


@dataclass(frozen=True)
class Measured:
    """A candidate's runs in numbers: successes of runs, the criterion's mean progress [0-1]
    (0 for a skill without a criterion), the mean P2 tracking RMS error [%]
    over the runs that tracked a force (nan: none did), the mean simulated time [s] (nan: none
    ran)."""

    successes: int
    runs: int
    progress: float
    tracking_percent: float
    time_s: float

    @property
    def rate(self) -> float:
        return self.successes / self.runs if self.runs else 0.0


def measure(records: Sequence[RunRecord]) -> Measured:
    """The numbers of ``records``."""
    done = [r.summary for r in records if r.status == "done" and r.summary is not None]
    tracking = [
        s["force_tracking"]["error_rms_percent"]
        for s in done
        if s.get("force_tracking") and s["force_tracking"]["rho_mean"] >= RHO_TRACKING
    ]
    times = [s["sim_time_s"] for s in done]
    progress = [_progress(s) for s in done] + [0.0] * (len(records) - len(done))
    return Measured(
        successes=sum(r.success for r in records),
        runs=len(records),
        progress=sum(progress) / len(progress) if progress else 0.0,
        tracking_percent=sum(tracking) / len(tracking) if tracking else math.nan,
        time_s=sum(times) / len(times) if times else math.nan,
    )


def _progress(summary: dict[str, Any]) -> float:
    """How far a run got towards its success criterion, 0 to 1 (1 when it held)."""
    c = summary.get("criterion")
    if not c:
        return 0.0
    if c["held"]:
        return 1.0
    value, target = c.get("value"), c.get("target")
    if value is None or not target:
        return 0.0
    return min(max(float(value) / float(target), 0.0), 1.0)


def _last(x: float, digits: int) -> float:
    """``x`` rounded, nan sorting last."""
    return math.inf if math.isnan(x) else round(x, digits)


class Objective(ABC):
    """An objective: a key of a candidate's numbers, smaller is better."""

    name: str = ""
    description: str = ""

    @abstractmethod
    def key(self, m: Measured) -> Key: ...


class Lexicographic(Objective):
    name = "lexicographic"
    description = "success rate (ties: the criterion's progress), then P2 force tracking, then time"

    def key(self, m: Measured) -> Key:
        return (
            -m.rate,
            -round(m.progress, 3),
            _last(m.tracking_percent, 1),
            _last(m.time_s, 1),
        )


class Success(Objective):
    name = "success"
    description = "success rate (ties: the criterion's progress)"

    def key(self, m: Measured) -> Key:
        return (-m.rate, -round(m.progress, 3))


class Tracking(Objective):
    name = "tracking"
    description = "P2 force-tracking error"

    def key(self, m: Measured) -> Key:
        return (_last(m.tracking_percent, 1),)


class Time(Objective):
    name = "time"
    description = "time taken"

    def key(self, m: Measured) -> Key:
        return (_last(m.time_s, 1),)


OBJECTIVES: Mapping[str, Objective] = MappingProxyType(
    {o.name: o for o in (Lexicographic(), Success(), Tracking(), Time())}
)
"""The objectives ``--objective`` may name."""
