"""Running on a real Panda safely: the preflight, its record, and the Franka run.

``preflight``: the skill, with the same parameters, simulated on the MuJoCo Panda, with its
workpiece where the robot will find it (``task_pose``) or where its scene puts it; it passes when
the skill succeeds and no limit is exceeded, and reports the margin to each:

- joint torques as commanded (|τ| ≤ τ_max, none clipped);
- the torque rate: the controller limits every command to 1000 Nm/s, so what is checked is how
  often it had to (at most :data:`RATE_LIMITED_SHARE` of the steps: a law that keeps outrunning
  the robot's rate is not ready for it), with the largest rate the law asked for;
- the external torque on each joint (Jᵀ of the tool's contact wrench) against the upper joint
  collision threshold the Franka backend sets, and the contact force and moment against the
  Cartesian reflex thresholds;
- joint positions (:data:`JOINT_MARGIN_RAD` inside the limits) and velocities, the tool's
  Cartesian speeds;
- the loop's compute time per cycle on this machine: its 99th percentile within
  :data:`LOOP_P99_LIMIT_US`, half the 1 ms period (libfranka needs the rest), and at most
  :data:`OVERRUN_SHARE` of the cycles over 1 ms (a robot stops on a run of lost commands; an
  occasional one is the host's, a periodic one the skill's); its 99.9th percentile and maximum
  are reported.

A passed preflight is recorded under a key, the SHA-256 of the skill file's bytes, its overrides
and the control options, in ``$TSKILL_PREFLIGHT_DIR`` (default ``~/.cache/tskill/preflight``),
with every task pose it passed at.

``run_on_robot``: refuses to move a robot unless a preflight of the same file and parameters
passed, on a robot at a task pose within :data:`POSE_TOLERANCE_M` and
:data:`POSE_TOLERANCE_RAD` of the one given; connects through the Franka backend
(``pylibfranka``; the address ``sim`` serves the stand-in with the skill's simulated scene behind
it, which exercises the same code path); with ``dry_run`` the loop runs and records, but every
command is zero torque on top of the robot's gravity compensation.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .backends import franka_standin
from .backends.base import bind
from .backends.franka_backend import (
    START_JOINT_TOLERANCE_RAD,
    DynamicsSource,
    FrankaBackend,
    collision_thresholds,
)
from .errors import TskillError
from .language.compiler import load_skill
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

# a joint must stay this far inside its limits [rad]: 0.05, and as far again as a robot's start
# may differ from the preflight's (the posture the controller holds starts from it)
JOINT_MARGIN_RAD = 0.05 + START_JOINT_TOLERANCE_RAD
RATE_LIMITED_SHARE = 0.005  # at most this share of the steps may have their torque rate limited
LOOP_P99_LIMIT_US = 500.0  # the loop's compute time per cycle, 99th percentile [µs]
# at most this share of the cycles may take over 1 ms (1 a second): isolated overruns are the
# host's (a shared machine here saw bursts of over 11 in 100 s), a skill's are periodic (a stall
# every 32nd cycle is 3 %)
OVERRUN_SHARE = 1e-3
POSE_TOLERANCE_M = 0.002  # a robot's task pose this close to a preflighted one is covered [m]
POSE_TOLERANCE_RAD = 0.02  # ... and this close in orientation [rad]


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
    task_pose: tuple[float, ...] | None = None,
) -> PreflightReport:
    """Simulate the skill (its workpiece at ``task_pose``, world frame [m, (w, x, y, z)], if
    given) and check it against the robot's limits; record a pass."""
    key = preflight_key(path, overrides, feedforward)
    with tempfile.TemporaryDirectory() as tmp:
        opts = RunOptions(list(overrides), out_dir=out_dir or Path(tmp) / "run")
        opts.feedforward = feedforward
        opts.task_pose = task_pose
        run = run_skill(path, opts)
    s = run.summary
    params, _ = _split_overrides(overrides)
    skill = load_skill(path, params)  # (the run above compiled it already: no errors here)
    lim, motion, timing = s["limits"], s["motion"], s["timing"]
    upper_torque, _, _, upper_force = collision_thresholds(
        skill.limits.max_contact_force, skill.limits.reflex_force
    )
    steps = max(int(timing["cycles"]), 1)
    rate_check = _check(
        "steps whose torque rate the controller limited (1000 Nm/s)",
        lim["torque_rate_clipped_steps"],
        round(RATE_LIMITED_SHARE * steps),
        "steps",
    )
    rate_check["demanded_max_nm_s"] = lim["max_torque_rate_demanded_nm_s"]
    loop_check = _check(
        "loop compute time per cycle, 99th percentile",
        timing["compute_p99_us"],
        LOOP_P99_LIMIT_US,
        "µs",
    )
    loop_check.update(p999_us=timing["compute_p999_us"], max_us=timing["compute_max_us"])
    overrun_check = _check(
        "loop cycles whose compute took over 1 ms",
        timing["cycles_over_1ms"],
        max(1, round(OVERRUN_SHARE * steps)),
        "cycles",
    )
    checks = [
        {"check": "skill succeeded", "value": s["success"], "ok": bool(s["success"])},
        _check("torque |τ|/τ_max", lim["max_torque_ratio"], 1.0, "-"),
        _check("steps with τ clipped to τ_max", lim["torque_clipped_steps"], 0, "steps"),
        rate_check,
        _check(
            "contact force against the reflex threshold",
            s["contact_force_n"]["max"],
            skill.limits.reflex_force,
            "N",
        ),
        _check(
            "contact moment against the reflex threshold",
            motion["contact_moment_max_nm"],
            min(upper_force[3:]),
            "Nm",
        ),
        loop_check,
        overrun_check,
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
        checks.append(
            _check(
                f"joint {j + 1} external torque against its collision threshold",
                motion["tau_ext_abs_max_nm"][j],
                upper_torque[j],
                "Nm",
            )
        )
    passed = all(c["ok"] for c in checks)
    report = PreflightReport(key, passed, checks, s)
    if passed:
        frame = s["task_frame"]
        simulated = [float(v) for v in (*frame["position"], *frame["quaternion"])]
        _record(key, path, overrides, report, simulated, scene_own=task_pose is None)
    return report


def _record(
    key: str,
    path: str | Path,
    overrides: list[str],
    report: PreflightReport,
    pose: list[float],
    scene_own: bool,
) -> None:
    """Write the pass, adding the task pose it simulated (x, y, z, qw, qx, qy, qz; whether it
    was the scene's own) to those the record already holds."""
    store = _store()
    record = store / f"{key}.json"
    known: list[tuple[list[float], bool]] = []
    with contextlib.suppress(OSError, ValueError):  # none yet, or unreadable: written anew
        known = _valid_poses(json.loads(record.read_text(encoding="utf-8")))
    if not any(_within(pose, p) and own == scene_own for p, own in known):
        known.append((pose, scene_own))
    poses = [{"pose": p, "scene_own": own} for p, own in known]
    body = {
        "skill_file": str(path),
        "overrides": sorted(overrides),
        **report.as_dict(),
        "task_poses": poses,
    }
    try:
        store.mkdir(parents=True, exist_ok=True)
        record.write_text(json.dumps(body, indent=2) + "\n", encoding="utf-8")
    except OSError as exc:
        raise TskillError(f"{store}: cannot record the preflight: {exc.strerror}") from None


def _valid_poses(body: Any) -> list[tuple[list[float], bool]]:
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


def _pose_distance(a: list[float], b: list[float]) -> tuple[float, float]:
    """Position [m] and rotation [rad] between two poses (x, y, z, qw, qx, qy, qz)."""
    dx = float(np.linalg.norm(np.subtract(a[:3], b[:3])))
    dot = abs(float(np.dot(a[3:], b[3:])))
    return dx, 2.0 * math.acos(min(1.0, dot))


def _within(a: list[float], b: list[float]) -> bool:
    dx, dr = _pose_distance(a, b)
    return dx <= POSE_TOLERANCE_M and dr <= POSE_TOLERANCE_RAD


def require_preflight(
    path: str | Path,
    overrides: list[str],
    feedforward: bool = True,
    task_pose: tuple[float, ...] | None = None,
) -> str:
    """The key of a passed preflight of this file and parameters, at ``task_pose`` (within
    tolerance) if given, else at the scene's own; raises if there is none."""
    key = preflight_key(path, overrides, feedforward)
    record = _store() / f"{key}.json"
    sets = "".join(f" --set {o}" for o in sorted(overrides))
    sets += "" if feedforward else " --no-feedforward"
    pose_arg = "" if task_pose is None else " --task-pose " + ",".join(f"{v:g}" for v in task_pose)
    command = f"Run `tskill preflight {path}{sets}{pose_arg}` first."
    if not record.exists():
        raise TskillError(
            f"{path}: no passed preflight for this file with these parameters; the robot is not "
            f"moved. {command}"
        )
    try:
        known = _valid_poses(json.loads(record.read_text(encoding="utf-8")))
    except (OSError, ValueError) as exc:
        known, why = [], str(exc)
    else:
        why = "it lists no task pose that passed"
    if not known:
        raise TskillError(
            f"{record}: an unreadable or outdated preflight record ({why}); the robot is not "
            f"moved. {command}"
        )
    if task_pose is None:
        if not any(own for _, own in known):
            raise TskillError(
                f"{path}: the preflights of this file were at given task poses, not at the "
                f"scene's own; the robot is not moved. {command}"
            )
        return key
    wanted = [float(v) for v in task_pose]
    if not any(_within(wanted, p) for p, _ in known):
        dx, dr = min(_pose_distance(wanted, p) for p, _ in known)
        raise TskillError(
            f"{path}: no passed preflight at this task pose (the nearest preflighted one is "
            f"{dx * 1e3:.1f} mm and {math.degrees(dr):.1f}° away; within "
            f"{POSE_TOLERANCE_M * 1e3:g} mm and {math.degrees(POSE_TOLERANCE_RAD):.1f}° counts); "
            f"the robot is not moved. {command}"
        )
    return key


def run_on_robot(
    path: str | Path,
    options: RunOptions,
    robot_ip: str,
    *,
    task_pose: tuple[float, ...] | None = None,
    dynamics: DynamicsSource = "pinocchio",
    wrench_sign: float = 1.0,
) -> RunResult:
    """Run the skill on a Panda at ``robot_ip`` (``sim`` for the simulated stand-in) after a
    passed preflight of the same file and parameters; ``dynamics``: the controller's model,
    pinocchio's or the robot's own (libfranka's ``Model``); ``wrench_sign``: −1 for a robot whose
    ``O_F_ext_hat_K`` is the wrench applied to it (see the Franka backend)."""
    simulated = robot_ip == "sim"
    if not simulated and any(o.startswith("scene.") for o in options.overrides):
        raise TskillError(
            "--set scene.* changes the simulation only: on a robot the preflight must see the "
            "world the robot works in (use the skill's own simulation settings)"
        )
    if not simulated and (options.disturb_at or options.viewer):
        raise TskillError("--disturb and --viewer belong to the simulation, not to a robot")
    if not simulated and task_pose is None:
        raise TskillError(
            "--task-pose x,y,z,qw,qx,qy,qz is needed on a robot: the workpiece's task frame in "
            "the robot's base frame, as perception or a calibration gives it"
        )
    require_preflight(path, options.overrides, options.feedforward, task_pose)
    if task_pose is not None:  # the scene at the task pose: where the preflight started the arm
        # (and, for the stand-in, its workpiece where it is said to be)
        options = dataclasses.replace(options, task_pose=task_pose)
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
    else:
        assert task_pose is not None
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
        wrench_sign=wrench_sign,
        start_q=scene.start_q,  # where the preflight started the arm (at this task pose)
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
