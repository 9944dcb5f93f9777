"""The record of passed preflights, and the check a robot run makes against it.

A pass is recorded under a key, the SHA-256 of the skill file's bytes, its overrides, the
control options and tskill's version (:func:`preflight_key`), in ``$TSKILL_PREFLIGHT_DIR``
(default ``~/.cache/tskill/preflight``), with every task pose it passed at.
:func:`require_preflight` refuses a robot run unless a pass of the same key covers its task
pose: within :data:`POSE_TOLERANCE_M` and :data:`POSE_TOLERANCE_RAD`.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import TskillError
from ..geometry import quat_angle

__all__ = [
    "POSE_TOLERANCE_M",
    "POSE_TOLERANCE_RAD",
    "pose_distance",
    "preflight_key",
    "record_pass",
    "require_preflight",
    "store_dir",
    "valid_poses",
    "within",
]

POSE_TOLERANCE_M = 0.002  # a robot's task pose this close to a preflighted one is covered [m]
POSE_TOLERANCE_RAD = 0.02  # ... and this close in orientation [rad]


def preflight_key(path: str | Path, overrides: list[str], feedforward: bool = True) -> str:
    """SHA-256 of the skill file's bytes, its overrides (order-independent), the control law's
    options and tskill's version: any of them changes what the robot is asked to do."""
    from .. import __version__

    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise TskillError(f"{path}: cannot read: {exc.strerror or exc}") from None
    h = hashlib.sha256(raw)
    for o in sorted(overrides):
        h.update(b"\0" + o.encode("utf-8"))
    h.update(f"\0feedforward={feedforward}\0tskill={__version__}".encode())
    return h.hexdigest()


def store_dir() -> Path:
    root = os.environ.get("TSKILL_PREFLIGHT_DIR")
    return Path(root) if root else Path.home() / ".cache" / "tskill" / "preflight"


def record_pass(
    key: str,
    path: str | Path,
    overrides: list[str],
    body: dict[str, Any],
    pose: list[float],
    scene_own: bool,
) -> None:
    """Write the pass (``body``: the report), adding the task pose it simulated (x, y, z, qw,
    qx, qy, qz; whether it was the scene's own) to those the record already holds."""
    store = store_dir()
    record = store / f"{key}.json"
    known: list[tuple[list[float], bool]] = []
    with contextlib.suppress(OSError, ValueError):  # none yet, or unreadable: written anew
        known = valid_poses(json.loads(record.read_text(encoding="utf-8")))
    hosts: dict[str, Any] = {}
    with contextlib.suppress(OSError, ValueError, AttributeError, TypeError):  # written anew
        hosts = dict(json.loads(record.read_text(encoding="utf-8")).get("machine_timing") or {})
    if not any(within(pose, p) and own == scene_own for p, own in known):
        known.append((pose, scene_own))
    poses = [{"pose": p, "scene_own": own} for p, own in known]
    timing = dict(body.get("machine_timing") or {})
    if "host" in timing:  # the latest verdict of each host that ran the preflight
        hosts[str(timing.pop("host"))] = timing
    body = {
        "skill_file": str(path),
        "overrides": sorted(overrides),
        **body,
        "machine_timing": hosts,
        "task_poses": poses,
    }
    try:
        store.mkdir(parents=True, exist_ok=True)
        record.write_text(json.dumps(body, indent=2) + "\n", encoding="utf-8")
    except OSError as exc:
        raise TskillError(f"{store}: cannot record the preflight: {exc.strerror}") from None


def valid_poses(body: Any) -> list[tuple[list[float], bool]]:
    """The task poses a record's pass covers: seven finite numbers each (the quaternion of unit
    norm) and whether it was the scene's own; ValueError for a record that is not a pass."""
    if not isinstance(body, dict) or body.get("passed") is not True:
        raise ValueError("not a passed preflight")
    entries = body.get("task_poses")
    if not isinstance(entries, list):
        raise ValueError("no task_poses: written by an older tskill")
    out = []
    for e in entries:
        pose = e.get("pose") if isinstance(e, dict) else None
        if not (isinstance(pose, list) and len(pose) == 7 and isinstance(e.get("scene_own"), bool)):
            raise ValueError(f"a malformed task pose entry {e!r}")
        numbers = all(isinstance(v, int | float) and not isinstance(v, bool) for v in pose)
        try:
            finite = numbers and all(math.isfinite(float(v)) for v in pose)
        except OverflowError:  # an integer too large for a float
            finite = False
        if not finite:
            raise ValueError(f"a task pose that is not seven finite numbers {pose!r}")
        if abs(math.sqrt(sum(v * v for v in pose[3:])) - 1.0) > 1e-3:
            raise ValueError(f"a task pose whose quaternion is not of unit norm {pose!r}")
        out.append(([float(v) for v in pose], e["scene_own"]))
    return out


