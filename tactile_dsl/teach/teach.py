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

import datetime as _dt
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..compiled import FloatArray
from ..errors import TskillError
from ..force.profile import fit_virtual_stiffness
from ..geometry import quat_to_matrix
from ..motion.dmp import (
    DmpConstants,
    PositionDmp,
    QuaternionDmp,
    fit_quaternion_weights,
    fit_weights,
    quat_conj,
    quat_log,
    quat_mul,
)
from .demonstration import Demonstration, load_demonstration
from .segment import FILTER_S, Episode, Segmentation, _smooth, segment

__all__ = ["PrimitiveFit", "TeachResult", "teach"]

KINDS = ("establish_contact", "apply_force", "break_contact")
DEFAULT_IDS = ("approach", "apply", "retreat")
MIN_STIFFNESS_SPAN_M = 0.002  # an axis must move this far in contact for Ω to be taught [m]
MIN_STIFFNESS_R2 = 0.5  # ... and Ω (x_zf − x) explain this share of the force's variance there
FILTER_SAMPLES = 50  # P2's force is filtered over this many samples before its median
SUCCESS_MARGIN = 0.8  # without a template: success at this share of what was demonstrated
P1_OVERSHOOT = 1.5  # P1 is taught until the contact force reached this times its threshold
DEFAULT_STIFFNESS = (1000.0, 1000.0, 1000.0)  # [N/m] without gains in the recording/template


@dataclass
class PrimitiveFit:
    """One taught primitive: its segment, the fitted numbers and the fit's errors."""

    id: str
    kind: str
    start_s: float
    end_s: float
    duration: float
    n_basis: int
    goal_position: FloatArray
    goal_quaternion: FloatArray
    weights_position: FloatArray
    weights_orientation: FloatArray
    scale_position: FloatArray  # NaN: eq. 6
    scale_orientation: FloatArray
    force: dict[str, Any] | None = None  # the skill file's `force` section
    rmse_position_m: float = 0.0
    rmse_orientation_rad: float = 0.0
    rmse_force_n: float = 0.0
    mean_force_n: float = 0.0  # |f| over the segment, demonstrated [N]
    reproduced_position: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    reproduced_quaternion: FloatArray = field(default_factory=lambda: np.zeros((0, 4)))
    reproduced_force: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))


@dataclass
class TeachResult:
    demo: Demonstration
    segmentation: Segmentation
    episode: int
    primitives: list[PrimitiveFit]
    text: str  # the skill file


def _n_basis(duration: float) -> int:
    """Basis functions for a segment: 15 per second (a hand's changes of speed take a few tenths
    of a second), 20 to 150."""
    return int(min(150, max(20, round(15.0 * duration))))


def _fit_primitive(
    demo: Demonstration,
    span: tuple[int, int],
    pid: str,
    kind: str,
    setpoint: FloatArray | None = None,
) -> PrimitiveFit:
    """Fit one segment; ``setpoint`` (N, 3), when given, is fitted instead of the position (P1:
    the impedance set point that produced the demonstrated contact)."""
    a, b = span
    t = demo.t[a:b]
    x = (demo.position if setpoint is None else setpoint)[a:b]
    q = demo.quaternion[a:b]
    f = demo.wrench[a:b, :3]
    lam = float(t[-1] - t[0])
    if len(t) < 10 or lam <= 0.02:
        raise TskillError(
            f"{demo.source}: the {kind} segment at t = {t[0]:.3f} s lasts {lam:.3f} s: too short "
            "to teach a primitive from"
        )
    n = _n_basis(lam)
    k = DmpConstants(n_basis=n)
    w_pos, _, s_pos = fit_weights(t, x, k)
    w_rot, _, s_rot = fit_quaternion_weights(t, q, k)
    goal_x = x[-1].copy()
    pos_dmp = PositionDmp(w_pos, lam, k, s_pos)
    rot_dmp = QuaternionDmp(w_rot, lam, k, s_rot)
    n_t = len(t)
    rx = pos_dmp.rollout(x[0], x[-1], demo.dt, settle=0.0).x[:n_t]
    rq = rot_dmp.rollout(q[0], q[-1], demo.dt, settle=0.0).x[:n_t]
    m = min(len(rx), len(rq), n_t)
    rmse_x = float(np.sqrt(np.mean(np.sum((rx[:m] - x[:m]) ** 2, axis=1))))
    rel = quat_mul(rq[:m], quat_conj(q[:m]))
    ang = 2.0 * np.linalg.norm(quat_log(rel), axis=1)
    rmse_q = float(np.sqrt(np.mean(ang**2)))
    fit = PrimitiveFit(
        id=pid,
        kind=kind,
        start_s=float(t[0]),
        end_s=float(t[-1]),
        duration=lam,
        n_basis=n,
        goal_position=goal_x,
        goal_quaternion=q[-1].copy(),
        weights_position=w_pos,
        weights_orientation=w_rot,
        scale_position=s_pos,
        scale_orientation=s_rot,
        rmse_position_m=rmse_x,
        rmse_orientation_rad=rmse_q,
        mean_force_n=float(np.mean(np.linalg.norm(f, axis=1))),
        reproduced_position=rx[:m],
        reproduced_quaternion=rq[:m],
    )
    if kind == "apply_force":
        _fit_force(fit, x, f, rx[:m])
    return fit


