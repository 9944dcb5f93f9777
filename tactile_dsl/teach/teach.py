"""``tskill teach``: from one or several demonstrations to a skill file.

Each demonstration is smoothed (:mod:`~tactile_dsl.teach.smoothing`) and segmented by contact
(:mod:`~tactile_dsl.teach.segment`) into P1–P2–P3 episodes; similar consecutive episodes are
grouped (:mod:`~tactile_dsl.teach.structure`), the longest group the repeated block. Each
group's primitives are fitted from all of its episodes, across the demonstrations
(:mod:`~tactile_dsl.teach.fit`), as the seed's policies:

- motion (eqs. 3–7): a DMP per primitive, the segments aligned by phase;
- P1 (:mod:`~tactile_dsl.teach.approach`): the demonstrated approach to the contact point,
  carried on past it along the normal deep enough that the impedance alone meets P1's
  threshold, which is a share of the force P2 held (:mod:`~tactile_dsl.teach.press`), with a
  guarded approach at the demonstrated contact speed;
- P2 from where the demonstrated force reached that threshold (where the replayed P1 hands
  over) to where its motion comes to rest; its force (eqs. 8–9) along the normal only;
- P3 from there to the furthest retreat, carried on to rest where the demonstration ended moving.

Without a template, the transitions, the repeat block, the success criterion, the limits and
the ground-truth check are derived from the demonstrations (:mod:`~tactile_dsl.teach.outcome`),
the tool and gains are the recording's (or ``--tool FILE``'s). With a template, its tool,
gains, transitions (by primitive kind), repeat block, limits, success criterion and simulation
section are kept and the primitives of its kinds are fitted from the largest group's episodes.

Before anything is written, every fit is checked (:mod:`~tactile_dsl.teach.quality`): a bad fit
is refused with what was wrong and what to try.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..compiled import FloatArray
from ..errors import TskillError
from .approach import Guard, p1_piece, starts_elsewhere
from .demonstration import Demonstration
from .extend import brake, brake_time
from .filters import moving_average
from .fit import Piece, PrimitiveFit, fit_primitive
from .outcome import TaughtSuccess, taught_check, taught_limits, taught_success
from .plan import GroupPlan
from .press import Press, held_force, normal_of, p1_depth, p1_threshold
from .quality import check_fits
from .segment import FILTER_S, Episode, Segmentation, segment
from .skill_file import build_skill
from .smoothing import DEFAULT_WINDOW_S, smooth
from .sources import ReadOptions, load_demonstration
from .structure import Group, Structure, Taught, group_structure
from .template import check_template, compliance, p1_threshold_of

__all__ = ["TeachResult", "teach"]

KINDS = ("establish_contact", "apply_force", "break_contact")
DEFAULT_IDS = ("approach", "apply", "retreat")


@dataclass
class TeachResult:
    taught: list[Taught]
    structure: Structure
    plans: list[GroupPlan]
    text: str  # the skill file
    notes: list[str] = field(default_factory=list)

    @property
    def demo(self) -> Demonstration:
        return self.taught[0].demo

    @property
    def segmentation(self) -> Segmentation:
        return self.taught[0].segmentation

    @property
    def primitives(self) -> list[PrimitiveFit]:
        """Every taught primitive, in the skill's order."""
        return [f for p in self.plans for f in p.fits]


