"""The taught skill file: the fitted primitives written in the language of hand-written skills
(numbers rounded to what a file needs, lists of numbers inline), with the template's sections or
the ones derived from the demonstrations, under a comment header saying what it was taught
from, how the episodes were grouped, how well each fit reproduces its segments and how each
derived number was derived."""

from __future__ import annotations

import datetime as _dt
import math
from typing import Any

import numpy as np
import yaml

from ..errors import TskillError
from .approach import guard_timeout
from .fit import PrimitiveFit, significant
from .outcome import TaughtSuccess
from .plan import GroupPlan
from .press import LOST_FOR_S, commanded_force, contact_lost_below
from .structure import Structure, Taught, describe_group
from .template import map_target, referenced_params, template_sections

__all__ = ["build_skill", "dump_skill", "motion_section"]

RETREAT_ARRIVED_MIN_M = 0.003  # [m]
RETREAT_ARRIVED_MAX_M = 0.008  # [m]
RETREAT_ARRIVED_RAD = 0.1  # [rad]


def motion_section(fit: PrimitiveFit) -> dict[str, Any]:
    q = fit.goal_quaternion / np.linalg.norm(fit.goal_quaternion)
    if q[0] < 0:
        q = -q
    weights: dict[str, Any] = {
        "position": [[significant(v, 5) for v in row] for row in fit.weights_position],
        "orientation": [[significant(v, 5) for v in row] for row in fit.weights_orientation],
    }
    if not np.all(np.isnan(fit.scale_position)):
        weights["position_scale"] = [
            None if math.isnan(v) else significant(v) for v in fit.scale_position
        ]
    if not np.all(np.isnan(fit.scale_orientation)):
        weights["orientation_scale"] = [
            None if math.isnan(v) else significant(v) for v in fit.scale_orientation
        ]
    return {
        "goal": {
            "position": [significant(v) for v in fit.goal_position],
            "orientation": [significant(v) for v in q],
        },
        "duration": significant(fit.duration, 5),
        "dmp": {"basis_functions": fit.n_basis, "weights": weights},
    }


class _Flow(yaml.SafeDumper):
    """Lists of numbers inline ([1, 2, 3]), everything else in block style."""


