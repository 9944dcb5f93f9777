"""The skill language's front end: a YAML skill file -> its problems, with positions, or the
compiled policy (:class:`~tactile_dsl.compiled.CompiledSkill`).

Modules: ``source`` (YAML with positions), ``schema`` (the strict pydantic models and their
JSON Schema), ``validation`` (pydantic's errors as positioned problems), ``overrides``
(``--set NS.NAME=VALUE``), ``resolve`` (θ and ``$ref``s), ``structure`` (ids, taxonomy order,
repeat), ``primitives`` (motion, force, gains, tool, limits), ``transitions`` and
``conditions`` (one module per transition condition, a registry keyed by ``when``),
``compiler`` (the stages in order), ``describe`` (the compiled policy as data or a diagram).
"""

from __future__ import annotations

from .compiler import CheckResult, check_document, check_skill, compile_skill, load_skill
from .describe import describe_condition, describe_transition, policy_to_dict, policy_to_mermaid
from .overrides import Override, parse_overrides
from .schema import Skill, json_schema, json_schema_text
from .source import SourceDocument, load_source, parse_source_bytes, parse_source_text

__all__ = [
    "CheckResult",
    "Override",
    "Skill",
    "SourceDocument",
    "check_document",
    "check_skill",
    "compile_skill",
    "describe_condition",
    "describe_transition",
    "json_schema",
    "json_schema_text",
    "load_skill",
    "load_source",
    "parse_overrides",
    "parse_source_bytes",
    "parse_source_text",
    "policy_to_dict",
    "policy_to_mermaid",
]
