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


def test_a_skill_without_a_criterion_is_described_as_succeeding_by_its_primitives() -> None:
    from tactile_dsl.language.describe import policy_to_mermaid

    from ..edits import edit

    text = edit(
        UNSCREW,
        "success:\n  {kind: displacement, axis: [0, 0, 1], at_least: 0.00148,\n"
        "   from: first_contact, in_contact: true}\n",
        "",
    )
    text = text.replace("      - {when: success}", "", 1)
    result = check_document(parse_source_text(text, "t.yaml"))
    assert result.policy is not None and result.policy.success is None
    assert policy_to_dict(result.policy)["success"] is None
    mermaid = policy_to_mermaid(result.policy)
    # the repeated block runs its 12 times and ends the skill; no criterion can fail it
    assert "    repeat_decision --> [*]: 12 blocks done\n" in mermaid
    assert "    repeat_decision --> p0: fewer than 12 blocks\n" in mermaid
    assert "criterion not met" not in mermaid
