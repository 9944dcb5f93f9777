"""The scripted operator of a teleoperated demonstration: timed velocity commands, as the seed's
haptic device used as a velocity joystick sends them (§4.2).

An operator file (YAML, e.g. ``demos/unscrew.operator.yaml``) names the scene, the tool and the
impedance the robot is steered with, and lists commands: a tool velocity ``linear`` [m/s] and
``angular`` [rad/s] about the task frame's axes, held for ``duration`` [s] or ``until`` a contact
force condition holds (what an operator feeling the contact through the device does), and blocks
of commands repeated ``repeat`` times. Its ``tool``, ``gains`` and ``simulation`` sections are
those of a skill file, checked by the same compiler, so that the taught skill can carry them.

Errors name the file, line and field, as for skill files.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Discriminator, Field, Tag, model_validator

from ..compiled import ControllerGains, FloatArray, ToolModel
from ..errors import Problem, SkillFileError
from ..language.compiler import check_document
from ..language.schema.bounds import ANGULAR_VELOCITY_RAD_S, VELOCITY_M_S
from ..language.schema.skill import Gains, Simulation, StrictModel, Tool
from ..language.schema.types import Vector
from ..language.source import SourceDocument, load_source
from ..language.validation import validate_model

__all__ = ["Command", "OperatorScript", "load_operator"]

Seconds = Annotated[float, Field(gt=0, le=600)]


class Until(StrictModel):
    """A contact condition that ends a command (checked every control step)."""

    force_above: float | None = Field(
        None, gt=0, description="End when the contact force |f| exceeds this [N]."
    )
    force_below: float | None = Field(
        None, ge=0, description="End when the contact force |f| falls below this [N]."
    )
    hold: float = Field(
        0.05,
        ge=0,
        le=5,
        description="... and has stayed there this long [s] (an impact's spike is not a press).",
    )

    @model_validator(mode="after")
    def _one(self) -> Until:
        if (self.force_above is None) == (self.force_below is None):
            raise ValueError("give exactly one of force_above or force_below")
        return self


class VelocityCommand(StrictModel):
    """Move the tool at a constant velocity (task-frame axes) for a time or until a contact
    condition."""

    linear: Annotated[tuple[float, ...], Vector(3, "[x, y, z]", VELOCITY_M_S, refs=False)] = Field(
        (0.0, 0.0, 0.0), description="Tool-tip velocity along the task axes [m/s]."
    )
    angular: Annotated[
        tuple[float, ...], Vector(3, "[x, y, z]", ANGULAR_VELOCITY_RAD_S, refs=False)
    ] = Field((0.0, 0.0, 0.0), description="Tool angular velocity about the task axes [rad/s].")
    duration: Seconds | None = Field(
        None, description="How long to hold the command [s] (required without `until`)."
    )
    until: Until | None = Field(None, description="End the command on this contact condition.")
    max_duration: Seconds | None = Field(
        None,
        description="With `until`: the demonstration fails if the condition has not held after "
        "this long [s]. Default 10 s.",
    )
    note: str | None = Field(None, description="What the operator is doing, for the reader.")

    @model_validator(mode="after")
    def _ends(self) -> VelocityCommand:
        if self.duration is None and self.until is None:
            raise ValueError("a command needs a `duration` [s] or an `until` condition")
        if self.duration is not None and self.until is not None:
            raise ValueError("give a `duration` or an `until` condition, not both")
        if self.max_duration is not None and self.until is None:
            raise ValueError("`max_duration` goes with `until`")
        if float(np.linalg.norm(self.linear)) > 0.25:
            raise ValueError("`linear` faster than 0.25 m/s: a demonstration is slower")
        if float(np.linalg.norm(self.angular)) > 2.0:
            raise ValueError("`angular` faster than 2 rad/s: a demonstration is slower")
        return self


class RepeatBlock(StrictModel):
    """Commands run ``repeat`` times in a row."""

    repeat: int = Field(ge=1, le=100, description="How many times to run `commands`.")
    commands: list[VelocityCommand] = Field(min_length=1, description="The repeated commands.")


def _command_tag(value: Any) -> str:
    if isinstance(value, RepeatBlock) or (isinstance(value, dict) and "repeat" in value):
        return "repeat"
    return "command"


AnyCommand = Annotated[
    Annotated[VelocityCommand, Tag("command")] | Annotated[RepeatBlock, Tag("repeat")],
    Discriminator(_command_tag),
]


class OperatorScript(StrictModel):
    """A scripted teleoperation session."""

    operator: Literal["scripted"] = Field(description="The kind of operator: 'scripted'.")
    description: str = Field("", description="What the demonstration shows.")
    tool: Tool = Field(description="The tool mounted at the flange (as in a skill file).")
    gains: Gains | None = Field(
        None, description="The impedance the operator steers the robot with (as in a skill)."
    )
    simulation: Simulation = Field(description="The scene the demonstration is recorded in.")
    max_contact_force: float = Field(
        30.0, gt=0, le=100, description="The session stops above this contact force [N]."
    )
    commands: list[AnyCommand] = Field(
        min_length=1, description="The operator's commands, in order."
    )


@dataclass(frozen=True)
class Command:
    """One command, expanded (repeat blocks unrolled), task-frame velocities."""

    index: int  # position in the expanded list
    label: str  # where it came from in the file, e.g. 'commands.3.commands.1 (pass 2)'
    linear: FloatArray  # (3,) [m/s]
    angular: FloatArray  # (3,) [rad/s]
    duration: float | None  # [s]
    force_above: float | None  # [N]
    force_below: float | None  # [N]
    hold: float  # how long the force condition must hold [s]
    max_duration: float  # [s]
    line: int  # of the command in the file


@dataclass(frozen=True)
class Operator:
    path: str
    sha256: str
    script: OperatorScript
    tool: ToolModel
    gains: ControllerGains
    scene: str
    settings: dict[str, float]
    commands: tuple[Command, ...]


def _compile_setup(doc: SourceDocument) -> tuple[ToolModel, ControllerGains, str, dict[str, float]]:
    """The tool, gains and scene through the skill compiler, on a skill made of the operator
    file's sections (their positions are the file's, so errors point into it)."""
    data = doc.data
    skill: dict[str, Any] = {
        "skill": "teleoperation",
        "version": "1",
        "tool": data["tool"],
        "task_frame": "task",
        "primitives": [
            {"id": f"hold{i}", "kind": k, "motion": {"offset": {}, "duration": 1.0}}
            for i, k in enumerate(("establish_contact", "break_contact"))
        ],
        # a placeholder: the synthetic skill is compiled for its tool, gains and scene only
        "success": {"kind": "force_held", "at_least": 1.0, "duration": 0.0},
        "simulation": data["simulation"],
    }
    if data.get("gains") is not None:
        skill["gains"] = data["gains"]
    synthetic = SourceDocument(doc.path, doc.text, skill, doc.positions, doc.sha256)
    result = check_document(synthetic)
    if result.policy is None:
        raise SkillFileError(result.errors)
    pol = result.policy
    return pol.tool, pol.primitives[0].gains, str(pol.scene), dict(pol.scene_settings)


def load_operator(path: str | Path) -> Operator:
    """Read and check an operator file; raises :class:`SkillFileError` with every problem."""
    doc = load_source(path)
    model, problems = validate_model(OperatorScript, doc)
    if model is None:
        raise SkillFileError(problems)
    assert isinstance(model, OperatorScript)
    tool, gains, scene, settings = _compile_setup(doc)
    commands: list[Command] = []

    def add(c: VelocityCommand, loc: tuple[str | int, ...], label: str) -> None:
        line, _ = doc.position(loc)
        commands.append(
            Command(
                index=len(commands),
                label=label,
                linear=np.array(c.linear, float),
                angular=np.array(c.angular, float),
                duration=c.duration,
                force_above=None if c.until is None else c.until.force_above,
                force_below=None if c.until is None else c.until.force_below,
                hold=0.0 if c.until is None else c.until.hold,
                max_duration=c.max_duration or 10.0,
                line=line,
            )
        )

    for i, item in enumerate(model.commands):
        if isinstance(item, RepeatBlock):
            for k in range(item.repeat):
                for j, c in enumerate(item.commands):
                    loc = ("commands", i, "commands", j)
                    add(c, loc, f"commands.{i}.commands.{j} (pass {k + 1})")
        else:
            add(item, ("commands", i), f"commands.{i}")
    if sum(c.duration or c.max_duration for c in commands) > 900.0:
        line, col = doc.position(("commands",), key=True)
        raise SkillFileError(
            [
                Problem(
                    doc.path,
                    line,
                    col,
                    ("commands",),
                    "the commands may take more than 15 minutes: split the demonstration",
                )
            ]
        )
    return Operator(str(path), doc.sha256, model, tool, gains, scene, settings, tuple(commands))
