"""The compiler: a skill file -> checked, resolved, immutable :class:`CompiledSkill`.

Stages, each reporting every problem it finds with its position:

1. read and parse the YAML (:mod:`tactile_dsl.source`);
2. validate the types against the strict models (:mod:`tactile_dsl.schema`);
3. apply ``--set params.NAME=VALUE`` overrides to θ (Alg. 1 line 2, eq. 19);
4. resolve every ``$name`` reference and check the meaning: the primitive order of the taxonomy
   (§4.1: contact is established before force is applied, and broken at the end), transition
   targets (contact loss returns to an establish_contact, Alg. 1 line 10 and eq. 20), the
   repeated block, unit quaternions, positive durations and gains, forces below the skill's
   limit and the limit below the robot's reflex threshold, speeds inside the limits.

Pydantic ends here: the compiled policy is frozen dataclasses and read-only numpy arrays.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal

import numpy as np

from . import panda_limits
from .compiled import (
    ArrivedCondition,
    CompiledLimits,
    CompiledPrimitive,
    CompiledSkill,
    CompiledTransition,
    CompletedCondition,
    Condition,
    ContactLostCondition,
    ControllerGains,
    DmpParams,
    FloatArray,
    ForceAboveCondition,
    ForceProfile,
    MotionPolicy,
    PrimitiveKind,
    RepeatBlock,
    SuccessCondition,
    SuccessSpec,
    Target,
    TimeoutCondition,
    ToolModel,
    frozen_array,
)
from .errors import Problem, SkillFileError, did_you_mean
from .overrides import Override, parse_overrides
from .scene_catalog import METRIC_UNITS, SCENE_METRICS, check_settings
from .schema import Skill
from .schema import skill as lang
from .schema.types import ref_name
from .source import SourceDocument, load_source, parse_source_text
from .validation import validate_model

__all__ = ["CheckResult", "check_document", "check_skill", "compile_skill", "load_skill"]

Loc = tuple[str | int, ...]
ParamValue = float | tuple[float, ...]

RESERVED_TARGETS = ("next", "fail")
MIN_JERK_PEAK_SPEED_FACTOR = 1.875  # peak speed of a minimum-jerk profile = 1.875 d / T
_ALLOWED_CONDITIONS: dict[PrimitiveKind, tuple[str, ...]] = {
    PrimitiveKind.ESTABLISH_CONTACT: ("arrived", "force_above", "timeout"),
    PrimitiveKind.APPLY_FORCE: (
        "completed",
        "arrived",
        "force_above",
        "contact_lost",
        "success",
        "timeout",
    ),
    PrimitiveKind.BREAK_CONTACT: ("arrived", "timeout"),
}
_TOOL_ROD_RADIUS = 0.015  # [m], for the default tool inertia


@dataclass(frozen=True, slots=True)
class CheckResult:
    """The outcome of checking one file: the policy when there is no error, and all problems."""

    path: str
    policy: CompiledSkill | None
    problems: tuple[Problem, ...]

    @property
    def ok(self) -> bool:
        return self.policy is not None

    @property
    def errors(self) -> tuple[Problem, ...]:
        return tuple(p for p in self.problems if p.severity == "error")

    @property
    def warnings(self) -> tuple[Problem, ...]:
        return tuple(p for p in self.problems if p.severity == "warning")


def check_skill(path: str | Path, overrides: Iterable[str | Override] = ()) -> CheckResult:
    """Read, validate and compile a skill file, collecting every problem (never raising for a
    user's mistake)."""
    try:
        doc = load_source(path)
    except SkillFileError as exc:
        return CheckResult(str(path), None, exc.problems)
    return check_document(doc, overrides)


def check_document(doc: SourceDocument, overrides: Iterable[str | Override] = ()) -> CheckResult:
    try:
        parsed = _parse_overrides(overrides)
    except SkillFileError as exc:
        return CheckResult(doc.path, None, exc.problems)
    model, problems = validate_model(Skill, doc)
    if model is None:
        return CheckResult(doc.path, None, tuple(problems))
    assert isinstance(model, Skill)
    ctx = _Compiler(doc, model, parsed)
    policy = ctx.compile()
    failed = any(p.severity == "error" for p in ctx.problems)
    return CheckResult(doc.path, None if failed else policy, tuple(ctx.sorted_problems()))


def load_skill(path: str | Path, overrides: Iterable[str | Override] = ()) -> CompiledSkill:
    """Compile a skill file; raises :class:`SkillFileError` when it has errors."""
    result = check_skill(path, overrides)
    if result.policy is None:
        raise SkillFileError(result.problems)
    return result.policy


def compile_skill(
    text: str, path: str = "<string>", overrides: Iterable[str | Override] = ()
) -> CompiledSkill:
    """Compile skill text (e.g. from a test); raises :class:`SkillFileError` on errors."""
    result = check_document(parse_source_text(text, path), overrides)
    if result.policy is None:
        raise SkillFileError(result.problems)
    return result.policy


def _parse_overrides(overrides: Iterable[str | Override]) -> list[Override]:
    items = list(overrides)
    texts = [o for o in items if isinstance(o, str)]
    done = [o for o in items if isinstance(o, Override)]
    return done + parse_overrides(texts, namespaces=("params",)) if texts else done


def _quat_from_axis_angle(axis: FloatArray, angle: float) -> FloatArray:
    half = 0.5 * angle
    return np.concatenate(([math.cos(half)], math.sin(half) * axis))


@dataclass
class _Param:
    value: ParamValue
    loc: Loc
    used: bool = False
    overridden_by: str | None = None


@dataclass
class _Compiler:
    doc: SourceDocument
    model: Skill
    overrides: list[Override]
    problems: list[Problem] = field(default_factory=list)
    params: dict[str, _Param] = field(default_factory=dict)
    _in_contact_before: list[bool] = field(default_factory=list)

    # ------------------------------------------------------------------ reporting

    def error(self, loc: Loc, message: str, *, key: bool = False) -> None:
        self.problems.append(self.doc.problem(loc, message, key=key))

    def warn(self, loc: Loc, message: str) -> None:
        self.problems.append(self.doc.problem(loc, message, warning=True))

    def sorted_problems(self) -> list[Problem]:
        """Command-line problems first, then the file's by position; each reported once (a
        skill-level value used by every primitive is checked once per primitive)."""
        unique = list(dict.fromkeys(self.problems))
        cli = [p for p in unique if p.line == 0]
        infile = sorted((p for p in unique if p.line > 0), key=lambda p: (p.line, p.column))
        return cli + infile

    # ------------------------------------------------------------------ θ and references

    def _collect_params(self) -> None:
        for name, entry in self.model.params.items():
            raw = entry.value if isinstance(entry, lang.Param) else entry
            loc: Loc = (
                ("params", name, "value") if isinstance(entry, lang.Param) else ("params", name)
            )
            value: ParamValue = tuple(raw) if isinstance(raw, tuple | list) else float(raw)
            if isinstance(value, tuple) and not value:
                self.error(loc, "a parameter list needs at least one number")
            self.params[name] = _Param(value, loc)
        for o in self.overrides:
            p = self.params.get(o.name)
            if p is None:
                self.problems.append(
                    Problem(
                        o.origin,
                        0,
                        0,
                        ("params", o.name),
                        f"unknown parameter '{o.name}'; {did_you_mean(o.name, self.params)}",
                    )
                )
                continue
            if _shape(o.value) != _shape(p.value):
                self.problems.append(
                    Problem(
                        o.origin,
                        0,
                        0,
                        ("params", o.name),
                        f"'{o.name}' is {_shape_text(p.value)} in the file; the override gives "
                        f"{_shape_text(o.value)}",
                    )
                )
                continue
            p.value = o.value
            p.overridden_by = o.origin

    def _lookup(self, ref: str, loc: Loc) -> tuple[ParamValue, str, float] | None:
        name, sign = ref_name(ref)
        p = self.params.get(name)
        if p is None:
            self.error(loc, f"undefined parameter '${name}'; {did_you_mean(name, self.params)}")
            return None
        p.used = True
        return p.value, name, sign

    def scalar(self, value: float | str, loc: Loc, bound: str = "") -> float:
        """Resolve a number or ``$ref`` and check its bound; reports and returns NaN when it
        cannot."""
        if not isinstance(value, str):
            x = float(value)
        else:
            found = self._lookup(value, loc)
            if found is None:
                return math.nan
            pv, name, sign = found
            if isinstance(pv, tuple):
                self.error(loc, f"'${name}' is {_shape_text(pv)}; a single number is expected here")
                return math.nan
            x = sign * pv
        shown = f"{value} = {x:g}" if isinstance(value, str) else f"{x:g}"
        if bound == "positive" and not x > 0:
            self.error(loc, f"must be greater than 0, but is {shown}")
        elif bound == "nonnegative" and not x >= 0:
            self.error(loc, f"must be 0 or more, but is {shown}")
        return x

    def peek(self, value: float | str) -> float | None:
        """The value of a number or scalar ``$ref`` without reporting anything (for checks that
        combine values already checked where they stand)."""
        if not isinstance(value, str):
            return float(value)
        name, sign = ref_name(value)
        p = self.params.get(name)
        return sign * p.value if p is not None and isinstance(p.value, float) else None

    def vector(
        self, value: Sequence[float | str] | str, n: int, loc: Loc, bound: str = ""
    ) -> FloatArray:
        if isinstance(value, str):
            found = self._lookup(value, loc)
            if found is None:
                return np.full(n, math.nan)
            pv, name, sign = found
            if not isinstance(pv, tuple) or len(pv) != n:
                self.error(loc, f"'${name}' is {_shape_text(pv)}; {n} numbers are expected here")
                return np.full(n, math.nan)
            out = sign * np.array(pv, dtype=float)
            if bound == "positive" and not np.all(out > 0):
                self.error(loc, f"every element must be greater than 0, but {value} = {_fmt(out)}")
            elif bound == "nonnegative" and not np.all(out >= 0):
                self.error(loc, f"every element must be 0 or more, but {value} = {_fmt(out)}")
            return out
        return np.array(
            [self.scalar(v, (*loc, i), bound) for i, v in enumerate(value)], dtype=float
        )

    def scalar_or_vec3(self, value: float | str | tuple[float | str, ...], loc: Loc) -> FloatArray:
        if isinstance(value, tuple):
            return self.vector(value, 3, loc, "positive")
        if isinstance(value, str):
            found = self._lookup(value, loc)
            if found is not None and isinstance(found[0], tuple):
                return self.vector(value, 3, loc, "positive")
        return np.full(3, self.scalar(value, loc, "positive"))

    def orientation(self, value: Any, loc: Loc) -> FloatArray:
        """A unit quaternion (w, x, y, z) from a quaternion or {axis, angle}."""
        if isinstance(value, lang.AxisAngle):
            r = self.rotation_vector(value, loc)
            angle = float(np.linalg.norm(r))
            return _quat_from_axis_angle(r / angle if angle > 0 else r, angle)
        q = self.vector(value, 4, loc)
        norm = float(np.linalg.norm(q))
        if not math.isnan(norm) and abs(norm - 1.0) > 1e-3:
            self.error(loc, f"not a unit quaternion [w, x, y, z]: its norm is {norm:.4g}")
            return np.array([1.0, 0.0, 0.0, 0.0])
        return q / norm if norm > 0 else q

    def rotation_vector(self, value: Any, loc: Loc) -> FloatArray:
        """A rotation vector axis·angle [rad]; an {axis, angle} keeps its winding (an angle of
        4 rad stays 4 rad), a quaternion gives the short way round."""
        if isinstance(value, lang.AxisAngle):
            axis = self.vector(value.axis, 3, (*loc, "axis"))
            angle = self.scalar(value.angle, (*loc, "angle"))
            norm = float(np.linalg.norm(axis))
            if not math.isnan(norm) and norm < 1e-9:
                self.error((*loc, "axis"), "the rotation axis must not be zero")
                return np.zeros(3)
            return np.asarray(axis / norm * angle if norm > 0 else axis, dtype=float)
        q = self.orientation(value, loc)
        if q[0] < 0:
            q = -q
        n = float(np.linalg.norm(q[1:]))
        return np.asarray(q[1:] / n * 2.0 * math.atan2(n, q[0]) if n > 1e-12 else np.zeros(3))

    # ------------------------------------------------------------------ the compile

    def compile(self) -> CompiledSkill:
        m = self.model
        self._collect_params()
        ids = self._check_ids()
        repeat = self._repeat(ids)
        self._check_taxonomy(repeat)
        limits = self._limits()
        primitives = tuple(
            self._primitive(i, p, ids, repeat, limits) for i, p in enumerate(m.primitives)
        )
        success = SuccessSpec(
            m.success.metric,
            METRIC_UNITS[m.success.metric],
            self.scalar(m.success.at_least, ("success", "at_least"), "positive"),
        )
        self._check_total_time(primitives, repeat, limits)
        self._check_simulation()
        for name, p in self.params.items():
            if not p.used:
                self.warn(p.loc[:2], f"parameter '{name}' is never used")
        task_frame = m.task_frame
        return CompiledSkill(
            name=m.skill,
            version=m.version,
            description=m.description,
            robot=m.robot,
            source_path=self.doc.path,
            source_sha256=self.doc.sha256,
            overrides=MappingProxyType({o.name: o.value for o in self.overrides}),
            task_frame=task_frame if isinstance(task_frame, str) else task_frame.name,
            task_frame_description="" if isinstance(task_frame, str) else task_frame.description,
            tool=self._tool(),
            params=MappingProxyType({k: p.value for k, p in self.params.items()}),
            primitives=primitives,
            repeat=repeat,
            limits=limits,
            success=success,
            scene=None if m.simulation is None else m.simulation.scene,
            scene_settings=MappingProxyType(
                {} if m.simulation is None else dict(m.simulation.settings)
            ),
        )

    def _check_ids(self) -> dict[str, int]:
        ids: dict[str, int] = {}
        for i, p in enumerate(self.model.primitives):
            if p.id in RESERVED_TARGETS:
                self.error(
                    ("primitives", i, "id"),
                    f"'{p.id}' is reserved (a transition target); choose another id",
                )
            elif p.id in ids:
                self.error(
                    ("primitives", i, "id"),
                    f"duplicate primitive id '{p.id}' (also primitive {ids[p.id]})",
                )
            else:
                ids[p.id] = i
        return ids

    def _repeat(self, ids: dict[str, int]) -> RepeatBlock | None:
        r = self.model.repeat
        if r is None:
            return None
        n = len(self.model.primitives)
        first = self._primitive_ref(r.first, ids, ("repeat", "first"), 0)
        last = self._primitive_ref(r.last, ids, ("repeat", "last"), n - 1)
        if first is None or last is None:
            return None
        if first > last:
            self.error(
                ("repeat", "last"),
                f"the block's last primitive '{r.last}' comes before its first '{r.first}'",
            )
            return None
        return RepeatBlock(first, last, r.max_count)

    def _primitive_ref(
        self, name: str | None, ids: dict[str, int], loc: Loc, default: int
    ) -> int | None:
        if name is None:
            return default
        if name not in ids:
            self.error(loc, f"unknown primitive '{name}'; {did_you_mean(name, ids)}")
            return None
        return ids[name]

    def _check_taxonomy(self, repeat: RepeatBlock | None) -> None:
        """§4.1: establish contact (P1) before applying force (P2); break it (P3) at the end."""
        prims = self.model.primitives
        in_contact = False
        state_at: list[bool] = []
        for i, p in enumerate(prims):
            state_at.append(in_contact)
            loc: Loc = ("primitives", i, "kind")
            if p.kind == "establish_contact":
                if in_contact:
                    self.error(
                        loc,
                        f"'{p.id}' establishes contact while already in contact; "
                        "break contact (break_contact) first",
                    )
                in_contact = True
            elif p.kind == "apply_force":
                if not in_contact:
                    self.error(
                        loc,
                        f"'{p.id}' applies force before contact is established; "
                        "put an establish_contact primitive before it",
                    )
                in_contact = True
            else:
                if not in_contact:
                    self.error(loc, f"'{p.id}' breaks contact that was never established")
                in_contact = False
        state_at.append(in_contact)
        self._in_contact_before = state_at  # [i]: in contact when primitive i starts
        if in_contact:
            self.error(
                ("primitives", len(prims) - 1, "kind"),
                "a skill must end by breaking contact: the last primitive must be break_contact",
            )
        if not any(p.kind == "apply_force" for p in prims):
            self.warn(("primitives",), "the skill has no apply_force primitive")
        if repeat is not None and state_at[repeat.first] != state_at[repeat.last + 1]:
            self.error(
                ("repeat",),
                "the repeated block must end in the contact state it starts in "
                "(e.g. from establish_contact to break_contact)",
            )

    def _limits(self) -> CompiledLimits:
        lim = self.model.limits
        if lim.max_contact_force >= lim.reflex_force:
            self.error(
                ("limits", "max_contact_force"),
                f"{lim.max_contact_force:g} N must sit below limits.reflex_force "
                f"({lim.reflex_force:g} N), or the robot's reflex stops the skill first",
            )
        lo, hi = np.array(lim.workspace.min), np.array(lim.workspace.max)
        if np.any(lo >= hi):
            self.error(
                ("limits", "workspace"), "workspace.min must be below workspace.max on every axis"
            )
        return CompiledLimits(
            max_contact_force=lim.max_contact_force,
            max_tool_speed=lim.max_tool_speed,
            max_tool_angular_speed=lim.max_tool_angular_speed,
            workspace_min=frozen_array(lo),
            workspace_max=frozen_array(hi),
            timeout=lim.timeout,
            reflex_force=lim.reflex_force,
        )

    def _tool(self) -> ToolModel:
        t = self.model.tool
        tip = np.array(t.tip)
        length = float(np.linalg.norm(tip))
        if length > 0.5:
            self.warn(
                ("tool", "tip"),
                f"the tool tip is {length:.2f} m from the flange; is that in metres?",
            )
        com = np.array(t.center_of_mass) if t.center_of_mass is not None else 0.5 * tip
        if t.inertia is not None:
            inertia = np.array(t.inertia)
        else:
            i_perp = t.mass * length**2 / 12.0
            i_axial = 0.5 * t.mass * _TOOL_ROD_RADIUS**2
            inertia = np.maximum([i_perp, i_perp, i_axial], 1e-6)
        return ToolModel(
            name=t.name,
            tip_position=frozen_array(tip),
            tip_orientation=frozen_array(
                self.orientation(t.tip_orientation, ("tool", "tip_orientation"))
            ),
            mass=t.mass,
            center_of_mass=frozen_array(com),
            inertia=frozen_array(inertia),
        )

    # ------------------------------------------------------------------ primitives

    def _primitive(
        self,
        i: int,
        p: lang.Primitive,
        ids: dict[str, int],
        repeat: RepeatBlock | None,
        limits: CompiledLimits,
    ) -> CompiledPrimitive:
        loc: Loc = ("primitives", i)
        kind = PrimitiveKind(p.kind)
        motion = self._motion(p.motion, (*loc, "motion"), limits)
        force = self._force(p, (*loc, "force"), motion, limits)
        gains = self._gains(p.gains, (*loc, "gains"))
        transitions = self._transitions(i, p, kind, motion, force, ids, repeat, limits)
        return CompiledPrimitive(i, p.id, kind, p.description, motion, force, gains, transitions)

    def _motion(
        self, m: lang.GoalMotion | lang.OffsetMotion, loc: Loc, limits: CompiledLimits
    ) -> MotionPolicy:
        duration = self.scalar(m.duration, (*loc, "duration"), "positive")
        d = m.dmp
        dmp = DmpParams(
            n_basis=d.basis_functions,
            alpha_z=d.alpha_z,
            beta_z=d.beta_z if d.beta_z is not None else d.alpha_z / 4.0,
            alpha_s=d.alpha_s,
            integration=d.integration,
            weights_position=self._weights(d, "position", (*loc, "dmp", "weights", "position")),
            weights_orientation=self._weights(
                d, "orientation", (*loc, "dmp", "weights", "orientation")
            ),
            scale_position=self._scales(
                d, "position_scale", (*loc, "dmp", "weights", "position_scale")
            ),
            scale_orientation=self._scales(
                d, "orientation_scale", (*loc, "dmp", "weights", "orientation_scale")
            ),
        )
        position: FloatArray | None = None
        orientation: FloatArray | None = None
        rotation: FloatArray | None = None
        frame: Literal["task", "tool"] = "task"
        if isinstance(m, lang.GoalMotion):
            mode: Literal["goal", "offset"] = "goal"
            g = m.goal
            if g.position is None and g.orientation is None:
                self.error((*loc, "goal"), "a goal needs a position, an orientation or both")
            if g.position is not None:
                position = self.vector(g.position, 3, (*loc, "goal", "position"))
                if np.all(np.isfinite(position)) and (
                    np.any(position < limits.workspace_min)
                    or np.any(position > limits.workspace_max)
                ):
                    self.error(
                        (*loc, "goal", "position"),
                        f"goal {_fmt(position)} m lies outside limits.workspace "
                        f"[{_fmt(limits.workspace_min)}, {_fmt(limits.workspace_max)}]",
                    )
            if g.orientation is not None:
                orientation = self.orientation(g.orientation, (*loc, "goal", "orientation"))
        else:
            mode = "offset"
            o = m.offset
            frame = o.frame
            position = self.vector(o.translation, 3, (*loc, "offset", "translation"))
            if o.rotation is not None:
                rotation = self.rotation_vector(o.rotation, (*loc, "offset", "rotation"))
                angle = float(np.linalg.norm(rotation))
                if dmp.weights_orientation is not None and angle > math.pi:
                    self.error(
                        (*loc, "offset", "rotation"),
                        f"a rotation of {angle:.3g} rad (more than π) with learned "
                        "orientation weights is not supported; split it into two primitives",
                    )
            if duration > 0 and dmp.weights_position is None:
                speed = MIN_JERK_PEAK_SPEED_FACTOR * float(np.linalg.norm(position)) / duration
                if speed > limits.max_tool_speed:
                    self.error(
                        (*loc, "duration"),
                        f"the motion's peak speed would be {speed:.3g} m/s, above "
                        f"limits.max_tool_speed ({limits.max_tool_speed:g} m/s); "
                        "lengthen the duration",
                    )
            if rotation is not None and duration > 0 and dmp.weights_orientation is None:
                speed = MIN_JERK_PEAK_SPEED_FACTOR * float(np.linalg.norm(rotation)) / duration
                if speed > limits.max_tool_angular_speed:
                    self.error(
                        (*loc, "duration"),
                        f"the motion's peak angular speed would be {speed:.3g} rad/s, above "
                        f"limits.max_tool_angular_speed ({limits.max_tool_angular_speed:g} "
                        "rad/s); lengthen the duration",
                    )
        return MotionPolicy(
            mode=mode,
            duration=duration,
            position=None if position is None else frozen_array(position),
            orientation=None if orientation is None else frozen_array(orientation),
            rotation=None if rotation is None else frozen_array(rotation),
            frame=frame,
            dmp=dmp,
        )

    def _scales(self, d: lang.DmpSettings, which: str, loc: Loc) -> FloatArray | None:
        values = None if d.weights is None else getattr(d.weights, which)
        if values is None:
            return None
        if len(values) != 3:
            self.error(loc, f"expected 3 entries (a number or null per axis), got {len(values)}")
            return None
        if any(v is not None and not v > 0 for v in values):
            self.error(loc, "a fixed scale must be a positive number (or null for eq. 6)")
            return None
        return frozen_array([math.nan if v is None else v for v in values])

    def _weights(self, d: lang.DmpSettings, which: str, loc: Loc) -> FloatArray | None:
        rows = None if d.weights is None else getattr(d.weights, which)
        if rows is None:
            return None
        n = d.basis_functions
        if len(rows) != 3 or any(len(r) != n for r in rows):
            shape = f"{len(rows)} rows of {sorted({len(r) for r in rows})}"
            self.error(loc, f"expected 3 rows of {n} weights (dmp.basis_functions), got {shape}")
            return None
        w = np.array(rows, dtype=float)
        if not np.all(np.isfinite(w)):
            self.error(loc, "weights must be finite numbers")
            return None
        return frozen_array(w)

    def _force(
        self, p: lang.Primitive, loc: Loc, motion: MotionPolicy, limits: CompiledLimits
    ) -> ForceProfile:
        zeros6, zeros3 = frozen_array(np.zeros(6)), frozen_array(np.zeros(3))
        if not isinstance(p, lang.ApplyForce):
            return ForceProfile("none", zeros6, "task", zeros3, zeros3)
        f = p.force
        if isinstance(f, lang.WrenchForce):
            w = self.vector(f.wrench, 6, (*loc, "wrench"))
            magnitude = float(np.linalg.norm(w[:3]))
            if magnitude >= limits.max_contact_force:
                self.error(
                    (*loc, "wrench"),
                    f"the desired force {magnitude:.3g} N must be below "
                    f"limits.max_contact_force ({limits.max_contact_force:g} N)",
                )
            torque = float(np.linalg.norm(w[3:]))
            if torque >= panda_limits.CARTESIAN_REFLEX_TORQUE_NM:
                self.error(
                    (*loc, "wrench"),
                    f"the desired torque {torque:.3g} Nm is not below the Panda's Cartesian "
                    f"torque reflex threshold ({panda_limits.CARTESIAN_REFLEX_TORQUE_NM:g} Nm)",
                )
            if np.all(w == 0):
                self.warn(
                    (*loc, "wrench"), "the desired wrench is zero: this primitive applies no force"
                )
            return ForceProfile("wrench", frozen_array(w), f.frame, zeros3, zeros3)
        omega = self.vector(f.stiffness, 3, (*loc, "stiffness"), "nonnegative")
        x_zf = self.vector(f.zero_force_position, 3, (*loc, "zero_force_position"))
        if motion.mode == "goal" and motion.position is not None:
            at_goal = float(np.linalg.norm(omega * (x_zf - motion.position)))
            if at_goal >= limits.max_contact_force:
                self.error(
                    (*loc, "stiffness"),
                    f"at the goal the model asks for {at_goal:.3g} N (eq. 8), not below "
                    f"limits.max_contact_force ({limits.max_contact_force:g} N)",
                )
        return ForceProfile("stiffness", zeros6, "task", frozen_array(omega), frozen_array(x_zf))

    def _gains(self, own: lang.Gains | None, loc: Loc) -> ControllerGains:
        """Defaults <- the skill's gains <- the primitive's gains, field by field."""
        layers: list[tuple[lang.Gains, Loc]] = [(self.model.gains, ("gains",))]
        if own is not None:
            layers.append((own, loc))
        k_t = np.full(3, lang.DEFAULT_TRANSLATIONAL_STIFFNESS)
        k_r = np.full(3, lang.DEFAULT_ROTATIONAL_STIFFNESS)
        ratio: float | None = lang.DEFAULT_DAMPING_RATIO
        damping: FloatArray | None = None
        values = {
            "nullspace_stiffness": lang.DEFAULT_NULLSPACE_STIFFNESS,
            "kp": lang.DEFAULT_FORCE_KP,
            "ki": lang.DEFAULT_FORCE_KI,
            "kd": lang.DEFAULT_FORCE_KD,
            "integral_limit": lang.DEFAULT_FORCE_INTEGRAL_LIMIT,
            "delta_frc": lang.DEFAULT_DELTA_FRC,
        }
        for g, gl in layers:
            if g.stiffness is not None:
                if g.stiffness.translation is not None:
                    k_t = self.scalar_or_vec3(
                        g.stiffness.translation, (*gl, "stiffness", "translation")
                    )
                if g.stiffness.rotation is not None:
                    k_r = self.scalar_or_vec3(g.stiffness.rotation, (*gl, "stiffness", "rotation"))
            if isinstance(g.damping, lang.DampingRatio):
                ratio, damping = (
                    self.scalar(g.damping.ratio, (*gl, "damping", "ratio"), "positive"),
                    None,
                )
            elif isinstance(g.damping, lang.Damping):
                ratio = None
                damping = np.concatenate(
                    (
                        self.scalar_or_vec3(g.damping.translation, (*gl, "damping", "translation")),
                        self.scalar_or_vec3(g.damping.rotation, (*gl, "damping", "rotation")),
                    )
                )
            if g.nullspace_stiffness is not None:
                values["nullspace_stiffness"] = self.scalar(
                    g.nullspace_stiffness, (*gl, "nullspace_stiffness"), "positive"
                )
            if g.delta_frc is not None:
                values["delta_frc"] = self.scalar(g.delta_frc, (*gl, "delta_frc"), "positive")
            if g.force_pid is not None:
                for name in ("kp", "ki", "kd", "integral_limit"):
                    v = getattr(g.force_pid, name)
                    if v is not None:
                        bound = "positive" if name == "integral_limit" else "nonnegative"
                        values[name] = self.scalar(v, (*gl, "force_pid", name), bound)
        for stiff, limit, unit, name in (
            (k_t, 5000.0, "N/m", "translation"),
            (k_r, 300.0, "Nm/rad", "rotation"),
        ):
            if np.any(stiff > limit):
                self.warn(
                    (*layers[-1][1], "stiffness", name),
                    f"a stiffness above {limit:g} {unit} is unusually stiff for a Panda in "
                    "contact: expect large forces from small position errors",
                )
        return ControllerGains(
            stiffness=frozen_array(np.concatenate((k_t, k_r))),
            damping_ratio=ratio,
            damping=None if damping is None else frozen_array(damping),
            nullspace_stiffness=values["nullspace_stiffness"],
            kp=values["kp"],
            ki=values["ki"],
            kd=values["kd"],
            integral_limit=values["integral_limit"],
            delta_frc=values["delta_frc"],
        )

    # ------------------------------------------------------------------ transitions

    def _transitions(
        self,
        i: int,
        p: lang.Primitive,
        kind: PrimitiveKind,
        motion: MotionPolicy,
        force: ForceProfile,
        ids: dict[str, int],
        repeat: RepeatBlock | None,
        limits: CompiledLimits,
    ) -> tuple[CompiledTransition, ...]:
        loc: Loc = ("primitives", i, "transitions")
        written: list[tuple[Any, Loc, bool]] = []
        if p.transitions is not None:
            written = [(t, (*loc, j), False) for j, t in enumerate(p.transitions)]
        else:
            default: Any = (
                lang.Completed(when="completed")
                if kind is PrimitiveKind.APPLY_FORCE
                else lang.Arrived(when="arrived")
            )
            written = [(default, loc, True)]
        present = {t.when for t, _, _ in written}
        if kind is PrimitiveKind.APPLY_FORCE and "contact_lost" not in present:
            written.insert(0, (lang.ContactLost(when="contact_lost"), loc, True))
        if "timeout" not in present and not math.isnan(motion.duration):
            written.append(
                (lang.Timeout(when="timeout", after=3.0 * motion.duration + 2.0), loc, True)
            )
        out: list[CompiledTransition] = []
        for t, tloc, implicit in written:
            if t.when not in _ALLOWED_CONDITIONS[kind]:
                self.error(
                    (*tloc, "when"),
                    f"'{t.when}' is not a transition of {kind.value}; valid: "
                    + ", ".join(_ALLOWED_CONDITIONS[kind]),
                )
                continue
            condition = self._condition(t, tloc, motion, limits)
            target = self._target(i, t, tloc, kind, ids, repeat, implicit)
            if target is None:
                continue
            contact_loss = isinstance(t, lang.ContactLost)
            if isinstance(condition, ContactLostCondition):
                where = tloc if implicit else (*tloc, "force_below")
                if target.kind == "primitive":
                    self._check_hysteresis(condition, target.index, where, implicit)
                self._check_force_above_loss(i, condition, force, where, implicit)
            mu = 0 if contact_loss or target.kind == "fail" else 1
            out.append(CompiledTransition(condition, target, mu, contact_loss, implicit))
        if (
            written
            and not any(tr.target.kind != "fail" and not tr.reset_goal_to_contact for tr in out)
            and len(out) == len(written)
        ):
            self.error(
                loc,
                f"'{p.id}' has no transition that leads on (only to fail or back after a "
                "contact loss); add one, e.g. {when: arrived}",
            )
        return tuple(out)

    def _check_force_above_loss(
        self, i: int, lost: ContactLostCondition, force: ForceProfile, loc: Loc, implicit: bool
    ) -> None:
        """A primitive that presses with less than its contact-loss threshold loses contact by
        design and would return to establish_contact for ever."""
        if force.mode == "wrench":
            pressed = float(np.linalg.norm(force.wrench[:3]))
        else:
            return  # eq. (8): the force depends on the motion; judged at run time
        if math.isfinite(pressed) and pressed <= lost.force_below:
            which = "the default contact_lost" if implicit else "contact_lost"
            self.error(
                loc,
                f"the desired force {pressed:.3g} N is not above the force below which "
                f"{which} counts contact as lost ({lost.force_below:g} N): the primitive would "
                "lose contact by design",
            )

    def _check_hysteresis(
        self, lost: ContactLostCondition, p1_index: int, loc: Loc, implicit: bool
    ) -> None:
        """Contact must count as lost below a force under the one at which the establish_contact
        it returns to counts it as made, or the two would chatter."""
        p1 = self.model.primitives[p1_index]
        made = [
            x
            for t in p1.transitions or ()
            if isinstance(t, lang.ForceAbove) and (x := self.peek(t.threshold)) is not None
        ]
        if made and lost.force_below >= min(made):
            fix = (
                "add a contact_lost transition with a lower force_below, or raise the threshold"
                if implicit
                else "lower force_below"
            )
            which = "the default contact_lost" if implicit else "contact_lost"
            self.error(
                loc,
                f"{which} counts contact as lost below {lost.force_below:g} N, not below the "
                f"{min(made):g} N at which '{p1.id}' counts it as made; {fix}",
            )

    def _condition(
        self, t: Any, loc: Loc, motion: MotionPolicy, limits: CompiledLimits
    ) -> Condition:
        if isinstance(t, lang.Arrived):
            return ArrivedCondition(
                self.scalar(t.position_tolerance, (*loc, "position_tolerance"), "positive"),
                self.scalar(t.orientation_tolerance, (*loc, "orientation_tolerance"), "positive"),
            )
        if isinstance(t, lang.Completed):
            tol = (
                None
                if t.force_tolerance is None
                else self.scalar(t.force_tolerance, (*loc, "force_tolerance"), "positive")
            )
            return CompletedCondition(tol)
        if isinstance(t, lang.ForceAbove):
            threshold = self.scalar(t.threshold, (*loc, "threshold"), "positive")
            if threshold >= limits.max_contact_force:
                self.error(
                    (*loc, "threshold"),
                    f"{threshold:g} N is not below limits.max_contact_force "
                    f"({limits.max_contact_force:g} N): the limit would stop the skill first",
                )
            axis: FloatArray | None = None
            if t.axis is not None:
                a = self.vector(t.axis, 3, (*loc, "axis"))
                norm = float(np.linalg.norm(a))
                if not math.isnan(norm) and norm < 1e-9:
                    self.error((*loc, "axis"), "the axis must not be zero")
                else:
                    axis = frozen_array(a / norm)
            return ForceAboveCondition(threshold, axis)
        if isinstance(t, lang.ContactLost):
            return ContactLostCondition(
                self.scalar(t.force_below, (*loc, "force_below"), "positive"),
                self.scalar(t.min_duration, (*loc, "min_duration"), "positive"),
            )
        if isinstance(t, lang.Timeout):
            after = self.scalar(t.after, (*loc, "after"), "positive")
            if after < motion.duration:
                self.warn(
                    (*loc, "after"),
                    f"the timeout ({after:g} s) is shorter than the motion ({motion.duration:g} s)",
                )
            return TimeoutCondition(after)
        return SuccessCondition()

    def _target(
        self,
        i: int,
        t: Any,
        loc: Loc,
        kind: PrimitiveKind,
        ids: dict[str, int],
        repeat: RepeatBlock | None,
        implicit: bool,
    ) -> Target | None:
        prims = self.model.primitives
        if isinstance(t, lang.ContactLost):
            if t.then == "fail":
                return Target("fail")
            if t.then is None:
                before = [j for j in range(i - 1, -1, -1) if prims[j].kind == "establish_contact"]
                if not before:
                    self.error(
                        loc, "contact_lost needs an establish_contact primitive before this one"
                    )
                    return None
                return Target("primitive", before[0])
            j = ids.get(t.then)
            if j is None:
                self.error(
                    (*loc, "then"), f"unknown primitive '{t.then}'; {did_you_mean(t.then, ids)}"
                )
                return None
            if prims[j].kind != "establish_contact" or j >= i:
                self.error(
                    (*loc, "then"),
                    f"after a contact loss the skill repeats an earlier establish_contact "
                    f"(Alg. 1 line 10); '{t.then}' is not one",
                )
                return None
            return Target("primitive", j)
        then = t.then
        if then == "fail":
            return Target("fail")
        if then == "next":
            return self._next(i, repeat)
        j = ids.get(then)
        if j is None:
            self.error(
                (*loc, "then"),
                f"unknown target '{then}'; {did_you_mean(then, [*RESERVED_TARGETS, *ids])}",
            )
            return None
        if (
            j > i
            and self._in_contact_before
            and (self._in_contact_before[i + 1] != self._in_contact_before[j])
        ):
            state = {True: "in contact", False: "out of contact"}
            self.error(
                (*loc, "then"),
                f"after '{prims[i].id}' the tool is {state[self._in_contact_before[i + 1]]}, but "
                f"'{then}' starts {state[self._in_contact_before[j]]}: the jump skips the "
                "taxonomy's order (P1 before P2, P3 to break contact)",
            )
            return None
        if j <= i:
            self.error(
                (*loc, "then"),
                f"'{then}' is not after this primitive: transitions jump forward; use "
                "'repeat' to run primitives again",
            )
            return None
        if (
            repeat is not None
            and repeat.first < j <= repeat.last
            and not repeat.first <= i <= repeat.last
        ):
            self.error(
                (*loc, "then"),
                f"'{then}' lies inside the repeated block; jump to its first primitive",
            )
            return None
        return Target("primitive", j)

    def _next(self, i: int, repeat: RepeatBlock | None) -> Target:
        if repeat is not None and i == repeat.last:
            return Target("repeat")
        if i + 1 < len(self.model.primitives):
            return Target("primitive", i + 1)
        return Target("end")

    def _check_simulation(self) -> None:
        """The scene's settings exist and are in range, and the scene reports the metric the
        success criterion is written on."""
        sim = self.model.simulation
        if sim is None:
            return
        for name, message in check_settings(sim.scene, sim.settings):
            self.error(("simulation", "settings", name), message, key=True)
        reported = SCENE_METRICS[sim.scene]
        if self.model.success.metric != reported:
            self.error(
                ("success", "metric"),
                f"the {sim.scene} scene reports '{reported}', not '{self.model.success.metric}'",
            )

    def _check_total_time(
        self,
        primitives: tuple[CompiledPrimitive, ...],
        repeat: RepeatBlock | None,
        limits: CompiledLimits,
    ) -> None:
        total = 0.0
        for p in primitives:
            count = repeat.max_count if repeat and repeat.first <= p.index <= repeat.last else 1
            total += count * p.motion.duration
        if not total > limits.timeout:
            return
        if repeat is not None:
            self.warn(
                ("limits", "timeout"),
                f"{repeat.max_count} repetitions take {total:.0f} s of motion, more than "
                f"limits.timeout ({limits.timeout:g} s): the skill may time out before "
                "its last repetition",
            )
        else:
            self.error(
                ("limits", "timeout"),
                f"the primitives' motions take {total:.0f} s, more than limits.timeout "
                f"({limits.timeout:g} s): the skill would always time out",
            )


def _shape(v: ParamValue) -> int:
    return len(v) if isinstance(v, tuple) else 0


def _shape_text(v: ParamValue) -> str:
    return f"a list of {len(v)} numbers" if isinstance(v, tuple) else "a single number"


def _fmt(a: FloatArray) -> str:
    return "[" + ", ".join(f"{x:g}" for x in a) + "]"
