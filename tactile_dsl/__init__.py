"""tskill: tactile disassembly skills for the Franka Panda, written as YAML files.

The package implements the framework of ReconCycle deliverable D3.1 ("A General Framework for
Tactile Skill Definition in Robotic Disassembly"): every tactile skill is three manipulation
primitives, P1 establish contact, P2 apply the force/motion profile, P3 break contact, each a DMP
for motion plus a force profile, run by a force/impedance controller and chained by a blending
strategy.

Notation (the seed's): x pose, x_d desired pose, x0 start and g goal of a DMP, f_d desired
wrench, f_ext measured external wrench, Ω virtual stiffness, x_zf zero-force point, K_C and D_C
Cartesian stiffness and damping, ρ_frc the force shaping function of width δ_frc, μ the blending
weight, θ the parameter server. SI units; quaternions (w, x, y, z).

Dependencies point one way: schema -> compiler -> motion/force encoding -> policy (blending)
-> control -> backend interface. The names below load on first use, so that importing the
package (the command line's first step) costs next to nothing.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .compiled import CompiledSkill, PrimitiveKind
    from .errors import Problem, SkillFileError, TskillError
    from .language.compiler import CheckResult, check_skill, compile_skill, load_skill

    __version__: str
_LAZY = {
    "CheckResult": ".language.compiler",
    "check_skill": ".language.compiler",
    "compile_skill": ".language.compiler",
    "load_skill": ".language.compiler",
    "CompiledSkill": ".compiled",
    "PrimitiveKind": ".compiled",
    "Problem": ".errors",
    "SkillFileError": ".errors",
    "TskillError": ".errors",
}

__all__ = [
    "CheckResult",
    "CompiledSkill",
    "PrimitiveKind",
    "Problem",
    "SkillFileError",
    "TskillError",
    "__version__",
    "check_skill",
    "compile_skill",
    "load_skill",
]


def _version() -> str:
    # importlib.metadata takes a noticeable share of the command line's start: read on first use
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("tskill")
    except PackageNotFoundError:  # running from a source tree that is not installed
        return "0+unknown"


def __getattr__(name: str) -> Any:
    if name == "__version__":
        value = _version()
        globals()["__version__"] = value
        return value
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module 'tactile_dsl' has no attribute {name!r}")
