"""The taught skill file: the fitted primitives written in the language of hand-written skills
(numbers rounded to what a file needs, lists of numbers inline), with the template's sections or
the defaults, under a comment header saying what it was taught from and how well each fit
reproduces its segment."""

from __future__ import annotations

import datetime as _dt
import math
from typing import Any

import numpy as np
import yaml

from ..errors import TskillError
from .demonstration import Demonstration
from .fit import PrimitiveFit, significant
from .segment import Segmentation
from .template import default_transitions, map_target, referenced_params, template_sections

__all__ = ["build_skill", "dump_skill", "motion_section"]

SUCCESS_MARGIN = 0.8  # without a template: success at this share of what was demonstrated
DEMO_CONTACT_N = 1.0  # the demonstration is in contact above this force [N]


def _sensed_from(demo: Demonstration) -> dict[str, Any]:
    """A displacement criterion from the demonstration (its positions in the task frame): the
    largest rise or descent along z in contact from the first contact, times SUCCESS_MARGIN."""
    touching = demo.force > DEMO_CONTACT_N
    if not touching.any():
        raise TskillError(
            f"{demo.source}: the demonstration never touched the workpiece; give a template "
            "skill (--template FILE) with a success criterion"
        )
    z = demo.position[touching, 2] - demo.position[int(np.argmax(touching)), 2]
    up, down = float(z.max()), float(-z.min())
    sign, reach = (1.0, up) if up >= down else (-1.0, down)
    return {
        "kind": "displacement",
        "axis": [0.0, 0.0, sign],
        "at_least": significant(SUCCESS_MARGIN * max(reach, 1e-4), 3),
        "from": "first_contact",
        "in_contact": True,
    }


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


def build_skill(
    name: str,
    demo: Demonstration,
    seg: Segmentation,
    episode: int,
    fits: list[PrimitiveFit],
    template: dict[str, Any] | None,
    template_path: str | None,
) -> str:
    doc: dict[str, Any] = {"skill": name, "version": "1.0.0"}
    t_prims: dict[str, dict[str, Any]] = {}
    id_map: dict[str, str] = {}  # the template's primitive ids -> the taught ones, by kind
    if template is not None:
        sections = template_sections(template)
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
    else:
        sections = {}
    doc["description"] = sections.get(
        "description", f"Taught from a demonstration in the {demo.scene or 'unknown'} scene."
    )
    doc["robot"] = sections.get("robot", "panda")
    tool = sections.get("tool", demo.tool)
    if tool is None:
        raise TskillError(
            f"{demo.source}: the recording does not say which tool was used; give a template "
            "skill (--template FILE) whose tool it was"
        )
    doc["tool"] = tool
    doc["task_frame"] = sections.get("task_frame", "task")
    gains = sections.get("gains", demo.meta.get("gains"))
    if gains is not None:
        doc["gains"] = gains
    prims = []
    for fit in fits:
        entry: dict[str, Any] = {
            "id": fit.id,
            "kind": fit.kind,
            "description": f"Taught from t = {fit.start_s:.3f}–{fit.end_s:.3f} s of the "
            f"demonstration (episode {episode + 1}).",
            "motion": motion_section(fit),
        }
        if fit.force is not None:
            entry["force"] = fit.force
        tp = t_prims.get(fit.kind)
        transitions = tp.get("transitions") if tp is not None else None
        if transitions:
            transitions = [map_target(tr, id_map, fit.id) for tr in transitions]
        if transitions is None and template is None:
            transitions = default_transitions(fit.kind, seg)
        if transitions:
            entry["transitions"] = transitions
        prims.append(entry)
    doc["primitives"] = prims
    if template is not None and "repeat" in template:
        rep = dict(template["repeat"])
        for key in ("first", "last"):
            if key in rep:
                rep[key] = id_map.get(str(rep[key]), rep[key])
        doc["repeat"] = rep
    elif template is None and len(seg.episodes) > 1:
        doc["repeat"] = {
            "first": fits[0].id,
            "last": fits[-1].id,
            "max_count": len(seg.episodes) + 2,
        }
    if "limits" in sections:
        doc["limits"] = sections["limits"]
    if "success" in sections:
        doc["success"] = sections["success"]
    else:
        outcome = demo.meta.get("final_metric")
        if outcome is None:
            raise TskillError(
                f"{demo.source}: the recording does not say what the task reached; give a "
                "template skill (--template FILE) with a success criterion"
            )
        metric, value = outcome
        # what the demonstration reached, with a margin (a replay is not the demonstration):
        # sensed, the tip's largest displacement along the task z in contact since its first
        # contact; the scene's metric becomes the simulation's check of it
        doc["success"] = _sensed_from(demo)
        check = {"metric": metric, "at_least": significant(SUCCESS_MARGIN * value, 3)}
    sim = template.get("simulation") if template is not None else None
    if sim is None and demo.scene is not None:
        settings = demo.meta.get("settings") or {}
        sim = {"scene": demo.scene, "settings": settings}
        if "success" not in sections:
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
    head = [
        f"# Taught by `tskill teach` on {_dt.date.today().isoformat()} from the demonstration",
        f"#   {demo.source}",
        f"# ({demo.duration:.3f} s at {1.0 / demo.dt:.0f} Hz; contact from {seg.f_on:.2f} N to "
        f"{seg.f_off:.2f} N, {len(seg.episodes)} episode(s); episode {episode + 1} taught).",
    ]
    if template_path is not None:
        head.append(f"# Tool, gains, transitions, limits and success from {template_path}.")
    head.append("# Fit (DMP reproduction of each segment, and the force model):")
    for fit in fits:
        extra = f", force {fit.rmse_force_n:.3f} N" if fit.force is not None else ""
        head.append(
            f"#   {fit.id} ({fit.kind}, λ = {fit.duration:.3f} s, N = {fit.n_basis}): RMSE "
            f"position {fit.rmse_position_m * 1e3:.3f} mm, orientation "
            f"{math.degrees(fit.rmse_orientation_rad):.3f}°{extra}"
        )
    return "\n".join(head) + "\n" + dump_skill(doc)
