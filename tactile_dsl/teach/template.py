"""What a template skill gives a taught one: its sections taken over, its transitions' targets
renamed to the taught primitives, P1's contact threshold; the compliance the demonstration was
made with; and the checks that a template fits the demonstration.
Templates are the parsed YAML (plain dicts), checked as skills before they get here."""

from __future__ import annotations

import re
from typing import Any

import numpy as np

from ..compiled import FloatArray
from ..errors import TskillError
from ..geometry import quat_to_matrix
from .demonstration import Demonstration

__all__ = [
    "DEFAULT_STIFFNESS",
    "check_template",
    "compliance",
    "map_target",
    "p1_threshold_of",
    "referenced_params",
    "template_sections",
]

DEFAULT_STIFFNESS = (1000.0, 1000.0, 1000.0)  # [N/m] without gains in the recording/template


def template_sections(template: dict[str, Any]) -> dict[str, Any]:
    keep = ("description", "robot", "tool", "task_frame", "gains", "limits", "success")
    return {k: template[k] for k in keep if k in template}


def referenced_params(obj: Any, out: set[str]) -> set[str]:
    if isinstance(obj, str):
        out.update(re.findall(r"\$([A-Za-z_][A-Za-z0-9_]*)", obj))
    elif isinstance(obj, dict):
        for v in obj.values():
            referenced_params(v, out)
    elif isinstance(obj, list):
        for v in obj:
            referenced_params(v, out)
    return out


def map_target(tr: Any, id_map: dict[str, str], own: str) -> Any:
    """A template transition with its `then` target renamed to the taught primitive of the
    same kind; a target that becomes the transition's own primitive (the template had two of
    that kind, one is taught) is dropped: the transition goes on to the next."""
    if isinstance(tr, dict) and isinstance(tr.get("then"), str) and tr["then"] in id_map:
        target = id_map[tr["then"]]
        if target == own:
            return {k: v for k, v in tr.items() if k != "then"}
        return {**tr, "then": target}
    return tr


def check_template(template: dict[str, Any], path: str, demo: Demonstration) -> None:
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


def p1_threshold_of(template: dict[str, Any] | None) -> float | None:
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


def compliance(
    demo: Demonstration, template: dict[str, Any] | None, gains: Any = None
) -> FloatArray:
    """K_C⁻¹ of the translational stiffness the demonstration was made with, in task axes
    (K_C is diagonal in world axes) [m/N]: the recording's own gains, else ``gains`` (a
    ``--tool`` file's), else the template's, else :data:`DEFAULT_STIFFNESS`."""
    k = np.array(DEFAULT_STIFFNESS)
    for source in (demo.meta.get("gains"), gains, (template or {}).get("gains")):
        try:
            value = source["stiffness"]["translation"]  # type: ignore[index]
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
