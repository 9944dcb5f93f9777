"""A sweep's numbers per cell: the success rate with its Wilson 95 % interval, the force
statistics and how often the limits acted.

The Wilson score interval (Wilson 1927) is used rather than the normal approximation because a
cell holds few runs and its rate is often 0 or 1, where the normal interval collapses to a
point; a run that raised or whose worker crashed counts as a failure (it did not succeed),
and is counted apart too.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

from .plan import Cell
from .record import RunRecord

__all__ = ["Z95", "CellStats", "cell_stats", "wilson"]

Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a rate of ``successes`` in ``n`` trials ((0, 1) when n
    is 0)."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    return (max(0.0, centre - half), min(1.0, centre + half))


def _mean(xs: Sequence[float]) -> float | None:
    return round(sum(xs) / len(xs), 4) if xs else None


@dataclass(frozen=True)
class CellStats:
    """One cell's runs: how many there are (``runs``) of how many planned, how many succeeded,
    the rate and its Wilson 95 % interval; how many raised (``errors``) or crashed; how many
    the sensing judged otherwise than the simulation's ground truth (``truth_disagrees``); the
    peak contact force [N] (mean and largest over the runs), P2's force-tracking RMS error [%
    of f_d] (mean over the runs that have one), the mean simulated time [s]; and per limit the
    runs in which it acted: the contact force above its limit, τ clipped to τ_max, the torque
    rate limited, and the runs a limit stopped (a guard, the timeout)."""

    cell: int
    values: dict[str, float]
    planned: int
    runs: int
    successes: int
    rate: float | None
    low: float
    high: float
    errors: int
    crashed: int
    truth_disagrees: int
    peak_force_mean_n: float | None
    peak_force_max_n: float | None
    tracking_rms_percent: float | None
    sim_time_mean_s: float | None
    over_force_limit_runs: int
    torque_clipped_runs: int
    torque_rate_clipped_runs: int
    limit_stopped_runs: int

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _one(cell: Cell, planned: int, recs: Sequence[RunRecord]) -> CellStats:
    summaries = [r.summary for r in recs if r.status == "done" and r.summary is not None]
    k = sum(r.success for r in recs)
    n = len(recs)
    lo, hi = wilson(k, n)
    peaks = [s["contact_force_n"]["max"] for s in summaries]
    tracking = [
        s["force_tracking"]["error_rms_percent"] for s in summaries if s.get("force_tracking")
    ]
    return CellStats(
        cell=cell.index,
        values=dict(cell.values),
        planned=planned,
        runs=n,
        successes=k,
        rate=round(k / n, 4) if n else None,
        low=round(lo, 4),
        high=round(hi, 4),
        errors=sum(r.status == "error" for r in recs),
        crashed=sum(r.status == "crashed" for r in recs),
        truth_disagrees=sum(
            1 for s in summaries if s.get("ground_truth") and not s["ground_truth"]["agrees"]
        ),
        peak_force_mean_n=_mean(peaks),
        peak_force_max_n=round(max(peaks), 4) if peaks else None,
        tracking_rms_percent=_mean(tracking),
        sim_time_mean_s=_mean([s["sim_time_s"] for s in summaries]),
        over_force_limit_runs=sum(
            1 for s in summaries if s["contact_force_n"].get("steps_over_limit", 0) > 0
        ),
        torque_clipped_runs=sum(1 for s in summaries if s["limits"]["torque_clipped_steps"] > 0),
        torque_rate_clipped_runs=sum(
            1 for s in summaries if s["limits"]["torque_rate_clipped_steps"] > 0
        ),
        limit_stopped_runs=sum(1 for s in summaries if str(s["reason"]).startswith("limits.")),
    )


def cell_stats(cells: Sequence[Cell], seeds: int, records: Iterable[RunRecord]) -> list[CellStats]:
    """Each cell's statistics over ``records`` (the plan's runs that have ended), ``seeds``
    runs planned per cell."""
    by_cell: dict[int, list[RunRecord]] = {c.index: [] for c in cells}
    for r in records:
        if r.cell in by_cell:
            by_cell[r.cell].append(r)
    return [_one(c, seeds, by_cell[c.index]) for c in cells]
