"""The structure of a skill: primitive ids, the taxonomy's order (§4.1), the repeated block,
the total time against the skill's timeout and the simulated scene against the success metric.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..compiled import (
    MOTION_TABLE_BUDGET_BYTES,
    MOTION_TABLE_BYTES_PER_S,
    CompiledLimits,
    CompiledPrimitive,
    RepeatBlock,
)
from ..errors import did_you_mean
from ..scene_catalog import SCENE_METRICS, check_settings
from .report import Loc, Report
from .schema import Skill

__all__ = ["RESERVED_TARGETS", "Layout", "check_simulation", "check_total_time", "layout"]

RESERVED_TARGETS = ("next", "fail")


@dataclass(frozen=True, slots=True)
class Layout:
    """What the transitions are checked against: the primitives by id, the repeated block, and
    ``in_contact_before[i]``, whether the tool is in contact when primitive i starts (one entry
    more than there are primitives: the state after the last)."""

    ids: dict[str, int]
    repeat: RepeatBlock | None
    in_contact_before: tuple[bool, ...]


def layout(report: Report, model: Skill) -> Layout:
    """Check the ids, the repeated block and the taxonomy's order, in that order."""
    ids = _check_ids(report, model)
    repeat = _repeat(report, model, ids)
    in_contact = _check_taxonomy(report, model, repeat)
    return Layout(ids, repeat, in_contact)


def _check_ids(report: Report, model: Skill) -> dict[str, int]:
    ids: dict[str, int] = {}
    for i, p in enumerate(model.primitives):
        if p.id in RESERVED_TARGETS:
            report.error(
                ("primitives", i, "id"),
                f"'{p.id}' is reserved (a transition target); choose another id",
            )
        elif p.id in ids:
            report.error(
                ("primitives", i, "id"),
                f"duplicate primitive id '{p.id}' (also primitive {ids[p.id]})",
            )
        else:
            ids[p.id] = i
    return ids


def _repeat(report: Report, model: Skill, ids: dict[str, int]) -> RepeatBlock | None:
    r = model.repeat
    if r is None:
        return None
    n = len(model.primitives)
    first = _primitive_ref(report, r.first, ids, ("repeat", "first"), 0)
    last = _primitive_ref(report, r.last, ids, ("repeat", "last"), n - 1)
    if first is None or last is None:
        return None
    if first > last:
        report.error(
            ("repeat", "last"),
            f"the block's last primitive '{r.last}' comes before its first '{r.first}'",
        )
        return None
    return RepeatBlock(first, last, r.max_count, r.after_success)


def _primitive_ref(
    report: Report, name: str | None, ids: dict[str, int], loc: Loc, default: int
) -> int | None:
    if name is None:
        return default
    if name not in ids:
        report.error(loc, f"unknown primitive '{name}'; {did_you_mean(name, ids)}")
        return None
    return ids[name]


def _check_taxonomy(report: Report, model: Skill, repeat: RepeatBlock | None) -> tuple[bool, ...]:
    """§4.1: establish contact (P1, in one or several stages) before applying force (P2);
    break it (P3) at the end.
    Returns whether the tool is in contact when each primitive starts, and after the last."""
    prims = model.primitives
    in_contact = False
    applied = False  # a P2 ran since contact was established
    state_at: list[bool] = []
    for i, p in enumerate(prims):
        state_at.append(in_contact)
        loc: Loc = ("primitives", i, "kind")
        if p.kind == "establish_contact":
            # P1s in a row establish contact in stages (align in front of a gap, then enter
            # it); after force was applied, contact is broken first
            if applied:
                report.error(
                    loc,
                    f"'{p.id}' establishes contact while already in contact; "
                    "break contact (break_contact) first",
                )
            in_contact = True
        elif p.kind == "apply_force":
            if not in_contact:
                report.error(
                    loc,
                    f"'{p.id}' applies force before contact is established; "
                    "put an establish_contact primitive before it",
                )
            in_contact = applied = True
        else:
            if not in_contact:
                report.error(loc, f"'{p.id}' breaks contact that was never established")
            in_contact = applied = False
    state_at.append(in_contact)
    if in_contact:
        report.error(
            ("primitives", len(prims) - 1, "kind"),
            "a skill must end by breaking contact: the last primitive must be break_contact",
        )
    if not any(p.kind == "apply_force" for p in prims):
        report.warn(("primitives",), "the skill has no apply_force primitive")
    if repeat is not None and state_at[repeat.first] != state_at[repeat.last + 1]:
        report.error(
            ("repeat",),
            "the repeated block must end in the contact state it starts in "
            "(e.g. from establish_contact to break_contact)",
        )
    return tuple(state_at)


def check_total_time(
    report: Report,
    primitives: tuple[CompiledPrimitive, ...],
    repeat: RepeatBlock | None,
    limits: CompiledLimits,
) -> None:
    """The primitives' motions, each repetition counted, fit in ``limits.timeout``: an error
    without a repeated block (the skill would always time out), a warning with one. Their
    motion tables fit in :data:`~tactile_dsl.compiled.MOTION_TABLE_BUDGET_BYTES`."""
    seconds = 0.0
    for p in primitives:
        seconds += p.motion.duration
        tables = MOTION_TABLE_BYTES_PER_S * seconds
        if tables > MOTION_TABLE_BUDGET_BYTES:
            report.error(
                ("primitives", p.index, "motion", "duration"),
                f"with this primitive the motions add up to {seconds:.0f} s, whose "
                f"tables would take {tables / 2**20:.0f} MiB, more than the budget of "
                f"{MOTION_TABLE_BUDGET_BYTES / 2**20:.0f} MiB "
                f"({MOTION_TABLE_BUDGET_BYTES / MOTION_TABLE_BYTES_PER_S:.0f} s of motion in all, "
                f"about {MOTION_TABLE_BYTES_PER_S / 2**20:.2g} MiB a second)",
            )
            break
    total = 0.0
    for p in primitives:
        count = (
            repeat.max_count + repeat.after_success
            if repeat and repeat.first <= p.index <= repeat.last
            else 1
        )
        total += count * p.motion.duration
    if not total > limits.timeout:
        return
    if repeat is not None:
        report.warn(
            ("limits", "timeout"),
            f"{repeat.max_count} repetitions take {total:.0f} s of motion, more than "
            f"limits.timeout ({limits.timeout:g} s): the skill may time out before "
            "its last repetition",
        )
    else:
        report.error(
            ("limits", "timeout"),
            f"the primitives' motions take {total:.0f} s, more than limits.timeout "
            f"({limits.timeout:g} s): the skill would always time out",
        )


def check_simulation(report: Report, model: Skill) -> None:
    """The scene's settings exist and are in range, and the scene reports the metric its
    ground-truth check is written on."""
    sim = model.simulation
    if sim is None:
        return
    for name, message in check_settings(sim.scene, sim.settings):
        report.error(("simulation", "settings", name), message, key=True)
    reported = SCENE_METRICS.get(sim.scene)
    if sim.check is not None and reported is None:
        report.error(
            ("simulation", "check", "metric"),
            f"the {sim.scene} scene has no ground-truth metric a check may be written on",
        )
    elif sim.check is not None and sim.check.metric != reported:
        report.error(
            ("simulation", "check", "metric"),
            f"the {sim.scene} scene reports '{reported}', not '{sim.check.metric}'",
        )
