"""Segmenting a demonstration into P1–P3 by contact.

The contact force is low-pass filtered (each force axis averaged over a centred window, so the
norm of noise shrinks with the window's √length instead of biasing it), then thresholded with
hysteresis: contact begins where the filtered |f| rises above ``f_on`` and ends where it falls
below ``f_off`` < ``f_on``. Episodes and gaps shorter than ``min_duration`` are bounces and
merged away. The thresholds adapt to the recording: above the free-motion noise floor (a robust
spread estimate over the samples below the median) and a fraction of the peak contact force.

Each contact episode k gives a P2 (apply force), from the contact's onset to where its motion
comes to rest before the contact ends (a DMP ends at rest at its goal), while still pressing
(the easing off of the force that ends a contact is breaking it); before it, from the end
of the previous retreat (or the start), its P1 (establish contact); after it, from there until
the tool has backed away furthest before the next approach, at rest or turning back (or, the
last, until it comes to rest), its P3 (break contact). The motion is read smoothed
(:mod:`~tactile_dsl.teach.smoothing`), "at rest" above the speed its noise alone leaves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..compiled import FloatArray
from .demonstration import Demonstration, DemonstrationError
from .filters import moving_average
from .smoothing import STILL_SPEED, Smoothed, smooth

__all__ = ["Episode", "Segmentation", "segment"]

FILTER_S = 0.05  # the force filter's window [s]
MIN_DURATION_S = 0.1  # shorter contacts or gaps are bounces [s]
MIN_ON_N = 0.2  # the contact threshold is never below this [N]
PEAK_FRACTION = 0.1  # ... nor below this fraction of the peak filtered force
NOISE_SIGMAS = 8.0  # ... nor below the free-motion noise floor plus this many σ
RAMP_S = 0.5  # a contact's force ramp is looked for this far from its threshold crossing [s]
STILL_TURN_RATE = 1e-2  # the tool counts as still below this turn rate [rad/s]
REST_SEARCH_S = 1.0  # P2 ends at its least motion within this of the contact's end [s]
REST_SLACK = 0.01  # ... the latest sample within this of the least activity ...
EASE_SHARE = 0.5  # ... while the force is still at least this share of the contact's median
FAR_M = 5e-4  # P3 ends at its least motion within this of its furthest retreat [m]


@dataclass(frozen=True)
class Episode:
    """Sample index ranges [start, end) of one P1–P2–P3 cycle."""

    p1: tuple[int, int]
    p2: tuple[int, int]
    p3: tuple[int, int]


@dataclass(frozen=True)
class Segmentation:
    episodes: tuple[Episode, ...]
    f_on: float  # [N]
    f_off: float  # [N]
    filtered: FloatArray  # (N,) the filtered |f| the thresholds act on [N]
    noise_n: float  # the free-motion noise floor's σ of the filtered |f| [N]


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) of the runs of True in ``mask``."""
    d = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(), strict=True))


def _hysteresis(f: FloatArray, on: float, off: float) -> np.ndarray:
    """In contact from a sample above ``on`` until one below ``off`` (each sample takes the
    state of the last threshold crossed, out of contact before any)."""
    event = np.where(f > on, 1, np.where(f < off, 0, -1))
    last = np.maximum.accumulate(np.where(event >= 0, np.arange(len(f)), -1))
    state: np.ndarray = (last >= 0) & (event[np.maximum(last, 0)] == 1)
    return state


def _edge(f: FloatArray, idx: np.ndarray, base: float) -> float | None:
    """Where the line fitted to ``f`` over the samples ``idx`` meets ``base`` (a sample index,
    fractional), or None if the force does not change along it."""
    if len(idx) < 5:
        return None
    x = idx.astype(float)
    slope, icpt = np.polyfit(x, f[idx], 1)
    if abs(slope) < 1e-9:
        return None
    return float((base - icpt) / slope)


def _refine(
    f: FloatArray, on: int, off: int, f_on: float, floor: float, dt: float
) -> tuple[int, int]:
    """Move a contact's threshold crossings towards where its force ramp, extrapolated as a
    line, meets zero, so that the boundaries depend neither on the threshold nor much on the
    noise (zero-mean noise, averaged, leaves the ramp's line where it is). The start never moves
    before the last sample at the free-motion level (``floor``): a touch-down makes the force
    jump, and the line of the press that follows meets zero before the contact began; the end
    of a contact is eased off along a ramp to zero, under the noise."""
    reach = max(2, round(RAMP_S / dt))
    lo, hi = max(0, on - reach), min(len(f), off + reach)
    band = (f >= f_on) & (f <= 2.0 * f_on)
    rise = np.flatnonzero(band[on : min(off, on + reach)]) + on
    fall = np.flatnonzero(band[max(on, off - reach) : off]) + max(on, off - reach)
    free_before = np.flatnonzero(f[lo:on] <= floor)
    first = lo + int(free_before[-1]) + 1 if len(free_before) else lo
    start = _edge(f, rise, 0.0)
    end = _edge(f, fall, 0.0)
    new_on = on if start is None else int(np.clip(round(start), first, on))
    new_off = off if end is None else int(np.clip(round(end) + 1, off, hi))
    return new_on, max(new_off, new_on + 2)


def _activity(sm: Smoothed, still_speed: float) -> FloatArray:
    """How much the tool moves at each sample: its speed above ``still_speed`` (what noise
    alone leaves) and its turn rate above STILL_TURN_RATE, each against its 95th percentile
    over the demonstration: 0 at rest, however noisy the rest."""
    v = max(float(np.percentile(sm.speed, 95)), STILL_SPEED)
    w = max(float(np.percentile(sm.turn_rate, 95)), STILL_TURN_RATE)
    out: FloatArray = (
        np.maximum(sm.speed - still_speed, 0.0) / v
        + np.maximum(sm.turn_rate - STILL_TURN_RATE, 0.0) / w
    )
    return out