def _fit_force(fit: PrimitiveFit, x: FloatArray, f: FloatArray, x_rep: FloatArray) -> None:
    model = fit_virtual_stiffness(x, f)
    moved = (x.max(axis=0) - x.min(axis=0)) >= MIN_STIFFNESS_SPAN_M
    # Ω where it explains the force: at 1 kHz any slope is "significant", so the model must also
    # account for most of the force's variation along the axis (R² ≥ MIN_STIFFNESS_R2)
    spread = f.std(axis=0)
    r2 = 1.0 - (model.rmse / np.maximum(spread, 1e-9)) ** 2
    omega = np.where(moved & (r2 >= MIN_STIFFNESS_R2), model.stiffness, 0.0)
    # the language's stiffness model has no constant force on its other axes: it is taught only
    # where its axes carry most of the demonstrated force
    held = np.median(_smooth(f, FILTER_SAMPLES), axis=0)
    stiff = omega > 0
    if np.any(stiff) and float(held[stiff] @ held[stiff]) < float(held[~stiff] @ held[~stiff]):
        omega[:] = 0.0
    if np.any(omega > 0):
        xzf = np.where(omega > 0, model.zero_force_position, x.mean(axis=0))
        fit.force = {
            "stiffness": [_r(v) for v in omega],
            "zero_force_position": [_r(v) for v in xzf],
        }
        rep = omega * (xzf - x_rep)
    else:
        # the median of the force low-pass filtered first: the held force, whatever the noise
        # (noise widens the plateau's peak, and the median of the widened distribution slides
        # towards the on and off ramps)
        fd = held
        fit.force = {"wrench": [*(_r(v, 4) for v in fd), 0.0, 0.0, 0.0], "frame": "task"}
        rep = np.broadcast_to(fd, x_rep.shape)
    m = len(x_rep)
    fit.rmse_force_n = float(np.sqrt(np.mean(np.sum((rep - f[:m]) ** 2, axis=1))))
    fit.reproduced_force = np.array(rep)


def _r(v: float, digits: int = 6) -> float:
    """A number rounded to ``digits`` significant digits, for the file."""
    v = float(v)
    if v == 0.0 or not math.isfinite(v):
        return 0.0 if not math.isfinite(v) else v
    return float(f"{v:.{digits}g}")


# ------------------------------------------------------------------------------- the file


def _motion(fit: PrimitiveFit) -> dict[str, Any]:
    q = fit.goal_quaternion / np.linalg.norm(fit.goal_quaternion)
    if q[0] < 0:
        q = -q
    weights: dict[str, Any] = {
        "position": [[_r(v, 5) for v in row] for row in fit.weights_position],
        "orientation": [[_r(v, 5) for v in row] for row in fit.weights_orientation],
    }
    if not np.all(np.isnan(fit.scale_position)):
        weights["position_scale"] = [None if math.isnan(v) else _r(v) for v in fit.scale_position]
    if not np.all(np.isnan(fit.scale_orientation)):
        weights["orientation_scale"] = [
            None if math.isnan(v) else _r(v) for v in fit.scale_orientation
        ]
    return {
        "goal": {
            "position": [_r(v) for v in fit.goal_position],
            "orientation": [_r(v) for v in q],
        },
        "duration": _r(fit.duration, 5),
        "dmp": {"basis_functions": fit.n_basis, "weights": weights},
    }


