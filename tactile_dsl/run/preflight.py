"""Running on a real Panda safely: the preflight and its record.

``preflight``: the skill, with the same parameters, simulated on the MuJoCo Panda, with its
workpiece where the robot will find it (``task_pose``) or where its scene puts it, under the
``realistic`` plant (:mod:`tactile_dsl.plant`: the robot's imperfections) at each of
:data:`PREFLIGHT_SEEDS`; it passes when the skill succeeds at every seed and no limit is exceeded
at any, and reports each check at the seed where its margin is least (a failed seed ends the
preflight: the ones after it are not run):

- joint torques as commanded (|τ| ≤ τ_max, none clipped);
- the torque rate: the controller limits every command to 1000 Nm/s, so what is checked is how
  often it had to (at most :data:`RATE_LIMITED_SHARE` of the steps: a law that keeps outrunning
  the robot's rate is not ready for it), with the largest rate the law asked for;
- the external torque on each joint (Jᵀ of the tool's contact wrench) against the upper joint
  collision threshold the Franka backend sets, and the contact force and moment against the
  Cartesian reflex thresholds;
- joint positions (:data:`JOINT_MARGIN_RAD` inside the limits) and velocities, the tool's
  Cartesian speeds;
- and, as a verdict on the machine rather than the skill (:func:`machine_timing`), the loop's
  compute time per cycle on this machine: its 99th percentile within
  :data:`LOOP_P99_LIMIT_US`, half the 1 ms period (libfranka needs the rest), and at most
  :data:`OVERRUN_SHARE` of the cycles over 1 ms (a robot stops on a run of lost commands; an
  occasional one is the host's, a periodic one the skill's); its 99.9th percentile and maximum
  are reported. The preflight passes on the skill's checks; the machine's verdict is recorded
  beside it, per host.

A pass is recorded with every task pose it passed at
(:mod:`~tactile_dsl.run.preflight_record`), which a run on a robot requires.
"""

from __future__ import annotations

import socket
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..backends.franka_backend import START_JOINT_TOLERANCE_RAD, collision_thresholds
from ..language.compiler import load_skill
from ..panda_limits import (
    MAX_ANGULAR_SPEED_RAD_S,
    MAX_TRANSLATIONAL_SPEED_M_S,
    Q_MAX_RAD,
    Q_MIN_RAD,
    VELOCITY_MAX_RAD_S,
)
from .api import run_skill
from .options import RunOptions, split_overrides
from .preflight_record import preflight_key, record_pass
from .summary import LoopTiming, RunSummary

__all__ = ["PREFLIGHT_PLANT", "PREFLIGHT_SEEDS", "PreflightReport", "machine_timing", "preflight"]

PREFLIGHT_PLANT = "realistic"  # the plant a preflight simulates
PREFLIGHT_SEEDS = (1, 2, 3, 4, 5)  # ... at these seeds (perception, wrench bias, masses), all

# a joint must stay this far inside its limits [rad]: 0.05, and as far again as a robot's start
# may differ from the preflight's (the posture the controller holds starts from it)
JOINT_MARGIN_RAD = 0.05 + START_JOINT_TOLERANCE_RAD
RATE_LIMITED_SHARE = 0.005  # at most this share of the steps may have their torque rate limited
LOOP_P99_LIMIT_US = 500.0  # the loop's compute time per cycle, 99th percentile [µs]
# at most this share of the cycles may take over 1 ms (1 a second): isolated overruns are the
# host's, a skill's are periodic (a stall every 32nd cycle is 3 %)
OVERRUN_SHARE = 1e-3


@dataclass
class PreflightReport:
    """The preflight's verdict. ``passed``: the skill's checks (``checks``: name, value, limit,
    margin, ok), what the robot would see. ``machine``: this machine's loop timing, a separate
    verdict on the host, not the skill (its host name, ``ok``, its checks): a slow or busy
    machine fails it and the skill still passes; a robot run from a host whose timing failed
    is refused (:func:`~tactile_dsl.run.preflight_record.require_preflight`)."""

    key: str
    passed: bool
    checks: list[dict[str, Any]] = field(default_factory=list)
    machine: dict[str, Any] = field(default_factory=dict)
    summary: RunSummary | None = None  # the first seed's run
    runs: list[dict[str, Any]] = field(default_factory=list)  # per seed: seed, passed, failed

    @property
    def machine_ok(self) -> bool:
        return bool(self.machine.get("ok", False))

    def as_dict(self) -> dict[str, Any]:
        return {
            "key": self.key,
            "passed": self.passed,
            "plant": PREFLIGHT_PLANT,
            "seeds": self.runs,
            "checks": self.checks,
            "machine_timing": self.machine,
        }