def _setup_file(path: Path) -> dict[str, Any]:
    """The tool, gains and simulation sections of a skill or operator file (``--tool``)."""
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise TskillError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    except yaml.YAMLError as exc:
        raise TskillError(f"{path}: not YAML ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("tool"), dict):
        raise TskillError(f"{path}: has no `tool:` section (give a skill or an operator file)")
    return {k: data[k] for k in ("tool", "gains", "simulation") if k in data}


def _moving_at_end(t: Taught, end: int) -> FloatArray | None:
    """The velocity (3,) at sample ``end`` − 1 if the tool is still moving there, else None."""
    sm = t.smoothed
    i = end - 1
    if sm.speed[i] <= sm.still_speed:
        return None
    out: FloatArray = sm.velocity[i]
    return out


def _piece(t: Taught, index: int, span: tuple[int, int], held: FloatArray) -> Piece:
    """A P2 or P3 segment as a piece, carried on to rest if it ends moving."""
    demo, sm = t.demo, t.smoothed
    a, b = span
    position = sm.position[a:b]
    quaternion = sm.quaternion[a:b]
    ext_s = 0.0
    v = _moving_at_end(t, b)
    if v is not None:
        duration = brake_time(float(np.linalg.norm(v)))
        ext = brake(position[-1], v, duration, demo.dt)
        position = np.vstack((position, ext))
        quaternion = np.vstack((quaternion, np.tile(quaternion[-1], (len(ext), 1))))
        ext_s = len(ext) * demo.dt
    return Piece(
        source=demo.source,
        episode=index,
        start_s=float(demo.t[a]),
        end_s=float(demo.t[b - 1]),
        dt=demo.dt,
        position=position,
        quaternion=quaternion,
        force=demo.wrench[a:b, :3].copy(),
        held=held,
        extended_s=ext_s,
    )


def _p2_start(t: Taught, ep: Episode, normal: FloatArray, threshold: float) -> int:
    """Where the demonstrated force along ``normal`` first reached ``threshold`` in P2 (the
    replayed P1 hands over there), else the contact's onset."""
    on, off = ep.p2
    n_filter = max(1, round(FILTER_S / t.demo.dt))
    f = moving_average(t.demo.wrench[on:off, :3], min(n_filter, off - on)) @ normal
    reached = np.flatnonzero(f >= threshold)
    start = on + int(reached[0]) if len(reached) else on
    return min(start, off - 10)


def _press_of(
    taught: list[Taught],
    members: Sequence[tuple[int, int]],
    k_inv: FloatArray,
    threshold: float | None = None,
) -> Press:
    """How the group ``members`` presses (:mod:`.press`), with P1's ``threshold`` [N] where a
    template gives it, and ``k_inv`` (3, 3) the compliance [m/N] the demonstrations were made
    with."""
    helds = [held_force(taught[d].demo, taught[d].segmentation.episodes[e].p2) for d, e in members]
    held = np.median(np.array(helds), axis=0)
    n = normal_of(held)
    held_n = float(held @ n)
    if threshold is None:
        threshold = p1_threshold(held_n)
    k_n = 1.0 / float(n @ k_inv @ n)  # the translational stiffness along n [N/m]
    # the contact points' furthest distance from the task frame's origin (a perceived frame's
    # turn moves a point by its distance times the angle's sine)
    reach = max(
        float(np.linalg.norm(taught[d].demo.position[taught[d].segmentation.episodes[e].p2[0]]))
        for d, e in members
    )
    return Press(n, held_n, threshold, p1_depth(threshold, k_n, reach))


def _fit_group(
    taught: list[Taught],
    members: Sequence[tuple[int, int]],
    ids: Sequence[str],
    press: Press,
    threshold: float,
) -> tuple[list[PrimitiveFit], Guard]:
    """P1–P3 of a group and its guard (see :mod:`.approach`)."""
    later = [
        taught[d].smoothed.position[taught[d].segmentation.episodes[e].p1[0]]
        for d, e in members
        if e > 0
    ]
    start = np.median(np.array(later), axis=0) if later else None
    p1s, p2s, p3s, guards = [], [], [], []
    for d, e in members:
        t = taught[d]
        ep = t.segmentation.episodes[e]
        piece, guard = p1_piece(t, e, ep, press.normal, press.depth)
        if not (start is not None and e == 0 and starts_elsewhere(t, ep, start)):
            p1s.append(piece)
            guards.append(guard)
        p2_start = _p2_start(t, ep, press.normal, threshold)
        held = held_force(t.demo, ep.p2)
        p2s.append(_piece(t, e, (p2_start, ep.p2[1]), held))
        p3s.append(_piece(t, e, ep.p3, np.zeros(3)))
    fits = [
        fit_primitive(p1s, ids[0], KINDS[0]),
        fit_primitive(p2s, ids[1], KINDS[1]),
        fit_primitive(p3s, ids[2], KINDS[2]),
    ]
    guard = Guard(
        speed=float(np.median([g.speed for g in guards])),
        distance=max(g.distance for g in guards),
    )
    return fits, guard


def _tip_of(
    tool: Any, source: str
) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
    """A ``tool:`` section's tip (x, y, z) [m] and tip orientation (w, x, y, z) in the flange
    frame, for a reader of a robot's own frames."""

    def numbers(key: str, n: int, default: tuple[float, ...] | None) -> tuple[float, ...]:
        value = tool.get(key, default) if isinstance(tool, dict) else None
        out: tuple[float, ...] = ()
        if isinstance(value, list | tuple) and len(value) == n:
            try:
                out = tuple(float(v) for v in value)
            except (TypeError, ValueError):
                out = ()
        if not out or not all(np.isfinite(out)):
            raise TskillError(f"{source}: tool.{key} must be {n} numbers, not {value!r}")
        return out

    tip = numbers("tip", 3, None)
    q = np.array(numbers("tip_orientation", 4, (1.0, 0.0, 0.0, 0.0)))
    if not np.isclose(np.linalg.norm(q), 1.0, atol=1e-3):
        raise TskillError(f"{source}: tool.tip_orientation must be a unit quaternion [w, x, y, z]")
    w, x, y, z = (float(v) for v in q / np.linalg.norm(q))
    return (tip[0], tip[1], tip[2]), (w, x, y, z)


def teach(
    recordings: str | Path | Sequence[str | Path],
    *,
    name: str = "taught",
    template: str | Path | None = None,
    tool: str | Path | None = None,
    episode: int | None = None,
    smooth_s: float = DEFAULT_WINDOW_S,
    read: ReadOptions | None = None,
) -> TeachResult:
    """Teach a skill from ``recordings``; the result's ``text`` is the skill file. ``episode``
    (from 0) teaches from that one contact episode (of a single recording) alone. ``read``: how
    the recordings are read (a bag's topics, a robot's frames; its ``warn`` receives what of a
    recording was found damaged and read around, one line each); a reader that needs the tool
    tip gets the template's or ``tool``'s, unless ``read`` names one."""
    paths = [recordings] if isinstance(recordings, str | Path) else list(recordings)
    if not paths:
        raise TskillError("teach needs a recording")
    setup = _setup_file(Path(tool)) if tool is not None else {}
    template_data: dict[str, Any] | None = None
    if template is not None:
        from ..language.compiler import load_skill

        load_skill(template)  # the template itself must be a valid skill
        template_data = yaml.safe_load(Path(template).read_text(encoding="utf-8"))
    opts = read or ReadOptions()
    tool_section = (template_data or setup).get("tool")
    if opts.tip_position is None and tool_section is not None:
        tip, tip_q = _tip_of(tool_section, str(template if template_data else tool))
        opts = replace(opts, tip_position=tip, tip_orientation=tip_q)
    demos = [load_demonstration(p, opts) for p in paths]
    if opts.task_pose is not None and not any("task_pose" in d.meta for d in demos):
        raise TskillError(
            "--task-pose is the task frame of a robot's own recording (franka_ros2's robot "
            "state); none of the recordings is one"
        )
    taught = []
    for demo in demos:
        sm = smooth(demo, smooth_s)
        taught.append(Taught(demo, sm, segment(demo, smoothed=sm)))
    if template_data is not None:
        for t in taught:
            check_template(template_data, str(template), t.demo)
    if episode is not None:
        if len(taught) > 1:
            raise TskillError("--episode picks an episode of one recording; give one")
        n_ep = len(taught[0].segmentation.episodes)
        if not 0 <= episode < n_ep:
            raise TskillError(
                f"{taught[0].demo.source}: the demonstration has {n_ep} contact episode(s); "
                f"--episode {episode + 1} does not exist"
            )
        structure = Structure((Group(((0, episode),), False, (1,)),))
    else:
        structure, _ = group_structure(taught)
    k_inv = compliance(taught[0].demo, template_data, setup.get("gains"))
    notes: list[str] = []
    plans: list[GroupPlan] = []
    if template_data is not None:
        # the template's structure: its kinds fitted from the largest group's episodes
        groups = [max(structure.groups, key=lambda g: len(g.members))]
        by_kind: dict[str, str] = {}
        for p in template_data.get("primitives", []):
            by_kind.setdefault(p.get("kind"), p.get("id"))
        ids = [by_kind.get(k) or d for k, d in zip(KINDS, DEFAULT_IDS, strict=True)]
        press = _press_of(taught, groups[0].members, k_inv, p1_threshold_of(template_data))
        fits, guard = _fit_group(taught, groups[0].members, ids, press, press.threshold)
        plans.append(GroupPlan(groups[0], fits, press, press.threshold, guard))
        success: TaughtSuccess | None = None
        limits, max_count, check = None, None, None
    else:
        block = structure.block
        for g, group in enumerate(structure.groups):
            suffix = "" if g == (block if block is not None else 0) else f"_{g + 1}"
            ids = [f"{d}{suffix}" for d in DEFAULT_IDS]
            press = _press_of(taught, group.members, k_inv)
            fits, guard = _fit_group(taught, group.members, ids, press, press.threshold)
            plans.append(GroupPlan(group, fits, press, press.threshold, guard))
        main = plans[block if block is not None else 0]
        success = taught_success(taught, structure, main.press.normal, main.press.held_n)
        notes += success.notes
        all_fits = [f for p in plans for f in p.fits]
        counts = structure.groups[block].counts if block is not None else None
        limits, max_count, lim_notes = taught_limits(taught, all_fits, counts)
        notes += lim_notes
        check = taught_check(taught, setup.get("simulation"))
    check_fits(plans, taught, limits, smooth_s)
    text = build_skill(
        name,
        taught,
        structure,
        plans,
        template_data,
        str(template) if template is not None else None,
        setup,
        success,
        limits,
        max_count,
        check,
        notes,
    )
    return TeachResult(taught, structure, plans, text, notes)
