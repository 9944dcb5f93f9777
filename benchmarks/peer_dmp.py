"""Peer comparison: tactile_dsl's DMPs against dfki-ric's movement_primitives.

Both libraries learn a discrete DMP from the same recorded demonstration (a 1.000 s window of a
simulated run, 1 kHz) with the same number of basis functions, the same duration and the same
constants (α_z = 25, β_z = 6.25, phase decaying to 1 % over the duration). The script measures

- the fitting time, median over repeats, both libraries interleaved in one process with the
  garbage collector off while timing, and
- the reproduction error of each fit rolled out from the demonstration's start to its goal:
  position RMSE [m] and orientation RMSE (angle between quaternions) [rad], over the window and
  over its second half, and
- the error the regression alone adds: each library's fitted forcing term, integrated by the
  benchmark's own integrator, against the exact forcing term integrated the same way (the two
  libraries' integrators and imitation defaults differ; see benchmarks/README.md).

This is a benchmark, not a test: nothing in tactile_dsl imports it, and movement_primitives is
only needed here (``pip install -e ".[peers]"``).

    python benchmarks/peer_dmp.py [--json] [--recording RUN] [--basis 25] [--repeats 20]
                                  [--part both|window|taught] [--seed 1]

``--part taught`` (in ``both``, the default) measures what ``tskill teach`` fits instead:
whole taught segments, goal changes, the settle after λ and noisy input, against the peer on
the same segments (see benchmarks/peer_taught.py).
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from tactile_dsl.motion.basis import DmpConstants, forcing_features, forcing_scale, phase
from tactile_dsl.motion.position_dmp import PositionDmp
from tactile_dsl.motion.quaternion_dmp import QuaternionDmp
from tactile_dsl.recording_reader import read_recording

try:
    from movement_primitives.dmp import DMP, CartesianDMP
    from movement_primitives.dmp import _cartesian_dmp as _peer_cartesian
    from movement_primitives.dmp import _dmp as _peer_dmp
except ImportError:
    sys.exit('movement_primitives is missing: pip install -e ".[peers]"')

FloatArray = npt.NDArray[np.float64]
Integration = Literal["euler", "rk4"]

REPO = Path(__file__).resolve().parents[1]
DEFAULT_SKILL = REPO / "skills" / "lever.yaml"
DT = 1e-3  # [s], the recording's control period
WINDOW = 1001  # samples: 1.000 s at 1 kHz
# movement_primitives lets the phase decay to 1 % over the execution time: α = −ln 0.01.
# tactile_dsl's default is 4.6; both DMPs get the peer's exact value so the phases coincide.
PHASE_ALPHA = -math.log(0.01)
ALPHA_Z = 25.0
BETA_Z = ALPHA_Z / 4.0
CONJ = np.array([1.0, -1.0, -1.0, -1.0])  # q * CONJ: the conjugate of q (w, x, y, z)


# --------------------------------------------------------------------------- demonstration


@dataclass(frozen=True)
class Demo:
    source: str
    start: int  # row of the recording where the window starts
    t0: float  # [s] recording time of the window's first sample
    t: FloatArray  # (WINDOW,) [s], from 0
    p: FloatArray  # (WINDOW, 3) [m]
    q: FloatArray  # (WINDOW, 4) unit quaternions (w, x, y, z), sign-continuous
    path_m: float  # position path length over the window
    turn_rad: float  # rotation path length (sum of the sample-to-sample angles)
    net_turn_rad: float  # angle between the first and the last orientation
    span_m: FloatArray  # (3,) goal − start
    speeds: dict[str, float]  # at the window's ends: both DMPs start from rest, it may not


def qmul(a: FloatArray, b: FloatArray) -> FloatArray:
    """Hamilton product of (..., 4) arrays (w, x, y, z); the benchmark's own, so that the
    error metric does not depend on either library under test."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        (
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ),
        axis=-1,
    )