def _represent_list(dumper: yaml.SafeDumper, data: list[Any]) -> yaml.Node:
    flow = all(isinstance(v, int | float) or v is None for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_Flow.add_representer(list, _represent_list)


def dump_skill(data: Any) -> str:
    return yaml.dump(data, Dumper=_Flow, sort_keys=False, allow_unicode=True, width=100)


def _vector(v: Any) -> list[float]:
    return [significant(float(x)) + 0.0 for x in v]


def _derived_transitions(plan: GroupPlan, kind: str, own_p1: str) -> list[dict[str, Any]]:
    """The transitions of a primitive taught without a template (see :mod:`.press` and
    :mod:`.approach` for the numbers)."""
    if kind == "establish_contact":
        fit = plan.fits[0]
        return [
            {
                "when": "force_above",
                "threshold": significant(plan.threshold, 3),
                "axis": _vector(plan.press.normal),
            },
            {
                "when": "timeout",
                "after": significant(guard_timeout(fit.duration, plan.guard), 3),
                "then": "fail",
            },
        ]
    if kind == "apply_force":
        below = contact_lost_below(plan.press.held_n)
        return [
            {"when": "completed"},
            {
                "when": "contact_lost",
                "then": own_p1,
                "force_below": significant(below, 3),
                "min_duration": LOST_FOR_S,
            },
        ]
    # P3 has arrived within half its travel, between RETREAT_ARRIVED_MIN_M and _MAX_M (the
    # impedance holds the tip short of its goal by what the controller does not model: a
    # gravity error of a few N is a few mm), and goes on after twice its λ in any case
    fit = plan.fits[2]
    p = fit.pieces[0]
    travel = float(np.linalg.norm(p.position[-1] - p.position[0]))
    tolerance = float(np.clip(0.5 * travel, RETREAT_ARRIVED_MIN_M, RETREAT_ARRIVED_MAX_M))
    return [
        {
            "when": "arrived",
            "position_tolerance": significant(tolerance, 3),
            "orientation_tolerance": RETREAT_ARRIVED_RAD,
        },
        {"when": "timeout", "after": significant(2.0 * fit.duration + 2.0, 3), "then": "next"},
    ]


def _template_transitions(
    template: dict[str, Any], fits: list[PrimitiveFit]
) -> tuple[dict[str, dict[str, Any]], dict[str, str]]:
    """The template's primitive that lends each kind its transitions, and its ids -> the taught
    ones, by kind."""
    t_prims: dict[str, dict[str, Any]] = {}
    id_map: dict[str, str] = {}
    by_kind = {f.kind: f.id for f in fits}
    before_force = True  # no apply_force seen yet
    for p in template.get("primitives", []):
        kind = p.get("kind")
        if kind == "apply_force":
            before_force = False
        # of staged P1s, the one that makes the contact (the last before the first P2: the
        # lever's hook, not its free-space alignment) lends its transitions
        if kind == "establish_contact" and before_force:
            t_prims[kind] = p
        else:
            t_prims.setdefault(kind, p)
        if kind in by_kind:
            id_map[str(p.get("id"))] = by_kind[kind]
    return t_prims, id_map


def _fit_line(fit: PrimitiveFit) -> str:
    extra = f", force {fit.rmse_force_n:.3f} N" if fit.force is not None else ""
    line = (
        f"#   {fit.id} ({fit.kind}, λ = {fit.duration:.3f} s, N = {fit.n_basis}): RMSE position "
        f"{fit.rmse_position_m * 1e3:.3f} mm, orientation "
        f"{math.degrees(fit.rmse_orientation_rad):.3f}°{extra}; largest weight "
        f"{fit.max_weight:.3g}, condition {fit.condition:.2g}"
    )
    if len(fit.pieces) > 1:
        lo, hi = fit.duration_range
        line += (
            f"\n#     {len(fit.pieces)} segments: λ {lo:.2f}–{hi:.2f} s, goals within "
            f"{fit.goal_spread_m * 1e3:.2f} mm"
        )
        if fit.spread_position_m:
            line += f", the demonstrations' spread {fit.spread_position_m * 1e3:.2f} mm RMS"
        if fit.force is not None:
            a, b = fit.held_range
            line += f", held force {a:.2f} to {b:.2f} N"
    return line


def build_skill(
    name: str,
    taught: list[Taught],
    structure: Structure,
    plans: list[GroupPlan],
    template: dict[str, Any] | None,
    template_path: str | None,
    setup: dict[str, Any],
    success: TaughtSuccess | None,
    limits: dict[str, Any] | None,
    max_count: int | None,
    check: dict[str, Any] | None,
    notes: list[str],
) -> str:
    demo = taught[0].demo
    doc: dict[str, Any] = {"skill": name, "version": "1.0.0"}
    fits = [f for p in plans for f in p.fits]
    sections = template_sections(template) if template is not None else {}
    t_prims, id_map = _template_transitions(template, fits) if template is not None else ({}, {})
    scene = demo.scene or (setup.get("simulation") or {}).get("scene")
    doc["description"] = sections.get(
        "description", f"Taught from a demonstration in the {scene or 'unknown'} scene."
    )
    doc["robot"] = sections.get("robot", "panda")
    tool = sections.get("tool", demo.tool if demo.tool is not None else setup.get("tool"))
    if tool is None:
        raise TskillError(
            f"{demo.source}: the recording does not say which tool was used; give the file "
            "of the skill or operator it was made with (--tool FILE), or a template skill "
            "(--template FILE)"
        )
    doc["tool"] = tool
    doc["task_frame"] = sections.get("task_frame", "task")
    gains = sections.get("gains", demo.meta.get("gains", setup.get("gains")))
    if gains is not None:
        doc["gains"] = gains
    prims = []
    for plan in plans:
        for fit in plan.fits:
            entry: dict[str, Any] = {
                "id": fit.id,
                "kind": fit.kind,
                "description": f"Taught from {len(fit.pieces)} segment(s), of "
                f"{describe_group(plan.group, taught)}.",
                "motion": motion_section(fit),
            }
            if fit.kind == "establish_contact":
                entry["approach"] = {
                    "speed": significant(plan.guard.speed, 3),
                    "distance": significant(plan.guard.distance, 3),
                }
            if fit.force is not None:
                entry["force"] = fit.force
            if template is not None:
                tp = t_prims.get(fit.kind)
                transitions = tp.get("transitions") if tp is not None else None
                if transitions:
                    entry["transitions"] = [map_target(tr, id_map, fit.id) for tr in transitions]
            else:
                derived = _derived_transitions(plan, fit.kind, plan.fits[0].id)
                if derived:
                    entry["transitions"] = derived
            prims.append(entry)
    doc["primitives"] = prims
    if template is not None and "repeat" in template:
        rep = dict(template["repeat"])
        for key in ("first", "last"):
            if key in rep:
                rep[key] = id_map.get(str(rep[key]), rep[key])
        doc["repeat"] = rep
    elif template is None and structure.block is not None:
        block = plans[structure.block].fits
        rep = {"first": block[0].id, "last": block[-1].id, "max_count": max_count}
        if success is not None and success.after_success:
            rep["after_success"] = success.after_success
        doc["repeat"] = rep
    if "limits" in sections:
        doc["limits"] = sections["limits"]
    elif limits is not None:
        doc["limits"] = limits
    if "success" in sections:
        doc["success"] = sections["success"]
    elif success is not None:
        doc["success"] = success.criterion
    sim = template.get("simulation") if template is not None else None
    if sim is None and scene is not None:
        settings = demo.meta.get("settings") or (setup.get("simulation") or {}).get("settings")
        sim = {"scene": scene, "settings": settings or {}}
        if check is not None and "success" not in sections:
            sim["check"] = check
    if sim is not None:
        doc["simulation"] = sim
    if template is not None:
        used = referenced_params(doc, set())
        params = {k: v for k, v in (template.get("params") or {}).items() if k in used}
        if params:
            doc["params"] = params
    order = (
        "skill", "version", "description", "robot", "tool", "task_frame", "params", "gains",
        "primitives", "repeat", "limits", "success", "simulation",
    )  # fmt: skip
    doc = {k: doc[k] for k in order if k in doc}
    head = [f"# Taught by `tskill teach` on {_dt.date.today().isoformat()} from"]
    for t in taught:
        d, seg = t.demo, t.segmentation
        head.append(
            f"#   {d.source} ({d.duration:.3f} s at {1.0 / d.dt:.0f} Hz; contact from "
            f"{seg.f_on:.2f} N to {seg.f_off:.2f} N, {len(seg.episodes)} episode(s); position "
            f"noise {t.smoothed.position_noise_m * 1e3:.3f} mm, smoothed over "
            f"{t.smoothed.window_s:g} s)"
        )
    head.append("# Grouped by what their P2 does:")
    for plan in plans:
        head.append(
            f"#   {', '.join(f.id for f in plan.fits)}: {describe_group(plan.group, taught)}"
        )
    if template_path is not None:
        head.append(f"# Tool, gains, transitions, limits and success from {template_path}.")
    head.append("# Fit (each DMP's reproduction of its segments, and the force model):")
    head += [_fit_line(f) for f in fits]
    if template is None:
        head.append("# Derived:")
        for plan in plans:
            p = plan.press
            head.append(
                f"#   {plan.fits[0].id}: threshold {plan.threshold:.3g} N along "
                f"{_vector(p.normal)} (of the {p.held_n:.2f} N held), goal "
                f"{p.depth * 1e3:.2f} mm past the contact point; guard "
                f"{plan.guard.speed * 1e3:.2g} mm/s over {plan.guard.distance * 1e3:.1f} mm"
            )
        for plan in plans:
            f = plan.fits[1]
            if not f.force_commanded:
                head.append(
                    f"#   {f.id}: presses with {commanded_force(f.held_force_n):g} N, not the "
                    f"{f.held_force_n:.2f} N held: a lighter press cannot be told from the "
                    "wrench estimate's bias"
                )
        head += [f"#   {n}" for n in notes]
    return "\n".join(head) + "\n" + dump_skill(doc)