def pose_distance(a: list[float], b: list[float]) -> tuple[float, float]:
    """Position [m] and rotation [rad] between two poses (x, y, z, qw, qx, qy, qz)."""
    dx = float(np.linalg.norm(np.subtract(a[:3], b[:3])))
    return dx, quat_angle(np.array(a[3:]), np.array(b[3:]))


def within(a: list[float], b: list[float]) -> bool:
    dx, dr = pose_distance(a, b)
    return dx <= POSE_TOLERANCE_M and dr <= POSE_TOLERANCE_RAD


def require_preflight(
    path: str | Path,
    overrides: list[str],
    feedforward: bool = True,
    task_pose: tuple[float, ...] | None = None,
    host: str | None = None,
) -> str:
    """The key of a passed preflight of this file and parameters, at ``task_pose`` (within
    tolerance) if given, else at the scene's own; raises if there is none. ``host``: the
    machine that will drive a robot; refused if the preflight measured its loop timing and it
    failed there (a preflight run elsewhere says nothing about it)."""
    key = preflight_key(path, overrides, feedforward)
    record = store_dir() / f"{key}.json"
    sets = "".join(f" --set {o}" for o in sorted(overrides))
    sets += "" if feedforward else " --no-feedforward"
    pose_arg = "" if task_pose is None else " --task-pose " + ",".join(f"{v:g}" for v in task_pose)
    command = f"Run `tskill preflight {path}{sets}{pose_arg}` first."
    if not record.exists():
        raise TskillError(
            f"{path}: no passed preflight for this file with these parameters; the robot is not "
            f"moved. {command}"
        )
    body: Any = None
    try:
        body = json.loads(record.read_text(encoding="utf-8"))
        known = valid_poses(body)
    except (OSError, ValueError) as exc:
        known, why = [], str(exc)
    else:
        why = "it lists no task pose that passed"
    if not known:
        raise TskillError(
            f"{record}: an unreadable or outdated preflight record ({why}); the robot is not "
            f"moved. {command}"
        )
    if host is not None:
        _require_machine_timing(body, host, path)
    if task_pose is None:
        if not any(own for _, own in known):
            raise TskillError(
                f"{path}: the preflights of this file were at given task poses, not at the "
                f"scene's own; the robot is not moved. {command}"
            )
        return key
    wanted = [float(v) for v in task_pose]
    if not any(within(wanted, p) for p, _ in known):
        dx, dr = min(pose_distance(wanted, p) for p, _ in known)
        raise TskillError(
            f"{path}: no passed preflight at this task pose (the nearest preflighted one is "
            f"{dx * 1e3:.1f} mm and {math.degrees(dr):.1f}° away; within "
            f"{POSE_TOLERANCE_M * 1e3:g} mm and {math.degrees(POSE_TOLERANCE_RAD):.1f}° counts); "
            f"the robot is not moved. {command}"
        )
    return key


def _require_machine_timing(body: Any, host: str, path: str | Path) -> None:
    """Refuse when the record holds a failed loop-timing verdict of ``host``."""
    hosts = body.get("machine_timing") if isinstance(body, dict) else None
    verdict = hosts.get(host) if isinstance(hosts, dict) else None
    if not isinstance(verdict, dict) or verdict.get("ok") is not False:
        return
    failed = [
        f"{c.get('check')} {c.get('value')} (limit {c.get('limit')} {c.get('unit', '')})"
        for c in verdict.get("checks", [])
        if isinstance(c, dict) and not c.get("ok")
    ]
    raise TskillError(
        f"{path}: the preflight on this machine ({host}) measured a loop too slow to drive the "
        f"robot's 1 kHz cycle: {'; '.join(failed)}; the robot is not moved. The skill's own "
        "checks passed: run on a real-time kernel with the machine otherwise idle, and run "
        "`tskill preflight` again here."
    )