def qangle(a: FloatArray, b: FloatArray) -> FloatArray:
    """Rotation angle [rad] between unit quaternions a and b (either sign), row by row."""
    r = qmul(a, b * CONJ)
    return np.asarray(
        2.0 * np.arctan2(np.linalg.norm(r[..., 1:], axis=-1), np.abs(r[..., 0])),
        dtype=np.float64,
    )


def sign_continuous(q: FloatArray) -> FloatArray:
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    flips = np.cumprod(np.where(np.sum(q[1:] * q[:-1], axis=1) < 0.0, -1.0, 1.0))
    out = q.copy()
    out[1:] *= flips[:, None]
    return out


def record_run(skill: Path, out: Path) -> Path:
    exe = Path(sys.executable).with_name("tskill")
    cmd = [str(exe) if exe.exists() else (shutil.which("tskill") or "tskill")]
    cmd += ["run", str(skill), "--out", str(out)]
    print("recording a demonstration:", " ".join(cmd), file=sys.stderr)
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode not in (0, 3):  # 3: the skill ran but missed its success criterion
        sys.stderr.write(done.stdout + done.stderr)
        raise SystemExit(f"tskill run failed with exit code {done.returncode}")
    if done.returncode == 3:
        print("note: the skill ran but did not succeed; its motion is used anyway", file=sys.stderr)
    return out


def load_demo(run: Path, window_start: int | None) -> Demo:
    rec = read_recording(run)
    t = rec.column("t")
    p = np.stack([rec.column(c) for c in ("x", "y", "z")], axis=1)
    q = sign_continuous(np.stack([rec.column(c) for c in ("qw", "qx", "qy", "qz")], axis=1))
    if len(t) < WINDOW:
        raise SystemExit(f"{rec.path}: {len(t)} samples, the benchmark needs {WINDOW}")
    if np.max(np.abs(np.diff(t) - DT)) > 1e-9:
        raise SystemExit(f"{rec.path}: not sampled every {DT * 1e3:g} ms")
    # path lengths of every window of WINDOW samples, from cumulative sums
    steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
    turns = qangle(q[1:], q[:-1])
    cum_p = np.concatenate(([0.0], np.cumsum(steps)))
    cum_r = np.concatenate(([0.0], np.cumsum(turns)))
    path = cum_p[WINDOW - 1 :] - cum_p[: -(WINDOW - 1)]
    turn = cum_r[WINDOW - 1 :] - cum_r[: -(WINDOW - 1)]
    if window_start is None:
        # the window that moves and turns most: each path length relative to its maximum
        score = path / max(float(path.max()), 1e-12) + turn / max(float(turn.max()), 1e-12)
        i = int(np.argmax(score))
    else:
        i = window_start
        if not 0 <= i <= len(t) - WINDOW:
            raise SystemExit(f"--window-start must be in [0, {len(t) - WINDOW}]")
    sl = slice(i, i + WINDOW)
    pw, qw = p[sl].copy(), sign_continuous(q[sl])
    # the recorded times are k·1 ms up to rounding (< 1e-9 s, checked above); snap them to the
    # exact grid so that both libraries see a duration of exactly 1.000 s (see the README)
    tw = np.arange(WINDOW, dtype=np.float64) * DT
    return Demo(
        source=str(rec.path),
        start=i,
        t0=float(t[i]),
        t=tw,
        p=pw,
        q=qw,
        path_m=float(path[i]),
        turn_rad=float(turn[i]),
        net_turn_rad=float(qangle(qw[-1], qw[0])),
        span_m=pw[-1] - pw[0],
        speeds={
            "start_speed_m_s": float(np.linalg.norm(pw[1] - pw[0]) / DT),
            "end_speed_m_s": float(np.linalg.norm(pw[-1] - pw[-2]) / DT),
            "start_angular_speed_rad_s": float(qangle(qw[1], qw[0]) / DT),
            "end_angular_speed_rad_s": float(qangle(qw[-1], qw[-2]) / DT),
        },
    )


# --------------------------------------------------------------------------- the two libraries


def ours_constants(n_basis: int) -> DmpConstants:
    return DmpConstants(n_basis=n_basis, alpha_z=ALPHA_Z, beta_z=BETA_Z, alpha_s=PHASE_ALPHA)


