"""Running on a real Panda safely: the preflight, its record, and the Franka run.

``preflight``: the skill, with the same parameters, simulated on the MuJoCo Panda; it passes when
the skill succeeds and no limit is exceeded, and reports the margin to each: joint torques and
the torque rate (as commanded), joint positions and velocities, the tool's Cartesian speeds,
and the contact force against the reflex threshold the skill sets. A passed preflight is
recorded under a key, the SHA-256 of the skill file's bytes and of its overrides, in
``$TSKILL_PREFLIGHT_DIR`` (default ``~/.cache/tskill/preflight``).

``run_on_robot``: refuses to move a robot unless a preflight of the same file and parameters
passed; connects through the Franka backend (``pylibfranka``; the address ``sim:`` serves the
stand-in with the skill's simulated scene behind it, which exercises the same code path); with
``dry_run`` the loop runs and records, but every command is zero torque on top of the robot's
gravity compensation.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .backends import franka_standin
from .backends.base import bind
from .backends.franka_backend import DynamicsSource, FrankaBackend, collision_thresholds
from .compiler import load_skill
from .errors import TskillError
from .panda_limits import (
    MAX_ANGULAR_SPEED_RAD_S,
    MAX_TRANSLATIONAL_SPEED_M_S,
    Q_MAX_RAD,
    Q_MIN_RAD,
    VELOCITY_MAX_RAD_S,
)
from .robot.panda import build_pinocchio
from .runner import RunOptions, RunResult, _split_overrides, prepare, run_on_backend, run_skill

__all__ = ["PreflightReport", "preflight", "preflight_key", "run_on_robot"]

JOINT_MARGIN_RAD = 0.05  # a joint must stay this far inside its limits [rad]


@dataclass
class PreflightReport:
    key: str
    passed: bool
    checks: list[dict[str, Any]] = field(default_factory=list)  # name, value, limit, margin, ok
    summary: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {"key": self.key, "passed": self.passed, "checks": self.checks}


def preflight_key(path: str | Path, overrides: list[str], feedforward: bool = True) -> str:
    """SHA-256 of the skill file's bytes, its overrides (order-independent), the control law's
    options and tskill's version: any of them changes what the robot is asked to do."""
    from . import __version__

    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise TskillError(f"{path}: cannot read: {exc.strerror or exc}") from None
    h = hashlib.sha256(raw)
    for o in sorted(overrides):
        h.update(b"\0" + o.encode("utf-8"))
    h.update(f"\0feedforward={feedforward}\0tskill={__version__}".encode())
    return h.hexdigest()


def _store() -> Path:
    root = os.environ.get("TSKILL_PREFLIGHT_DIR")
    return Path(root) if root else Path.home() / ".cache" / "tskill" / "preflight"


def _check(name: str, value: float, limit: float, unit: str) -> dict[str, Any]:
    return {
        "check": name,
        "value": round(value, 5),
        "limit": round(limit, 5),
        "margin": round(limit - value, 5),
        "unit": unit,
        "ok": bool(value <= limit),
    }


def preflight(
    path: str | Path,
    overrides: list[str],
    out_dir: Path | None = None,
    feedforward: bool = True,
) -> PreflightReport:
    """Simulate the skill and check it against the robot's limits; record a pass."""
    key = preflight_key(path, overrides, feedforward)
    with tempfile.TemporaryDirectory() as tmp:
        opts = RunOptions(list(overrides), out_dir=out_dir or Path(tmp) / "run")
        opts.feedforward = feedforward
        run = run_skill(path, opts)
    s = run.summary
    params, _ = _split_overrides(overrides)
    skill = load_skill(path, params)  # (the run above compiled it already: no errors here)
    lim, motion = s["limits"], s["motion"]
    checks = [
        {"check": "skill succeeded", "value": s["success"], "ok": bool(s["success"])},
        _check("torque |τ|/τ_max", lim["max_torque_ratio"], 1.0, "-"),
        _check("steps with τ clipped to τ_max", lim["torque_clipped_steps"], 0, "steps"),
        _check(
            "contact force against the reflex threshold",
            s["contact_force_n"]["max"],
            skill.limits.reflex_force,
            "N",
        ),
        _check("tool speed", motion["tip_speed_max_m_s"], MAX_TRANSLATIONAL_SPEED_M_S, "m/s"),
        _check(
            "tool angular speed",
            motion["tip_angular_speed_max_rad_s"],
            MAX_ANGULAR_SPEED_RAD_S,
            "rad/s",
        ),
    ]
    for j in range(7):
        lo = motion["q_min_rad"][j] - (Q_MIN_RAD[j] + JOINT_MARGIN_RAD)
        hi = (Q_MAX_RAD[j] - JOINT_MARGIN_RAD) - motion["q_max_rad"][j]
        checks.append(
            {
                "check": f"joint {j + 1} within its limits ({JOINT_MARGIN_RAD:g} rad inside)",
                "value": [motion["q_min_rad"][j], motion["q_max_rad"][j]],
                "limit": [Q_MIN_RAD[j], Q_MAX_RAD[j]],
                "margin": round(min(lo, hi), 5),
                "unit": "rad",
                "ok": bool(min(lo, hi) >= 0.0),
            }
        )
        checks.append(
            _check(
                f"joint {j + 1} speed",
                motion["dq_abs_max_rad_s"][j],
                VELOCITY_MAX_RAD_S[j],
                "rad/s",
            )
        )
    # (the commanded torque rate is limited to 1 Nm per cycle by the controller itself; its
    # clipped steps are reported, not failed)
    passed = all(c["ok"] for c in checks)
    report = PreflightReport(key, passed, checks, s)
    if passed:
        store = _store()
        try:
            store.mkdir(parents=True, exist_ok=True)
            (store / f"{key}.json").write_text(
                json.dumps(
                    {"skill_file": str(path), "overrides": sorted(overrides), **report.as_dict()},
                    indent=2,
                )
                + "\n",
                encoding="utf-8",
            )
        except OSError as exc:
            raise TskillError(f"{store}: cannot record the preflight: {exc.strerror}") from None
    return report