def machine_timing(timing: LoopTiming, host: str) -> dict[str, Any]:
    """The loop-timing verdict on ``host``: the 99th percentile of the compute time per cycle
    within :data:`LOOP_P99_LIMIT_US`, and at most :data:`OVERRUN_SHARE` of the cycles (at least
    one) over 1 ms."""
    steps = max(int(timing.cycles), 1)
    loop_check = _check(
        "loop compute time per cycle, 99th percentile",
        timing.compute_p99_us,
        LOOP_P99_LIMIT_US,
        "µs",
    )
    loop_check.update(p999_us=timing.compute_p999_us, max_us=timing.compute_max_us)
    overrun_check = _check(
        "loop cycles whose compute took over 1 ms",
        timing.cycles_over_1ms,
        max(1, round(OVERRUN_SHARE * steps)),
        "cycles",
    )
    checks = [loop_check, overrun_check]
    return {"host": host, "ok": all(c["ok"] for c in checks), "checks": checks}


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
    given) under the realistic plant at each seed of :data:`PREFLIGHT_SEEDS` (``out_dir``: one
    run directory per seed, ``seed-K``), check every run against the robot's limits (stopping at
    the first seed that fails); record a pass, at the workpiece's true pose (each seed perceives
    it differently)."""
    from .api import prepare

    key = preflight_key(path, overrides, feedforward)
    params, _ = split_overrides(overrides)
    skill = load_skill(path, params)
    runs: list[tuple[int, RunSummary, list[dict[str, Any]]]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in PREFLIGHT_SEEDS:
            base = out_dir or Path(tmp)
            opts = RunOptions(
                list(overrides), out_dir=base / f"seed-{seed}", plant=PREFLIGHT_PLANT, seed=seed
            )
            opts.feedforward = feedforward
            opts.task_pose = task_pose
            s = run_skill(path, opts).summary
            runs.append((seed, s, _checks(s, skill)))
            if not all(c["ok"] for c in runs[-1][2]):
                break  # failed: the seeds after it are not run (the skill must change first)
    checks = _worst(runs)
    slowest = max(runs, key=lambda r: r[1].timing.compute_p99_us)[1].timing
    passed = all(c["ok"] for _, _, cs in runs for c in cs)
    per_seed = [
        {
            "seed": seed,
            "passed": all(c["ok"] for c in cs),
            "failed": [c["check"] for c in cs if not c["ok"]],
        }
        for seed, _, cs in runs
    ]
    report = PreflightReport(
        key, passed, checks, machine_timing(slowest, socket.gethostname()), runs[0][1], per_seed
    )
    if passed:
        # the workpiece where it is (the scene's, or task_pose), not where a seed perceived it
        _, scene = prepare(path, RunOptions(list(overrides), task_pose=task_pose))
        true_pose = [float(v) for v in (*scene.task_position, *scene.task_quaternion)]
        record_pass(key, path, overrides, report.as_dict(), true_pose, scene_own=task_pose is None)
    return report


def _worst(runs: list[tuple[int, RunSummary, list[dict[str, Any]]]]) -> list[dict[str, Any]]:
    """Each check at the seed where it failed or its margin is least (the seed added)."""
    out: list[dict[str, Any]] = []
    for i in range(len(runs[0][2])):
        at = [
            (bool(cs[i]["ok"]), float(cs[i].get("margin", 0.0)), seed, cs[i])
            for seed, _, cs in runs
        ]
        _, _, seed, check = min(at, key=lambda a: (a[0], a[1]))
        out.append({**check, "seed": seed})
    return out


def _checks(s: RunSummary, skill: Any) -> list[dict[str, Any]]:
    """The robot's limits checked on one simulated run ``s`` of ``skill``."""
    lim, motion, timing = s.limits, s.motion, s.timing
    upper_torque, _, _, upper_force = collision_thresholds(
        skill.limits.max_contact_force, skill.limits.reflex_force
    )
    steps = max(int(timing.cycles), 1)
    rate_check = _check(
        "steps whose torque rate the controller limited (1000 Nm/s)",
        lim.torque_rate_clipped_steps,
        round(RATE_LIMITED_SHARE * steps),
        "steps",
    )
    rate_check["demanded_max_nm_s"] = lim.max_torque_rate_demanded_nm_s
    checks = [
        {"check": "skill succeeded", "value": s.success, "ok": bool(s.success)},
        _check("torque |τ|/τ_max", lim.max_torque_ratio, 1.0, "-"),
        _check("steps with τ clipped to τ_max", lim.torque_clipped_steps, 0, "steps"),
        rate_check,
        _check(
            "contact force against the reflex threshold",
            s.contact_force_n.max,
            skill.limits.reflex_force,
            "N",
        ),
        _check(
            "contact moment against the reflex threshold",
            motion.contact_moment_max_nm,
            min(upper_force[3:]),
            "Nm",
        ),
        _check("tool speed", motion.tip_speed_max_m_s, MAX_TRANSLATIONAL_SPEED_M_S, "m/s"),
        _check(
            "tool angular speed",
            motion.tip_angular_speed_max_rad_s,
            MAX_ANGULAR_SPEED_RAD_S,
            "rad/s",
        ),
    ]
    for j in range(7):
        lo = motion.q_min_rad[j] - (Q_MIN_RAD[j] + JOINT_MARGIN_RAD)
        hi = (Q_MAX_RAD[j] - JOINT_MARGIN_RAD) - motion.q_max_rad[j]
        checks.append(
            {
                "check": f"joint {j + 1} within its limits ({JOINT_MARGIN_RAD:g} rad inside)",
                "value": [motion.q_min_rad[j], motion.q_max_rad[j]],
                "limit": [Q_MIN_RAD[j], Q_MAX_RAD[j]],
                "margin": round(min(lo, hi), 5),
                "unit": "rad",
                "ok": bool(min(lo, hi) >= 0.0),
            }
        )
        checks.append(
            _check(
                f"joint {j + 1} speed",
                motion.dq_abs_max_rad_s[j],
                VELOCITY_MAX_RAD_S[j],
                "rad/s",
            )
        )
        checks.append(
            _check(
                f"joint {j + 1} external torque against its collision threshold",
                motion.tau_ext_abs_max_nm[j],
                upper_torque[j],
                "Nm",
            )
        )
    return checks