def fit_ours_position(demo: Demo, k: DmpConstants) -> PositionDmp:
    return PositionDmp.fit(demo.t, demo.p, k)


def fit_ours_quaternion(demo: Demo, k: DmpConstants) -> QuaternionDmp:
    return QuaternionDmp.fit(demo.t, demo.q, k)


def fit_ours_cartesian(demo: Demo, k: DmpConstants) -> tuple[PositionDmp, QuaternionDmp]:
    return PositionDmp.fit(demo.t, demo.p, k), QuaternionDmp.fit(demo.t, demo.q, k)


def fit_peer_position(demo: Demo, n_basis: int) -> Any:
    dmp = DMP(
        n_dims=3,
        execution_time=float(demo.t[-1]),
        dt=DT,
        n_weights_per_dim=n_basis,
        alpha_y=ALPHA_Z,
        beta_y=BETA_Z,
    )
    dmp.imitate(demo.t, demo.p)
    return dmp


def fit_peer_cartesian(demo: Demo, n_basis: int) -> Any:
    dmp = CartesianDMP(
        execution_time=float(demo.t[-1]),
        dt=DT,
        n_weights_per_dim=n_basis,
        alpha_y=ALPHA_Z,
        beta_y=BETA_Z,
    )
    dmp.imitate(demo.t, np.hstack((demo.p, demo.q)))
    return dmp


def rollout_ours(
    pos: PositionDmp, rot: QuaternionDmp, demo: Demo, pos_int: Integration, rot_int: Integration
) -> tuple[FloatArray, FloatArray]:
    # settle=0: exactly the demonstration's duration, no extra time to converge on the goal
    xp = pos.rollout(demo.p[0], demo.p[-1], dt=DT, integration=pos_int, settle=0.0).x
    xq = rot.rollout(demo.q[0], demo.q[-1], dt=DT, integration=rot_int, settle=0.0).x
    return xp, xq


def rollout_peer_position(dmp: Any, demo: Demo) -> tuple[FloatArray, FloatArray]:
    dmp.configure(start_y=demo.p[0].copy(), goal_y=demo.p[-1].copy())
    t, y = dmp.open_loop()
    return np.asarray(t, float), np.asarray(y, float)


def rollout_peer_cartesian(dmp: Any, demo: Demo) -> tuple[FloatArray, FloatArray]:
    dmp.configure(
        start_y=np.hstack((demo.p[0], demo.q[0])), goal_y=np.hstack((demo.p[-1], demo.q[-1]))
    )
    t, y = dmp.open_loop()
    return np.asarray(t, float), np.asarray(y, float)


# --------------------------------------------------------------------------- one integrator
# The two libraries integrate differently (see the README): movement_primitives evaluates the
# forcing term at the end of each step (its RK4 stages at t + dt, t + 1.5 dt, t + 2 dt), ours at
# the start. To compare the fits alone, each library's fitted forcing term is sampled on the
# demonstration's times and integrated here, by one integrator, against the same exact target.


def rotvec(q: FloatArray) -> FloatArray:
    """Rotation vectors (..., 3) of unit quaternions (..., 4), the short way round: 2 log q."""
    q = np.where(q[..., :1] < 0.0, -q, q)
    n = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(n, q[..., :1])
    k = np.divide(angle, n, out=np.full_like(n, 2.0), where=n > 1e-12)
    return np.asarray(q[..., 1:] * k, dtype=np.float64)


def quat_of_rotvec(r: FloatArray) -> FloatArray:
    angle = float(np.linalg.norm(r))
    k = math.sin(0.5 * angle) / angle if angle > 1e-12 else 0.5
    return np.concatenate(([math.cos(0.5 * angle)], r * k))