class _Flow(yaml.SafeDumper):
    """Lists of numbers inline ([1, 2, 3]), everything else in block style."""


def _represent_list(dumper: yaml.SafeDumper, data: list[Any]) -> yaml.Node:
    flow = all(isinstance(v, int | float) or v is None for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_Flow.add_representer(list, _represent_list)


def _dump(data: Any) -> str:
    return yaml.dump(data, Dumper=_Flow, sort_keys=False, allow_unicode=True, width=100)


def _template_sections(template: dict[str, Any]) -> dict[str, Any]:
    keep = ("description", "robot", "tool", "task_frame", "gains", "limits", "success")
    return {k: template[k] for k in keep if k in template}


def _referenced_params(obj: Any, out: set[str]) -> set[str]:
    if isinstance(obj, str):
        out.update(re.findall(r"\$([A-Za-z_][A-Za-z0-9_]*)", obj))
    elif isinstance(obj, dict):
        for v in obj.values():
            _referenced_params(v, out)
    elif isinstance(obj, list):
        for v in obj:
            _referenced_params(v, out)
    return out


def _default_p1_threshold(seg: Segmentation) -> float:
    """P1's contact threshold without a template: the segmentation's own [N]."""
    return _r(seg.f_on, 3)


def _default_transitions(kind: str, seg: Segmentation) -> list[dict[str, Any]]:
    if kind == "establish_contact":
        return [{"when": "force_above", "threshold": _default_p1_threshold(seg)}]
    if kind == "apply_force":
        return [
            {"when": "completed"},
            {
                "when": "contact_lost",
                "force_below": _r(max(seg.f_off, 0.1), 3),
                "min_duration": 0.1,
            },
        ]
    return []


def _build_skill(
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
        sections = _template_sections(template)
        by_kind = {f.kind: f.id for f in fits}
        for p in template.get("primitives", []):
            t_prims.setdefault(p.get("kind"), p)
            if p.get("kind") in by_kind:
                id_map[str(p.get("id"))] = by_kind[p["kind"]]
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
            "motion": _motion(fit),
        }
        if fit.force is not None:
            entry["force"] = fit.force
        tp = t_prims.get(fit.kind)
        transitions = tp.get("transitions") if tp is not None else None
        if transitions:
            transitions = [_map_target(tr, id_map, fit.id) for tr in transitions]
        if transitions is None and template is None:
            transitions = _default_transitions(fit.kind, seg)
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
        # what the demonstration reached, with a margin: a replay is not the demonstration
        doc["success"] = {"metric": metric, "at_least": _r(SUCCESS_MARGIN * value, 3)}
    sim = template.get("simulation") if template is not None else None
    if sim is None and demo.scene is not None:
        settings = demo.meta.get("settings") or {}
        sim = {"scene": demo.scene, "settings": settings}
    if sim is not None:
        doc["simulation"] = sim
    if template is not None:
        used = _referenced_params(doc, set())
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
    return "\n".join(head) + "\n" + _dump(doc)


def teach(
    recording: str | Path,
    *,
    name: str = "taught",
    template: str | Path | None = None,
    episode: int = 0,
    pose_topic: str | None = None,
    wrench_topic: str | None = None,
) -> TeachResult:
    """Teach a skill from ``recording``; the result's ``text`` is the skill file."""
    demo = load_demonstration(recording, pose_topic=pose_topic, wrench_topic=wrench_topic)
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
        _p1_threshold(template_data) if template_data is not None else _default_p1_threshold(seg)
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
    k_inv = _compliance(demo, template_data)
    on, off = ep.p2
    target = P1_OVERSHOOT * (threshold if threshold is not None else seg.f_on)
    if template_data is not None:
        _check_template(template_data, str(template), demo)
    past = np.flatnonzero(seg.filtered[on:off] >= target)
    p1_end = on + int(past[0]) + 1 if len(past) else on + int(np.argmax(seg.filtered[on:off])) + 1
    # (the force through a moving median: an impact's spike is inertia, not the set point's
    # doing, and a median neither keeps it nor smears it back before the contact)
    a = ep.p1[0]
    quasi_static = _moving_median(demo.wrench[a:p1_end, :3], max(1, round(FILTER_S / demo.dt)))
    setpoint = demo.position.copy()
    setpoint[a:p1_end] += quasi_static @ k_inv.T
    fits = [
        _fit_primitive(demo, (ep.p1[0], p1_end), ids[0], KINDS[0], setpoint),
        _fit_primitive(demo, ep.p2, ids[1], KINDS[1]),
        _fit_primitive(demo, ep.p3, ids[2], KINDS[2]),
    ]
    text = _build_skill(name, demo, seg, episode, fits, template_data, template_path)
    return TeachResult(demo, seg, episode, fits, text)


def _moving_median(x: FloatArray, n: int) -> FloatArray:
    """Centred moving median over n samples (odd), per column, edges by reflection."""
    n |= 1
    pad = n // 2
    xp = np.pad(x, ((pad, pad), (0, 0)), mode="reflect")
    windows = np.lib.stride_tricks.sliding_window_view(xp, n, axis=0)  # (T, 3, n)
    out: FloatArray = np.median(windows, axis=2)
    return out


def _map_target(tr: Any, id_map: dict[str, str], own: str) -> Any:
    """A template transition with its `then` target renamed to the taught primitive of the
    same kind; a target that becomes the transition's own primitive (the template had two of
    that kind, one is taught) is dropped: the transition goes on to the next."""
    if isinstance(tr, dict) and isinstance(tr.get("then"), str) and tr["then"] in id_map:
        target = id_map[tr["then"]]
        if target == own:
            return {k: v for k, v in tr.items() if k != "then"}
        return {**tr, "then": target}
    return tr


def _check_template(template: dict[str, Any], path: str, demo: Demonstration) -> None:
    """A template for another scene (or tool) than the demonstration's is a mistake."""
    sim = template.get("simulation") or {}
    scene = sim.get("scene") if isinstance(sim, dict) else None
    if scene is not None and demo.scene is not None and scene != demo.scene:
        raise TskillError(
            f"{path}: the template is for the {scene} scene, but the demonstration was "
            f"recorded in the {demo.scene} scene"
        )
    tool = template.get("tool") or {}
    theirs = demo.tool.get("tip") if demo.tool is not None else None
    ours = tool.get("tip") if isinstance(tool, dict) else None
    if ours is not None and theirs is not None and not np.allclose(ours, theirs):
        raise TskillError(
            f"{path}: the template's tool tip {list(ours)} is not the one the demonstration was "
            f"recorded with, {list(theirs)}"
        )


def _p1_threshold(template: dict[str, Any] | None) -> float | None:
    """The force_above threshold of the template's P1, if it has one [N]."""
    for p in (template or {}).get("primitives", []):
        if p.get("kind") != "establish_contact":
            continue
        for tr in p.get("transitions") or []:
            value = tr.get("threshold") if tr.get("when") == "force_above" else None
            if isinstance(value, int | float):
                return float(value)
        return None
    return None


def _compliance(demo: Demonstration, template: dict[str, Any] | None) -> FloatArray:
    """K_C⁻¹ of the translational stiffness the demonstration was made with, in task axes
    (K_C is diagonal in world axes) [m/N]: the recording's own gains, else the template's."""
    k = np.array(DEFAULT_STIFFNESS)
    for gains in (demo.meta.get("gains"), (template or {}).get("gains")):
        try:
            value = gains["stiffness"]["translation"]  # type: ignore[index]
            arr = np.broadcast_to(np.asarray(value, float), (3,))
        except (KeyError, TypeError, ValueError):
            continue
        if np.all(arr > 0):
            k = np.array(arr)
            break
    rt = np.eye(3)
    frame = demo.meta.get("task_frame")
    if isinstance(frame, dict) and "quaternion" in frame:
        rt = quat_to_matrix(np.asarray(frame["quaternion"], float))
    out: FloatArray = rt.T @ np.diag(1.0 / k) @ rt
    return out
