"""What a skill taught without a template succeeds by, and the limits it runs within, from the
demonstrations alone.

**Success** is the state the demonstrations ended in, in terms the robot senses (a
``displacement`` criterion: the tip's travel in contact since the first contact, along the
normal n of the taught press), never a fraction of it:

- the axis is ±n, whichever way the tip went further in contact (a screw's head rises against
  the bit's press, a blade sinks along it, a hook lifts along its pull);
- counted only while pressed with at least :data:`MIN_FORCE_SHARE` of the held force, where
  that is at least P1's threshold floor (a Panda's wrench estimate can read a couple of N in
  the air); a lighter task (a lid carried with a fraction of a newton) counts where the taught
  P2's contact switch (eq. 9) holds contact, at its contact-lost force;
- where the tip travelled at least :data:`SPAN_MIN_M` across the surface in contact (a cut
  along a line), the travel must be reached over that span, less :data:`SPAN_MARGIN_M` at each
  end, in 1 mm bins; the level is the least over its bins;
- the level is what every demonstration reached, less the sensing's uncertainty:
  :data:`SENSE_TOLERANCE_M` (the tip pressed into the workpiece, the wrench's noise near the
  force bound) plus the extent e of the tip's travel in contact times sin
  :data:`PERCEPTION_ANGLE_DEG` (the travel is read in a task frame a camera perceives; turned by
  that angle, a travel of e reads up to e sin θ off);
- a repeated block runs on ``after_success`` more times: as many as the demonstration ran
  after its travel first reached the level (the operator's own margin), or, if more, as many
  as cover the uncertainty at the demonstrated travel per repetition, plus one (the level may
  be sensed that much early).

The simulation's **check** is the scene's own definition of a done task
(:class:`~tactile_dsl.scene_catalog.TaskDone`), not what the demonstration reached.

**Limits**: the contact force at most twice the demonstrated peak or the peak +
:data:`FORCE_MARGIN_N` (whichever is higher; the realistic wrench's bias and a first touch's
spike sit on top of the press), and :data:`REFLEX_MARGIN_N` under the reflex threshold at
most; the workspace the demonstrations' box + :data:`WORKSPACE_MARGIN_M`; the speeds twice the
demonstrated peaks (not above the language's defaults); the timeout :data:`TIMEOUT_FACTOR` ×
the longest demonstration; the block's ``max_count`` :data:`COUNT_FACTOR` × the most
repetitions demonstrated, rounded up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..compiled import FloatArray
from ..errors import TskillError
from ..language.schema.skill import Limits
from ..policy.blending import CONTACT_FORCE_N
from ..policy.contact_switch import HYSTERESIS_N
from ..scene_catalog import SCENES, resolve_settings
from .filters import moving_average
from .fit import PrimitiveFit, significant
from .perception import PERCEPTION_ANGLE_DEG
from .press import THRESHOLD_FLOOR_N
from .segment import FILTER_S
from .structure import Structure, Taught

__all__ = [
    "COUNT_FACTOR",
    "FORCE_MARGIN_N",
    "MIN_FORCE_SHARE",
    "PERCEPTION_ANGLE_DEG",
    "REFLEX_MARGIN_N",
    "SENSE_TOLERANCE_M",
    "SPAN_MARGIN_M",
    "SPAN_MIN_M",
    "TIMEOUT_FACTOR",
    "WORKSPACE_MARGIN_M",
    "TaughtSuccess",
    "taught_check",
    "taught_limits",
    "taught_success",
]

MIN_FORCE_SHARE = 0.6
SPAN_MIN_M = 0.02
SPAN_MARGIN_M = 0.008
BIN_M = 0.001
SENSE_TOLERANCE_M = 1.5e-4
FORCE_MARGIN_N = 5.0
REFLEX_MARGIN_N = 2.0
WORKSPACE_MARGIN_M = 0.02
TIMEOUT_FACTOR = 2.0
COUNT_FACTOR = 1.5


@dataclass
class TaughtSuccess:
    """The criterion (the skill file's ``success``), the block's ``after_success`` and the
    lines that say how each number was derived."""

    criterion: dict[str, Any]
    after_success: int
    notes: list[str] = field(default_factory=list)


def _filtered_force(t: Taught) -> FloatArray:
    n = max(1, round(FILTER_S / t.demo.dt))
    out: FloatArray = np.linalg.norm(moving_average(t.demo.wrench[:, :3], n), axis=1)
    return out


@dataclass(frozen=True)
class _Travel:
    first: int  # the first contact's sample
    along: FloatArray  # (N,) travel along ±n from the first contact [m]
    pressed: np.ndarray  # (N,) bool: counted
    extent: float  # [m]


def _travel(t: Taught, axis: FloatArray, min_force: float | None) -> _Travel:
    """The travel along ``axis`` from the first contact, counted at ≥ ``min_force`` or, without
    one, where the taught skill's contact switch (eq. 9) would hold contact: in P2 wherever the
    demonstration was in contact (the taught P2 presses at least as hard), elsewhere at ≥ the
    switch's default; the first contact where the switch first turns on."""
    force = _filtered_force(t)
    onset = t.segmentation.episodes[0].p2[0]
    # from the segmentation's first contact on: its thresholds sit above the force's noise,
    # the switch's fixed one need not (3 N of noise crosses it in the air)
    on = np.flatnonzero(force[onset:] >= CONTACT_FORCE_N + HYSTERESIS_N)
    first = onset + int(on[0]) if len(on) else onset
    pos = t.smoothed.position
    if min_force is not None:
        pressed = force >= min_force
    else:
        bound = np.full(len(force), CONTACT_FORCE_N)
        for ep in t.segmentation.episodes:
            bound[ep.p2[0] : ep.p2[1]] = t.segmentation.f_off
        pressed = force >= bound
    pressed[:first] = False
    rel = pos - pos[first]
    extent = float(np.max(np.linalg.norm(rel[pressed], axis=1))) if pressed.any() else 0.0
    return _Travel(first, rel @ axis, pressed, extent)


def taught_success(
    taught: list[Taught], structure: Structure, normal: FloatArray, held_n: float
) -> TaughtSuccess:
    """The success criterion of the demonstrations (see the module docstring)."""
    min_force = significant(max(MIN_FORCE_SHARE * abs(held_n), THRESHOLD_FLOOR_N), 3)
    # the direction: along or against n, whichever the first demonstration went further
    probe = _travel(taught[0], normal, min_force)
    ahead = probe.along[probe.pressed]
    if not len(ahead):
        raise TskillError(
            f"{taught[0].demo.source}: the demonstration never pressed with "
            f"{min_force or CONTACT_FORCE_N:g} N: no travel in contact to sense "
            "its success by; give a template skill (--template FILE) with a success criterion"
        )
    sign = 1.0 if ahead.max() >= -ahead.min() else -1.0
    axis = sign * normal
    levels, tolerances, spans = [], [], []
    travels = []
    for t in taught:
        tr = _travel(t, axis, min_force)
        travels.append(tr)
        pos = t.smoothed.position
        idx = np.flatnonzero(tr.pressed)
        rel = pos[idx] - pos[tr.first]
        # across the surface: the task axis (not n's) the tip travelled along furthest
        across = [k for k in range(3) if normal[k] == 0]
        ptp = [float(np.ptp(rel[:, k])) for k in across]
        k_span = across[int(np.argmax(ptp))]
        tol = SENSE_TOLERANCE_M + tr.extent * math.sin(math.radians(PERCEPTION_ANGLE_DEG))
        tolerances.append(tol)
        if max(ptp) >= SPAN_MIN_M:
            coord = pos[idx, k_span]
            direction = 1.0 if coord[-1] >= coord[0] else -1.0
            c = direction * coord
            lo, hi = c[0] + SPAN_MARGIN_M, c.max() - SPAN_MARGIN_M
            bins = np.floor((c - lo) / BIN_M).astype(int)
            n_bins = max(1, math.floor((hi - lo) / BIN_M))
            best = np.full(n_bins, -np.inf)
            inside = (bins >= 0) & (bins < n_bins)
            np.maximum.at(best, bins[inside], tr.along[idx][inside])
            levels.append(float(best.min()))
            spans.append((k_span, direction, lo, lo + n_bins * BIN_M))
        else:
            levels.append(float(tr.along[idx].max()))
    tol = max(tolerances)
    level = min(levels) - tol
    if level <= 0:
        raise TskillError(
            f"{taught[0].demo.source}: the demonstration's tip travelled only "
            f"{min(levels) * 1e3:.2f} mm in contact, within the sensing's uncertainty "
            f"({tol * 1e3:.2f} mm): no progress to sense its success by; give a template skill "
            "(--template FILE) with a success criterion"
        )
    crit: dict[str, Any] = {
        "kind": "displacement",
        "axis": [significant(float(v)) + 0.0 for v in axis],
        "at_least": significant(level, 3),
        "from": "first_contact",
        "in_contact": True,
    }
    if min_force is not None:
        crit["min_force"] = min_force
    notes = [
        f"success: the tip's travel in contact along {crit['axis']} since the first contact, "
        f"{min(levels) * 1e3:.3f} mm demonstrated"
        + (" (the least over the span's bins)" if spans else "")
        + f", less {tol * 1e3:.3f} mm of sensing uncertainty ({SENSE_TOLERANCE_M * 1e3:g} mm + "
        f"its {max(t.extent for t in travels) * 1e3:.1f} mm extent × sin "
        f"{PERCEPTION_ANGLE_DEG:g}°)"
        + (f"; counted pressed at ≥ {min_force:g} N" if min_force is not None else "")
    ]
    if spans:
        k_span, direction, lo, hi = min(spans, key=lambda s: s[3] - s[2])
        span_axis = [0.0, 0.0, 0.0]
        span_axis[k_span] = direction
        crit["over"] = {
            "axis": span_axis,
            "from": significant(lo, 4),
            "to": significant(hi, 4),
            "bin": BIN_M,
        }
        notes.append(
            f"success over the tip's path across the surface, {SPAN_MARGIN_M * 1e3:g} mm in from "
            "each end of the demonstrated one"
        )
    after = 0
    block = structure.block
    if block is not None:
        operator = 0
        for d, (t, tr) in enumerate(zip(taught, travels, strict=True)):
            eps = [e for dd, e in structure.groups[block].members if dd == d]
            reached = np.where(tr.pressed, tr.along, -np.inf)
            for j, e in enumerate(eps):
                end = t.segmentation.episodes[e].p2[1]
                if reached[:end].max() >= level:
                    operator = max(operator, len(eps) - 1 - j)
                    break
        # the repetitions it takes to cover the sensing's uncertainty at the demonstrated rate
        per_repetition = min(levels) / max(structure.groups[block].counts)
        cover = math.ceil(tol / per_repetition) + 1
        after = max(operator, cover)
        notes.append(
            f"after_success {after}: the larger of the {operator} repetition(s) the "
            "demonstration made after its travel first reached that level and the "
            f"{cover} that cover the {tol * 1e3:.3f} mm uncertainty at the demonstrated "
            f"{per_repetition * 1e3:.3f} mm per repetition, plus one"
        )
    return TaughtSuccess(crit, after, notes)


def taught_check(
    taught: list[Taught], simulation: dict[str, Any] | None = None
) -> dict[str, Any] | None:
    """The simulation's ground-truth check: the scene's definition of a done task, in the
    demonstration's scene (else ``simulation``'s, a ``--tool`` file's section)."""
    demo = taught[0].demo
    sim = simulation or {}
    entry = SCENES.get(demo.scene or str(sim.get("scene", "")))
    if entry is None or entry.done is None:
        return None
    given = demo.meta.get("settings") or sim.get("settings") or {}
    settings = resolve_settings(entry.name, {k: float(v) for k, v in given.items()})
    return {"metric": entry.done.metric, "at_least": significant(entry.done.at_least(settings))}


def taught_limits(
    taught: list[Taught], fits: list[PrimitiveFit], block_counts: tuple[int, ...] | None
) -> tuple[dict[str, Any], int | None, list[str]]:
    """The skill's ``limits``, the block's ``max_count`` (None without a block) and the notes."""
    defaults = Limits()
    peak = max(float(np.percentile(_filtered_force(t), 99.9)) for t in taught)
    force = min(max(2.0 * peak, peak + FORCE_MARGIN_N), defaults.reflex_force - REFLEX_MARGIN_N)
    pts = [t.smoothed.position for t in taught] + [f.goal_position[None, :] for f in fits]
    box = np.vstack(pts)
    lo = box.min(axis=0) - WORKSPACE_MARGIN_M
    hi = box.max(axis=0) + WORKSPACE_MARGIN_M
    speed = max(float(np.percentile(t.smoothed.speed, 99.9)) for t in taught)
    turn = max(float(np.percentile(t.smoothed.turn_rate, 99.9)) for t in taught)
    longest = max(t.demo.duration for t in taught)
    limits: dict[str, Any] = {
        "max_contact_force": significant(force, 3),
        "max_tool_speed": significant(min(max(2.0 * speed, 0.02), defaults.max_tool_speed), 3),
        "max_tool_angular_speed": significant(
            min(max(2.0 * turn, 0.2), defaults.max_tool_angular_speed), 3
        ),
        "workspace": {
            "min": [significant(float(v), 4) for v in lo],
            "max": [significant(float(v), 4) for v in hi],
        },
        "timeout": significant(TIMEOUT_FACTOR * longest, 4),
    }
    notes = [
        f"limits: contact force from the demonstrated peak {peak:.2f} N; speeds twice the "
        f"demonstrated {speed * 1e3:.1f} mm/s and {turn:.2f} rad/s; workspace the "
        f"demonstrations' box + {WORKSPACE_MARGIN_M * 1e3:g} mm; timeout {TIMEOUT_FACTOR:g} × "
        f"the {longest:.1f} s demonstration"
    ]
    count = None
    if block_counts is not None:
        count = math.ceil(COUNT_FACTOR * max(block_counts))
        notes.append(f"max_count {count}: {COUNT_FACTOR:g} × the {max(block_counts)} demonstrated")
    return limits, count, notes