def segment(
    demo: Demonstration, min_duration: float = MIN_DURATION_S, smoothed: Smoothed | None = None
) -> Segmentation:
    """Contact episodes of ``demo`` (its motion read through ``smoothed``, by default
    :func:`~tactile_dsl.teach.smoothing.smooth`'s); raises :class:`DemonstrationError` if there
    is none."""
    dt = demo.dt
    n_filter = max(1, round(FILTER_S / dt))
    f = np.linalg.norm(moving_average(demo.wrench[:, :3], n_filter), axis=1)
    peak = float(np.percentile(f, 99.5))
    # the free-motion level: the samples well below the peak, counted from the lowest fifth (a
    # demonstration may be in contact most of the time); the threshold never above half the peak
    p20 = float(np.percentile(f, 20))
    low = f[f <= p20 + 0.25 * (peak - p20)]
    base = float(np.median(low)) if len(low) else 0.0
    sigma = float(1.4826 * np.median(np.abs(low - base))) if len(low) else 0.0
    f_on = min(
        max(MIN_ON_N, PEAK_FRACTION * peak, base + NOISE_SIGMAS * sigma),
        max(MIN_ON_N, 0.5 * peak),
    )
    f_off = 0.5 * f_on + 0.5 * (base + 3.0 * sigma) if base + 3.0 * sigma < f_on else 0.8 * f_on
    if peak < f_on:
        raise DemonstrationError(
            f"{demo.source}: no contact in the demonstration: the contact force never rises "
            f"above {f_on:.2f} N (its peak is {peak:.2f} N, the noise {sigma:.2f} N): nothing to "
            "teach P2 from"
        )
    state = _hysteresis(f, f_on, f_off)
    k = max(1, round(min_duration / dt))
    # bridge short gaps, then drop short contacts
    for a, b in _runs(~state):
        if a > 0 and b < len(state) and b - a < k:
            state[a:b] = True
    for a, b in _runs(state):
        if b - a < k:
            state[a:b] = False
    contacts = _runs(state)
    if not contacts:
        raise DemonstrationError(
            f"{demo.source}: no contact lasts {min_duration:g} s (the force rises above "
            f"{f_on:.2f} N only in bounces): nothing to teach P2 from"
        )
    if contacts[0][0] == 0:
        raise DemonstrationError(
            f"{demo.source}: the demonstration starts in contact (|f| = {f[0]:.2f} N): P1 "
            "(establishing contact) cannot be taught from it"
        )
    floor = base + 2.0 * sigma
    contacts = [_refine(f, on, off, f_on, floor, dt) for on, off in contacts]
    # refined ramps of neighbouring contacts may overlap (a noisy force between close
    # contacts): those are one contact
    merged: list[tuple[int, int]] = []
    for on, off in contacts:
        if merged and on <= merged[-1][1] + 2:
            merged[-1] = (merged[-1][0], max(off, merged[-1][1]))
        else:
            merged.append((on, off))
    contacts = merged
    sm = smoothed if smoothed is not None else smooth(demo)
    still_speed = sm.still_speed
    moving = (sm.speed > still_speed) | (sm.turn_rate > STILL_TURN_RATE)
    activity = _activity(sm, still_speed)
    episodes: list[Episode] = []
    start = 0
    for i, (on, off) in enumerate(contacts):
        nxt = contacts[i + 1][0] if i + 1 < len(contacts) else len(state)
        # P2 ends where its motion comes to rest before the contact ends (a DMP ends at rest
        # at its goal): the least motion over its last REST_SEARCH_S (the easing off that
        # follows is P3's)
        reach = min(round(REST_SEARCH_S / dt), (off - on) // 3)
        p2_end = off
        # still pressing: the easing off at the end (the force falling where the tool rests)
        # breaks contact, P3's
        pressing = f[off - reach : off] >= EASE_SHARE * float(np.median(f[on:off]))
        if reach and pressing.any():
            window = np.where(pressing, activity[off - reach : off], np.inf)
            # the latest of the least-moving samples (a P2 at rest to its end keeps its end)
            least = np.flatnonzero(window <= window.min() + REST_SLACK)
            p2_end = off - reach + int(least[-1]) + 1
        # P3: until the tool has backed away furthest from where contact ended, before the
        # next approach: where it comes to rest (or turns back) among the samples within
        # FAR_M of the furthest
        away = np.linalg.norm(sm.position[off:nxt] - sm.position[off - 1], axis=1)
        if len(away):
            near = np.flatnonzero(away >= away.max() - FAR_M)
            p3_end = off + int(near[np.argmin(activity[off + near])]) + 1
        else:
            p3_end = off
        if i + 1 == len(contacts):  # the last retreat: until the tool comes to rest
            going = np.flatnonzero(moving[off:p3_end])
            p3_end = off + int(going[-1]) + 2 if len(going) else p3_end
            p3_end = min(p3_end, len(state))
        # P1: from where the tool starts moving (the first approach) or from the previous P3
        p1_start = start
        if i == 0:
            first = np.flatnonzero(moving[:on])
            p1_start = max(0, int(first[0]) - 1) if len(first) else 0
        p2_end = max(p2_end, on + 2)
        episodes.append(Episode((p1_start, on), (on, p2_end), (p2_end, max(p3_end, p2_end + 2))))
        start = p3_end
    return Segmentation(tuple(episodes), f_on, f_off, f, sigma)
