"""The compiled policy as JSON (``tskill describe --json``)."""

from __future__ import annotations

import json

from tactile_dsl.language.compiler import check_document
from tactile_dsl.language.describe import policy_to_dict
from tactile_dsl.language.source import parse_source_text

from ..edits import UNSCREW


def test_json_has_no_infinities_and_targets_are_objects() -> None:
    result = check_document(parse_source_text(UNSCREW.read_text(), "t.yaml"))
    assert result.policy is not None
    data = policy_to_dict(result.policy)

    json.dumps(data, allow_nan=False)
    targets = [t["target"] for p in data["primitives"] for t in p["transitions"]]
    assert {"kind": "repeat", "index": None, "id": None} in targets