def target_forcing(demo: Demo) -> tuple[FloatArray, FloatArray]:
    """The forcing terms (T, 3) that reproduce the demonstration exactly, as both libraries
    define them (f = λ² ÿ − α_z (β_z (g − y) − λ ẏ)), velocities kept to the last sample."""
    lam, t = float(demo.t[-1]), demo.t
    v = np.gradient(demo.p, t, axis=0)
    f_pos = lam**2 * np.gradient(v, t, axis=0) - ALPHA_Z * (
        BETA_Z * (demo.p[-1] - demo.p) - lam * v
    )
    q = demo.q
    w = np.empty((len(q), 3))
    w[1:-1] = rotvec(qmul(q[2:], q[:-2] * CONJ)) / (2.0 * DT)
    w[0] = rotvec(qmul(q[1], q[0] * CONJ)) / DT
    w[-1] = rotvec(qmul(q[-1], q[-2] * CONJ)) / DT
    err = rotvec(qmul(q[-1][None, :], q * CONJ))
    w_dot = np.asarray(np.gradient(w, t, axis=0), dtype=np.float64)
    f_rot = lam**2 * w_dot - ALPHA_Z * (BETA_Z * err - lam * w)
    return np.asarray(f_pos, dtype=np.float64), np.asarray(f_rot, dtype=np.float64)


def integrate_position(demo: Demo, f: FloatArray) -> FloatArray:
    """From rest at the start to the goal; sample i of f drives the step from t_i to t_i+1
    (semi-implicit Euler)."""
    lam, g = float(demo.t[-1]), demo.p[-1]
    x, v = demo.p[0].copy(), np.zeros(3)
    out = np.empty_like(demo.p)
    out[0] = x
    for i in range(len(demo.t) - 1):
        v = v + DT * (ALPHA_Z * (BETA_Z * (g - x) - lam * v) + f[i]) / lam**2
        x = x + DT * v
        out[i + 1] = x
    return out


def integrate_quaternion(demo: Demo, f: FloatArray) -> FloatArray:
    """The same for orientation: ω̇ = (α_z (β_z 2 log(g ∗ q̄) − λ ω) + f) / λ²,
    q ← exp(ω dt) ∗ q."""
    lam, g = float(demo.t[-1]), demo.q[-1]
    q, w = demo.q[0].copy(), np.zeros(3)
    out = np.empty_like(demo.q)
    out[0] = q
    for i in range(len(demo.t) - 1):
        err = rotvec(qmul(g, q * CONJ))
        w = w + DT * (ALPHA_Z * (BETA_Z * err - lam * w) + f[i]) / lam**2
        q = qmul(quat_of_rotvec(DT * w), q)
        q = q / np.linalg.norm(q)
        out[i + 1] = q
    return out


def ours_forcing(pos: PositionDmp, rot: QuaternionDmp, demo: Demo) -> tuple[FloatArray, ...]:
    k = pos.constants
    feats = forcing_features(phase(demo.t, pos.duration, k.alpha_s), k)
    span_p = demo.p[-1] - demo.p[0]
    span_r = rotvec(qmul(demo.q[-1], demo.q[0] * CONJ))
    f_pos = feats @ pos.weights.T * forcing_scale(span_p, pos.fixed_scale)
    f_rot = feats @ rot.weights.T * forcing_scale(span_r, rot.fixed_scale)
    return f_pos, f_rot


def peer_forcing(dmp: Any, demo: Demo) -> tuple[FloatArray, FloatArray]:
    out = []
    for term in (dmp.forcing_term_pos, dmp.forcing_term_rot):
        out.append(np.asarray(term.forcing_term(term.phase(demo.t)).T, dtype=np.float64))
    return out[0], out[1]


def fit_errors(
    demo: Demo, ours: tuple[PositionDmp, QuaternionDmp], peers: dict[str, Any]
) -> dict[str, float]:
    """RMSE between the rollout of each fitted forcing term and that of the exact one, both
    integrated by the same integrator from rest: the error the regression alone adds."""
    f_pos, f_rot = target_forcing(demo)
    ref_p, ref_q = integrate_position(demo, f_pos), integrate_quaternion(demo, f_rot)
    out = {
        "start_from_rest_floor_position_rmse_m": position_rmse(ref_p, demo.p),
        "start_from_rest_floor_orientation_rmse_rad": orientation_rmse(ref_q, demo.q),
    }
    fits = {"ours": ours_forcing(*ours, demo)}
    fits.update({name: peer_forcing(dmp, demo) for name, dmp in peers.items()})
    for name, (fp, fr) in fits.items():
        out[f"{name}_position_m"] = position_rmse(integrate_position(demo, fp), ref_p)
        out[f"{name}_orientation_rad"] = orientation_rmse(integrate_quaternion(demo, fr), ref_q)
    return out


