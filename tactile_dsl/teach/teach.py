"""``tskill teach``: from a demonstration to a skill file.

The demonstration (:mod:`~tactile_dsl.teach.demonstration`) is segmented by contact
(:mod:`~tactile_dsl.teach.segment`); one of its P1–P2–P3 episodes (the first, by default) is
encoded, primitive by primitive, as the seed's policies:

- motion (eqs. 3–7): a DMP with λ the segment's duration and the forcing weights of position and
  orientation fitted by least squares to the segment's x(t) and q(t) (task frame), towards an
  absolute goal g in the task frame: the segment's last pose. P1 is fitted to the impedance set
  point that produced the demonstration, x + K_C⁻¹ f (the demonstrated x stops at the surface
  while the set point pressing it went on), from the start of the approach until the contact
  force had risen past P1's threshold (the template's ``force_above``, else the segmentation's)
  by half again: the replayed P1 meets its threshold on the way, at the demonstrated speed.
- force (eqs. 8–9), P2 only: f = Ω (x_zf − x) where the contact force follows the position along
  an axis that moved (≥ 2 mm), significantly and explaining at least half the force's variance
  (:func:`~tactile_dsl.force.profile.fit_virtual_stiffness`), else a constant f_d, the median
  of the segment's low-pass filtered contact force (the turn of a screw is the motion's,
  through the rotational stiffness: no moments are taught).

The skill file is written in the language of hand-written skills, commented with what it was
taught from. With a template skill, its tool, gains, transitions (by primitive kind), repeat
block, limits, success criterion and simulation section are taken over and only the primitives'
motion and force are filled in; without one, the recording's tool, gains and scene are used,
with default transitions and, for a demonstration of several episodes, a repeat block.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..errors import TskillError
from .demonstration import Demonstration
from .filters import moving_median
from .fit import PrimitiveFit, fit_primitive
from .segment import FILTER_S, Episode, Segmentation, segment
from .skill_file import build_skill
from .sources import load_demonstration
from .template import check_template, compliance, default_p1_threshold, p1_threshold

__all__ = ["TeachResult", "teach"]

KINDS = ("establish_contact", "apply_force", "break_contact")
DEFAULT_IDS = ("approach", "apply", "retreat")
P1_OVERSHOOT = 1.5  # P1 is taught until the contact force reached this times its threshold


@dataclass
class TeachResult:
    demo: Demonstration
    segmentation: Segmentation
    episode: int
    primitives: list[PrimitiveFit]
    text: str  # the skill file


def teach(
    recording: str | Path,
    *,
    name: str = "taught",
    template: str | Path | None = None,
    episode: int = 0,
    pose_topic: str | None = None,
    wrench_topic: str | None = None,
    warn: Callable[[str], None] | None = None,
) -> TeachResult:
    """Teach a skill from ``recording``; the result's ``text`` is the skill file. ``warn``
    receives what of the recording was found damaged and read around, one line each."""
    demo = load_demonstration(
        recording, pose_topic=pose_topic, wrench_topic=wrench_topic, warn=warn
    )
    template_data: dict[str, Any] | None = None
    template_path = None
    if template is not None:
        from ..language.compiler import load_skill

        load_skill(template)  # the template itself must be a valid skill
        template_path = str(template)
        template_data = yaml.safe_load(Path(template).read_text(encoding="utf-8"))
    seg = segment(demo)
    if not 0 <= episode < len(seg.episodes):
        raise TskillError(
            f"{demo.source}: the demonstration has {len(seg.episodes)} contact episode(s); "
            f"--episode {episode + 1} does not exist"
        )
    ep: Episode = seg.episodes[episode]
    threshold = (
        p1_threshold(template_data) if template_data is not None else default_p1_threshold(seg)
    )
    if threshold is not None:
        # P1 ends where the skill's own P1 transition would fire: the contact force reaching
        # the template's force_above threshold (if the demonstration reached it)
        on, off = ep.p2
        reached = np.flatnonzero(seg.filtered[on:off] >= threshold)
        if len(reached) and reached[0] > 0:
            cut = on + int(reached[0])
            ep = Episode((ep.p1[0], cut), (cut, off), ep.p3)
    ids = list(DEFAULT_IDS)
    if template_data is not None:
        by_kind: dict[str, str] = {}
        for p in template_data.get("primitives", []):
            by_kind.setdefault(p.get("kind"), p.get("id"))
        ids = [by_kind.get(k) or d for k, d in zip(KINDS, DEFAULT_IDS, strict=True)]
    # P1 is fitted to the set point x + K⁻¹ f that produced the demonstrated contact, on until
    # the force had risen past its threshold by half again, so that the replayed P1 meets the
    # threshold on its way (as the demonstration did), not only as its DMP settles
    k_inv = compliance(demo, template_data)
    on, off = ep.p2
    target = P1_OVERSHOOT * (threshold if threshold is not None else seg.f_on)
    if template_data is not None:
        check_template(template_data, str(template), demo)
    past = np.flatnonzero(seg.filtered[on:off] >= target)
    p1_end = on + int(past[0]) + 1 if len(past) else on + int(np.argmax(seg.filtered[on:off])) + 1
    # (the force through a moving median: an impact's spike is inertia, not the set point's
    # doing, and a median neither keeps it nor smears it back before the contact)
    a = ep.p1[0]
    quasi_static = moving_median(demo.wrench[a:p1_end, :3], max(1, round(FILTER_S / demo.dt)))
    setpoint = demo.position.copy()
    setpoint[a:p1_end] += quasi_static @ k_inv.T
    fits = [
        fit_primitive(demo, (ep.p1[0], p1_end), ids[0], KINDS[0], setpoint),
        fit_primitive(demo, ep.p2, ids[1], KINDS[1]),
        fit_primitive(demo, ep.p3, ids[2], KINDS[2]),
    ]
    text = build_skill(name, demo, seg, episode, fits, template_data, template_path)
    return TeachResult(demo, seg, episode, fits, text)
