"""The compiler: a skill file -> checked, resolved, immutable :class:`CompiledSkill`.

Stages, each reporting every problem it finds with its position:

1. read and parse the YAML (:mod:`~tactile_dsl.language.source`);
2. validate the types against the strict models (:mod:`~tactile_dsl.language.schema`);
3. apply ``--set params.NAME=VALUE`` overrides to θ (Alg. 1 line 2, eq. 19) and resolve every
   ``$name`` reference (:mod:`~tactile_dsl.language.resolve`);
4. check the structure (:mod:`~tactile_dsl.language.structure`): ids, the primitive order of
   the taxonomy (§4.1: contact is established before force is applied, and broken at the
   end), the repeated block;
5. compile the tool, the limits and each primitive's motion, force and gains
   (:mod:`~tactile_dsl.language.primitives`: unit quaternions, positive durations and gains,
   forces below the skill's limit and the limit below the robot's reflex threshold, speeds
   inside the limits) and its transitions (:mod:`~tactile_dsl.language.transitions`: targets,
   contact loss returning to an establish_contact, Alg. 1 line 10 and eq. 20);
6. check the total time, the motion tables' memory budget and the simulated scene, and warn
   about values that are legal but implausible (:mod:`~tactile_dsl.language.plausibility`).

Pydantic ends here: the compiled policy is frozen dataclasses and read-only numpy arrays.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

from ..compiled import CompiledLimits, CompiledPrimitive, CompiledSkill, PrimitiveKind, TruthCheck
from ..errors import Problem, SkillFileError
from ..scene_catalog import METRIC_UNITS
from .criteria import compile_criterion
from .overrides import Override, parse_overrides
from .plausibility import check_plausibility
from .primitives import (
    compile_approach,
    compile_force,
    compile_gains,
    compile_limits,
    compile_motion,
    compile_tool,
)
from .report import Loc, Report
from .resolve import Resolver
from .schema import Skill
from .schema.bounds import SUCCESS_VALUE
from .source import SourceDocument, load_source, parse_source_text
from .structure import Layout, check_simulation, check_total_time, layout
from .transitions import compile_transitions
from .validation import validate_model

__all__ = ["CheckResult", "check_document", "check_skill", "compile_skill", "load_skill"]


@dataclass(frozen=True, slots=True)
class CheckResult:
    """The outcome of checking one file: the policy when there is no error, and all problems
    (command-line ones first, then the file's by position)."""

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
    user's mistake). ``overrides``: ``params.NAME=VALUE`` texts or parsed overrides."""
    try:
        doc = load_source(path)
    except SkillFileError as exc:
        return CheckResult(str(path), None, exc.problems)
    return check_document(doc, overrides)


def check_document(doc: SourceDocument, overrides: Iterable[str | Override] = ()) -> CheckResult:
    """Validate and compile a document already read, collecting every problem."""
    try:
        parsed = _parse_overrides(overrides)
    except SkillFileError as exc:
        return CheckResult(doc.path, None, exc.problems)
    model, problems = validate_model(Skill, doc)
    report = Report(doc)
    for problem in (*doc.warnings, *problems):
        report.add(problem)
    if model is None:
        return CheckResult(doc.path, None, tuple(report.sorted()))
    assert isinstance(model, Skill)
    policy = _compile(report, model, parsed)
    return CheckResult(doc.path, None if report.failed else policy, tuple(report.sorted()))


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


def _compile(report: Report, model: Skill, overrides: Sequence[Override]) -> CompiledSkill:
    """The compiled policy; problems go to ``report`` (the policy is meaningless when one of
    them is an error). The stages run in a fixed order, the order problems are found in."""
    r = Resolver(report, model, overrides)
    lay = layout(report, model)
    limits = compile_limits(r, model)
    primitives = tuple(_primitive(r, model, lay, i, limits) for i in range(len(model.primitives)))
    success = None if model.success is None else compile_criterion(model.success, ("success",), r)
    sim = model.simulation
    check = None
    if sim is not None and sim.check is not None:
        check = TruthCheck(
            sim.check.metric,
            METRIC_UNITS[sim.check.metric],
            r.scalar(sim.check.at_least, ("simulation", "check", "at_least"), SUCCESS_VALUE),
        )
    check_total_time(report, primitives, lay.repeat, limits)
    check_plausibility(report, model, primitives, limits)
    check_simulation(report, model)
    r.warn_unused()
    task_frame = model.task_frame
    return CompiledSkill(
        name=model.skill,
        version=model.version,
        description=model.description,
        robot=model.robot,
        source_path=report.doc.path,
        source_sha256=report.doc.sha256,
        overrides=MappingProxyType({o.name: o.value for o in overrides}),
        task_frame=task_frame if isinstance(task_frame, str) else task_frame.name,
        task_frame_description="" if isinstance(task_frame, str) else task_frame.description,
        tool=compile_tool(r, model),
        params=MappingProxyType(r.values()),
        primitives=primitives,
        repeat=lay.repeat,
        limits=limits,
        success=success,
        scene=None if model.simulation is None else model.simulation.scene,
        scene_settings=MappingProxyType(
            {} if model.simulation is None else dict(model.simulation.settings)
        ),
        plant=None if model.simulation is None else model.simulation.plant,
        check=check,
    )


def _primitive(
    r: Resolver, model: Skill, lay: Layout, i: int, limits: CompiledLimits
) -> CompiledPrimitive:
    p = model.primitives[i]
    loc: Loc = ("primitives", i)
    motion = compile_motion(r, p.motion, (*loc, "motion"), limits)
    force = compile_force(r, p, (*loc, "force"), motion, limits)
    gains = compile_gains(r, model, p.gains, (*loc, "gains"))
    transitions = compile_transitions(r, model, lay, i, motion, force, limits)
    kind = PrimitiveKind(p.kind)
    approach = compile_approach(r, p, (*loc, "approach"))
    return CompiledPrimitive(
        i, p.id, kind, p.description, motion, force, gains, transitions, approach
    )