# --------------------------------------------------------------------------- measurement


def median_ms(samples_ns: list[int]) -> float:
    return statistics.median(samples_ns) / 1e6


def time_interleaved(
    cases: dict[str, Callable[[], object]], repeats: int, warmup: int = 2
) -> dict[str, float]:
    """Median wall time [ms] of each case; every repeat runs every case once, in an order that
    rotates from repeat to repeat so that no case always follows the same one."""
    names = list(cases)
    for _ in range(warmup):
        for name in names:
            cases[name]()
    samples: dict[str, list[int]] = {name: [] for name in names}
    gc.collect()
    gc.disable()
    try:
        for r in range(repeats):
            shift = r % len(names)
            for name in names[shift:] + names[:shift]:
                fn = cases[name]
                start = time.perf_counter_ns()
                fn()
                samples[name].append(time.perf_counter_ns() - start)
    finally:
        gc.enable()
    return {name: median_ms(s) for name, s in samples.items()}


def resample(
    t_from: FloatArray, y: FloatArray, t_to: FloatArray, quaternion: bool = False
) -> FloatArray:
    """Linear interpolation onto t_to (normalised afterwards for quaternions: at 1 ms spacing
    this differs from slerp by far less than the errors measured)."""
    if quaternion:
        y = sign_continuous(y)
    out = np.stack([np.interp(t_to, t_from, y[:, k]) for k in range(y.shape[1])], axis=1)
    if quaternion:
        out /= np.linalg.norm(out, axis=1, keepdims=True)
    return out


def position_rmse(x: FloatArray, ref: FloatArray, first: int = 0) -> float:
    """RMS of the 3-D distance [m] over rows first.. of the window."""
    return float(np.sqrt(np.mean(np.sum((x[first:] - ref[first:]) ** 2, axis=1))))


def orientation_rmse(q: FloatArray, ref: FloatArray, first: int = 0) -> float:
    """RMS of the angle [rad] between the orientations over rows first.. of the window."""
    return float(np.sqrt(np.mean(qangle(q[first:], ref[first:]) ** 2)))


def versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for dist in ("tskill", "movement_primitives", "pytransform3d", "numpy", "scipy"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            out[dist] = "missing"
    return out


def run(args: argparse.Namespace) -> dict[str, Any]:
    if args.recording is not None:
        demo = load_demo(Path(args.recording), args.window_start)
    else:
        with tempfile.TemporaryDirectory(prefix="peer_dmp_") as tmp:
            demo = load_demo(record_run(Path(args.skill), Path(tmp) / "run"), args.window_start)
    k = ours_constants(args.basis)
    n = args.basis
    if args.integration == "matched":
        # movement_primitives integrates positions with RK4 and quaternions with Euler
        pos_int: Integration = "rk4"
        rot_int: Integration = "euler"
    else:
        pos_int = rot_int = args.integration

    window_line = (
        f"window: rows {demo.start}..{demo.start + WINDOW - 1} of {demo.source} "
        f"(t = {demo.t0:.3f}–{demo.t0 + demo.t[-1]:.3f} s), path {demo.path_m * 1e3:.2f} mm, "
        f"goal − start {np.round(demo.span_m * 1e3, 3).tolist()} mm, turned "
        f"{demo.turn_rad:.4f} rad along the way, {demo.net_turn_rad:.4f} rad start to goal; "
        f"speed at its start {demo.speeds['start_speed_m_s'] * 1e3:.1f} mm/s, "
        f"{demo.speeds['start_angular_speed_rad_s']:.3f} rad/s"
    )
    print(window_line, file=sys.stderr if args.json else sys.stdout)

    fit_ms = time_interleaved(
        {
            "ours_position": lambda: fit_ours_position(demo, k),
            "peer_dmp": lambda: fit_peer_position(demo, n),
            "ours_quaternion": lambda: fit_ours_quaternion(demo, k),
            "ours_cartesian": lambda: fit_ours_cartesian(demo, k),
            "peer_cartesian": lambda: fit_peer_cartesian(demo, n),
        },
        args.repeats,
    )

    ours_pos, ours_rot = fit_ours_cartesian(demo, k)
    peer_pos = fit_peer_position(demo, n)
    peer_cart = fit_peer_cartesian(demo, n)

    notes: list[str] = []
    xp, xq = rollout_ours(ours_pos, ours_rot, demo, pos_int, rot_int)
    tp, yp = rollout_peer_position(peer_pos, demo)
    tc, yc = rollout_peer_cartesian(peer_cart, demo)
    ours_t = np.arange(len(xp), dtype=np.float64) * DT
    if len(xp) != WINDOW or len(xq) != WINDOW:
        notes.append(f"ours rolled out {len(xp)} samples: resampled onto the demonstration")
        xp = resample(ours_t, xp, demo.t)
        xq = resample(np.arange(len(xq), dtype=np.float64) * DT, xq, demo.t, quaternion=True)
    if len(yp) != WINDOW:
        notes.append(f"peer DMP rolled out {len(yp)} samples: resampled onto the demonstration")
        yp = resample(tp, yp, demo.t)
    if len(yc) != WINDOW:
        notes.append(f"peer CartesianDMP rolled out {len(yc)} samples: resampled")
        yc = np.hstack((resample(tc, yc[:, :3], demo.t), resample(tc, yc[:, 3:], demo.t, True)))

    roll_ms = time_interleaved(
        {
            "ours_position": lambda: ours_pos.rollout(
                demo.p[0], demo.p[-1], dt=DT, integration=pos_int, settle=0.0
            ),
            "peer_dmp": lambda: rollout_peer_position(peer_pos, demo),
            "ours_cartesian": lambda: rollout_ours(ours_pos, ours_rot, demo, pos_int, rot_int),
            "peer_cartesian": lambda: rollout_peer_cartesian(peer_cart, demo),
        },
        max(3, args.repeats // 4),
        warmup=1,
    )

    # the peer's imitate() sets the demonstration's last velocity (and acceleration) to zero
    # unless asked not to; ours keeps it. For the fit-only comparison, fit it both ways.
    peer_final_v = CartesianDMP(
        execution_time=float(demo.t[-1]),
        dt=DT,
        n_weights_per_dim=n,
        alpha_y=ALPHA_Z,
        beta_y=BETA_Z,
    )
    peer_final_v.imitate(demo.t, np.hstack((demo.p, demo.q)), allow_final_velocity=True)
    fit_only = fit_errors(
        demo, (ours_pos, ours_rot), {"peer": peer_cart, "peer_final_velocity": peer_final_v}
    )

    half = WINDOW // 2
    result: dict[str, Any] = {
        "ours_position_fit_ms": fit_ms["ours_position"],
        "peer_dmp_fit_ms": fit_ms["peer_dmp"],
        "ours_quaternion_fit_ms": fit_ms["ours_quaternion"],
        "ours_cartesian_fit_ms": fit_ms["ours_cartesian"],
        "peer_cartesian_fit_ms": fit_ms["peer_cartesian"],
        "fit_speedup_position": fit_ms["peer_dmp"] / fit_ms["ours_position"],
        "fit_speedup_cartesian": fit_ms["peer_cartesian"] / fit_ms["ours_cartesian"],
        "ours_position_rmse_m": position_rmse(xp, demo.p),
        "peer_position_rmse_m": position_rmse(yp, demo.p),
        "peer_cartesian_position_rmse_m": position_rmse(yc[:, :3], demo.p),
        "ours_orientation_rmse_rad": orientation_rmse(xq, demo.q),
        "peer_orientation_rmse_rad": orientation_rmse(yc[:, 3:], demo.q),
        "ours_position_goal_error_m": float(np.linalg.norm(xp[-1] - demo.p[-1])),
        "peer_position_goal_error_m": float(np.linalg.norm(yp[-1] - demo.p[-1])),
        "ours_orientation_goal_error_rad": float(qangle(xq[-1], demo.q[-1])),
        "peer_orientation_goal_error_rad": float(qangle(yc[-1, 3:], demo.q[-1])),
        # the second half (t ≥ 0.5 s): the transient both DMPs share from starting at rest,
        # which the demonstration may not, has decayed there to a few % of its peak
        "ours_position_rmse_second_half_m": position_rmse(xp, demo.p, half),
        "peer_position_rmse_second_half_m": position_rmse(yp, demo.p, half),
        "ours_orientation_rmse_second_half_rad": orientation_rmse(xq, demo.q, half),
        "peer_orientation_rmse_second_half_rad": orientation_rmse(yc[:, 3:], demo.q, half),
        "ours_position_rollout_ms": roll_ms["ours_position"],
        "peer_dmp_rollout_ms": roll_ms["peer_dmp"],
        "ours_cartesian_rollout_ms": roll_ms["ours_cartesian"],
        "peer_cartesian_rollout_ms": roll_ms["peer_cartesian"],
        "samples": WINDOW,
        "duration_s": float(demo.t[-1]),
        "basis_functions": n,
        "repeats": args.repeats,
        "phase_alpha": PHASE_ALPHA,
        "alpha_z": ALPHA_Z,
        "beta_z": BETA_Z,
        "ours_integration": {"position": pos_int, "orientation": rot_int},
        "peer_integration": {
            "position": _peer_dmp.DEFAULT_DMP_STEP_FUNCTION,
            "orientation": _peer_cartesian.DEFAULT_CARTESIAN_DMP_STEP_FUNCTION,
        },
        "window": {
            "recording": demo.source,
            "start_row": demo.start,
            "t0_s": demo.t0,
            "path_length_m": demo.path_m,
            "goal_minus_start_m": demo.span_m.tolist(),
            "rotation_path_rad": demo.turn_rad,
            "net_rotation_rad": demo.net_turn_rad,
            **demo.speeds,
        },
        "fit_error_common_integrator": fit_only,
        "versions": versions(),
        "notes": notes,
    }
    return result


def print_table(res: dict[str, Any]) -> None:
    def ratio(peer: float, ours: float) -> str:
        return f"{peer / ours:.2f}" if ours > 0 else "-"

    rows = [
        ("position fit [ms]", res["ours_position_fit_ms"], res["peer_dmp_fit_ms"], "{:.3f}"),
        (
            "position + orientation fit [ms]",
            res["ours_cartesian_fit_ms"],
            res["peer_cartesian_fit_ms"],
            "{:.3f}",
        ),
        ("  of which orientation, ours [ms]", res["ours_quaternion_fit_ms"], None, "{:.3f}"),
        (
            "position RMSE [m]",
            res["ours_position_rmse_m"],
            res["peer_position_rmse_m"],
            "{:.3e}",
        ),
        (
            "orientation RMSE [rad]",
            res["ours_orientation_rmse_rad"],
            res["peer_orientation_rmse_rad"],
            "{:.3e}",
        ),
        (
            "position RMSE, t ≥ 0.5 s [m]",
            res["ours_position_rmse_second_half_m"],
            res["peer_position_rmse_second_half_m"],
            "{:.3e}",
        ),
        (
            "orientation RMSE, t ≥ 0.5 s [rad]",
            res["ours_orientation_rmse_second_half_rad"],
            res["peer_orientation_rmse_second_half_rad"],
            "{:.3e}",
        ),
        (
            "fit alone, one integrator: position [m]",
            res["fit_error_common_integrator"]["ours_position_m"],
            res["fit_error_common_integrator"]["peer_position_m"],
            "{:.3e}",
        ),
        (
            "  same, peer allow_final_velocity [m]",
            res["fit_error_common_integrator"]["ours_position_m"],
            res["fit_error_common_integrator"]["peer_final_velocity_position_m"],
            "{:.3e}",
        ),
        (
            "fit alone, one integrator: orientation [rad]",
            res["fit_error_common_integrator"]["ours_orientation_rad"],
            res["fit_error_common_integrator"]["peer_orientation_rad"],
            "{:.3e}",
        ),
        (
            "  same, peer allow_final_velocity [rad]",
            res["fit_error_common_integrator"]["ours_orientation_rad"],
            res["fit_error_common_integrator"]["peer_final_velocity_orientation_rad"],
            "{:.3e}",
        ),
        (
            "position error at the goal [m]",
            res["ours_position_goal_error_m"],
            res["peer_position_goal_error_m"],
            "{:.3e}",
        ),
        (
            "orientation error at the goal [rad]",
            res["ours_orientation_goal_error_rad"],
            res["peer_orientation_goal_error_rad"],
            "{:.3e}",
        ),
        (
            "position rollout [ms]",
            res["ours_position_rollout_ms"],
            res["peer_dmp_rollout_ms"],
            "{:.3f}",
        ),
        (
            "position + orientation rollout [ms]",
            res["ours_cartesian_rollout_ms"],
            res["peer_cartesian_rollout_ms"],
            "{:.3f}",
        ),
    ]
    title = (
        f"DMP fit on {res['samples']} samples ({res['duration_s']:.3f} s), "
        f"N = {res['basis_functions']}, median of {res['repeats']}"
    )
    headers = ("", "tactile_dsl", f"movement_primitives {res['versions']['movement_primitives']}")
    cells = [
        (
            name,
            fmt.format(ours),
            "-" if peer is None else fmt.format(peer),
            "-" if peer is None else ratio(peer, ours),
        )
        for name, ours, peer, fmt in rows
    ]
    try:
        from rich.console import Console
        from rich.markup import escape
        from rich.table import Table
    except ImportError:
        print(title)
        print(f"{headers[0]:<38}{headers[1]:>14}{headers[2]:>28}{'peer/ours':>11}")
        for c in cells:
            print(f"{c[0]:<38}{c[1]:>14}{c[2]:>28}{c[3]:>11}")
    else:
        table = Table(title=title)
        table.add_column(headers[0])
        table.add_column(headers[1], justify="right")
        table.add_column(headers[2], justify="right")
        table.add_column("peer / ours", justify="right")
        for c in cells:
            table.add_row(*(escape(x) for x in c))  # "[ms]" is not markup
        console = Console()
        if not console.is_terminal:
            console = Console(width=110)
        console.print(table)
    for note in res["notes"]:
        print("note:", note)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else None)
    ap.add_argument("--recording", help="a run directory or .tsrec (default: record one)")
    ap.add_argument("--skill", default=str(DEFAULT_SKILL), help="skill to record when needed")
    ap.add_argument("--basis", type=int, default=25, help="basis functions per dimension")
    ap.add_argument("--repeats", type=int, default=20, help="timed repeats per fit")
    ap.add_argument("--window-start", type=int, help="first row of the window (default: chosen)")
    ap.add_argument(
        "--integration",
        choices=("matched", "euler", "rk4"),
        default="matched",
        help="our rollout's integrator; matched = the peer's (RK4 position, Euler orientation)",
    )
    ap.add_argument(
        "--part",
        choices=("both", "window", "taught"),
        default="both",
        help="window: one recorded window, fitted by both; taught: what `tskill teach` fits "
        "from each shipped demonstration, against the peer on the same segments "
        "(benchmarks/peer_taught.py)",
    )
    ap.add_argument("--seed", type=int, default=1, help="the taught part's noise seed")
    ap.add_argument("--json", action="store_true", help="print the results as JSON")
    args = ap.parse_args(argv)
    if args.basis < 2 or args.repeats < 1:
        ap.error("--basis must be at least 2 and --repeats at least 1")
    res: dict[str, Any] = run(args) if args.part != "taught" else {}
    if args.part != "window":
        from peer_taught import print_taught, run_taught

        res["taught"] = run_taught(seed=args.seed)
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        if args.part != "taught":
            print_table(res)
        if "taught" in res:
            print_taught(res["taught"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