def require_preflight(path: str | Path, overrides: list[str], feedforward: bool = True) -> str:
    key = preflight_key(path, overrides, feedforward)
    record = _store() / f"{key}.json"
    if not record.exists():
        sets = "".join(f" --set {o}" for o in sorted(overrides))
        sets += "" if feedforward else " --no-feedforward"
        raise TskillError(
            f"{path}: no passed preflight for this file with these parameters; the robot is not "
            f"moved. Run `tskill preflight {path}{sets}` first."
        )
    return key


def run_on_robot(
    path: str | Path,
    options: RunOptions,
    robot_ip: str,
    *,
    task_pose: tuple[float, ...] | None = None,
    dynamics: DynamicsSource = "pinocchio",
) -> RunResult:
    """Run the skill on a Panda at ``robot_ip`` (``sim`` for the simulated stand-in) after a
    passed preflight of the same file and parameters; ``dynamics``: the controller's model,
    pinocchio's or the robot's own (libfranka's ``Model``)."""
    simulated = robot_ip == "sim"
    if not simulated and any(o.startswith("scene.") for o in options.overrides):
        raise TskillError(
            "--set scene.* changes the simulation only: on a robot the preflight must see the "
            "world the robot works in (use the skill's own simulation settings)"
        )
    if not simulated and (options.disturb_at or options.viewer):
        raise TskillError("--disturb and --viewer belong to the simulation, not to a robot")
    if simulated and task_pose is not None:
        raise TskillError("--task-pose is for a robot; the stand-in takes the scene's task frame")
    require_preflight(path, options.overrides, options.feedforward)
    skill, scene = prepare(path, options)
    for t in options.disturb_at:
        scene.schedule_disturbance(t)
    lim = skill.limits
    thresholds = collision_thresholds(lim.max_contact_force, lim.reflex_force)
    metrics = None
    franka = None
    if simulated:
        franka_standin.serve(robot_ip, scene, build_pinocchio(skill.tool))
        franka = franka_standin
        position, quaternion = scene.perceived_position, scene.task_quaternion
        d = scene.data
        metrics = {name: bind(fn, d) for name, fn in scene._metric_fns.items()}
    elif task_pose is None:
        raise TskillError(
            "--task-pose x,y,z,qw,qx,qy,qz is needed on a robot: the workpiece's task frame in "
            "the robot's base frame, as perception or a calibration gives it"
        )
    else:
        position, quaternion = np.array(task_pose[:3]), np.array(task_pose[3:])
    backend = FrankaBackend(
        robot_ip,
        skill.tool,
        thresholds=thresholds,
        franka=franka,
        task_position=position,
        task_quaternion=quaternion,
        metrics=metrics,
        dynamics=dynamics,
    )
    return run_on_backend(path, skill, backend, options)


def parse_task_pose(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise TskillError(f"--task-pose {text!r}: seven numbers x,y,z,qw,qx,qy,qz") from None
    ok = len(values) == 7 and all(np.isfinite(values))
    if not ok or not np.isclose(np.linalg.norm(values[3:]), 1.0, atol=1e-3):
        raise TskillError(
            f"--task-pose {text!r}: seven finite numbers x,y,z [m] and qw,qx,qy,qz, a unit "
            "quaternion"
        )
    q = np.asarray(values[3:]) / np.linalg.norm(values[3:])
    return (*values[:3], *(float(v) for v in q))
