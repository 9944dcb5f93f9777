"""The skill language: strict pydantic models of a skill file and their JSON Schema."""

from __future__ import annotations

import json
from typing import Any

from .skill import Skill
from .types import is_ref, ref_name

__all__ = ["Skill", "is_ref", "json_schema", "json_schema_text", "ref_name"]


def json_schema() -> dict[str, Any]:
    """The JSON Schema of a skill file (what editors use to complete and check it)."""
    schema = Skill.model_json_schema(mode="validation")
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", **schema}


def json_schema_text() -> str:
    """The JSON Schema as committed in ``schemas/skill.schema.json``."""
    return json.dumps(json_schema(), indent=2, ensure_ascii=False, sort_keys=False) + "\n"
