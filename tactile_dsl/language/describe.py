"""Plain descriptions of a compiled policy: a JSON-ready dict, and the blending state machine
(Alg. 1, eqs. 17–20) as a Mermaid state diagram."""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..compiled import CompiledPrimitive, CompiledSkill, CompiledTransition

__all__ = ["describe_condition", "describe_transition", "policy_to_dict", "policy_to_mermaid"]


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return [_jsonable(v) for v in value.tolist()]
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, enum.Enum):
        return value.value
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        out = {f.name: _jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
        return out
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    return value


def policy_to_dict(policy: CompiledSkill) -> dict[str, Any]:
    """The compiled policy as JSON-ready data (arrays as lists, enums as their values)."""
    data: dict[str, Any] = _jsonable(policy)
    for p_data, p in zip(data["primitives"], policy.primitives, strict=True):
        p_data["symbol"] = p.kind.symbol
        for t_data, t in zip(p_data["transitions"], p.transitions, strict=True):
            t_data["when"] = t.name
            t_data["target"] = {
                "kind": t.target.kind,
                "index": t.target.index if t.target.kind == "primitive" else None,
                "id": policy.primitives[t.target.index].id
                if t.target.kind == "primitive"
                else None,
            }
    return data


def _n(x: float) -> str:
    return f"{x:g}"


def describe_condition(t: CompiledTransition) -> str:
    """The transition's condition in one line, units stated."""
    return t.condition.describe()


def describe_transition(t: CompiledTransition, primitives: tuple[CompiledPrimitive, ...]) -> str:
    """``condition -> target [μ, effects]``, marked when it is a default."""
    effects = [f"μ={t.mu}"]
    if t.contact_loss:
        effects.append("g = last pose in contact" if t.resume_at_contact else "g = its own goal")
    default = " (default)" if t.implicit else ""
    target = t.target.describe(primitives)
    return f"{describe_condition(t)} -> {target} [{', '.join(effects)}]{default}"


def policy_to_mermaid(policy: CompiledSkill) -> str:
    """The blending state machine: primitives as states, transitions as labelled edges."""
    prims = policy.primitives
    # state ids are generated (p0, p1, ...): a primitive may be called 'note' or 'failed',
    # which Mermaid reads as keywords or would merge with our own states
    sid = [f"p{p.index}" for p in prims]
    lines = ["stateDiagram-v2", f"    %% skill {policy.name} {policy.version}: blending of Alg. 1"]
    for p in prims:
        lines.append(f'    state "{p.id} ({p.kind.symbol} {p.kind.value})" as {sid[p.index]}')
    uses_fail = any(t.target.kind == "fail" for p in prims for t in p.transitions)
    crit = policy.success
    if policy.repeat is not None:
        lines.append("    state repeat_decision <<choice>>")
        uses_fail = uses_fail or crit is not None  # a criterion unmet after max_count fails
    if uses_fail:
        lines.append('    state "failed" as failed')
    lines.append(f"    [*] --> {sid[0]}")
    for p in prims:
        for t in p.transitions:
            label = describe_condition(t).replace(":", " ")
            if t.contact_loss:
                g = "last pose in contact" if t.resume_at_contact else "its own goal"
                label += f" / μ=0, g = {g}"
            kind = t.target.kind
            dest = {
                "primitive": sid[t.target.index] if kind == "primitive" else "",
                "repeat": "repeat_decision",
                "end": "[*]",
                "fail": "failed",
            }[kind]
            lines.append(f"    {sid[p.index]} --> {dest}: {label}")
    if policy.repeat is not None:
        r = policy.repeat
        after = sid[r.last + 1] if r.last + 1 < len(prims) else "[*]"
        if crit is None:  # no criterion: the block runs max_count times
            lines.append(f"    repeat_decision --> {after}: {r.max_count} blocks done")
            lines.append(f"    repeat_decision --> {sid[r.first]}: fewer than {r.max_count} blocks")
        else:
            more = f", then {r.after_success} blocks more" if r.after_success else ""
            lines.append(f"    repeat_decision --> {after}: {crit.describe()}{more}")
            lines.append(
                f"    repeat_decision --> {sid[r.first]}: not yet, fewer than {r.max_count} blocks"
            )
            lines.append(
                f"    repeat_decision --> failed: {r.max_count} blocks done, criterion not met"
            )
    if uses_fail:
        lines.append("    failed --> [*]")
    return "\n".join(lines) + "\n"
