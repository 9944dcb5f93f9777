"""What ``tskill teach`` fits, next to dfki-ric's movement_primitives on the same segments
(``peer_dmp.py --part taught``).

For each shipped scene the operator demonstration is recorded (``demos/SCENE.operator.yaml``)
and taught without a template. For each taught primitive the comparison target is its
**segment**: the pieces teach fitted it from (smoothed, brought to rest), aligned by phase and
averaged on a 1 ms grid over the primitive's λ (one piece: the piece itself). Ours is the
primitive teach wrote (fitted jointly on the pieces, its N and λ); the peer is a
``CartesianDMP`` with the same N, λ, α_z and β_z, ``imitate``-d on the segment with its
defaults (no regularisation). Each is rolled out by its own library's integrator from the
segment's start to its end, on for half a λ after λ. Measured per primitive:

- the **reproduction**: position RMSE [mm] and orientation RMSE [°] over [0, λ];
- the **settle after λ**: the largest distance [mm] and angle [°] from the goal over
  [λ, 1.5 λ] (a DMP must come to rest at g: the robot holds what the primitive commands there);
- the **goal changes**: the goal moved ±5 mm along each task axis and turned ±10° about each
  (twelve rollouts): the worst settle after λ, and the worst growth of the peak acceleration
  over the unmoved rollout's, as a share of 1.5 α_z β_z |Δg| / λ², what the transformation
  system alone adds for the move (≤ 1: the shape is not blown up);
- the **noisy input**: 0.2 mm of seeded Gaussian noise on the positions of the primitive's
  first piece; ours fits it as teach does (the cubic Savitzky–Golay filter over 0.1 s, then
  teach's fit), the peer imitates the noisy piece itself and, separately, the same smoothed
  one; each rollout's RMSE against the clean piece, its settle after λ and its peak
  acceleration [m/s²] (the clean piece's is given).

Accelerations are the benchmark's own second differences of each rollout, so both libraries are
measured alike.
"""

from __future__ import annotations

import math
import sys
import tempfile
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from peer_dmp import CONJ, qangle, qmul, sign_continuous

from tactile_dsl.motion.basis import DmpConstants
from tactile_dsl.teach.filters import savitzky_golay
from tactile_dsl.teach.fit import Piece, PrimitiveFit, fit_primitive
from tactile_dsl.teach.quality import rollout, rotate_goal
from tactile_dsl.teach.record import record
from tactile_dsl.teach.smoothing import DEFAULT_WINDOW_S
from tactile_dsl.teach.teach import teach

FloatArray = npt.NDArray[np.float64]

REPO = Path(__file__).resolve().parents[1]
SCENES = ("unscrew", "lever", "cut")
DT = 1e-3  # [s]
SETTLE = 0.5  # rollouts run on for this share of λ after it
GOAL_SHIFT_M = 0.005
GOAL_TURN_RAD = math.radians(10.0)
SMOOTH_FACTOR = 1.5
NOISE_M = 2e-4  # the acceptance's position noise [m]


# --------------------------------------------------------------------------- the segments


def segment_of(pieces: list[Piece], duration: float) -> tuple[FloatArray, FloatArray]:
    """The pieces aligned by phase and averaged on the 1 ms grid of λ = ``duration``: positions
    (T, 3), unit quaternions (T, 4), T = round(λ / 1 ms) + 1."""
    rows = round(duration / DT) + 1
    grid = np.linspace(0.0, 1.0, rows)
    ps, qs = [], []
    ref = pieces[0].quaternion[0]
    for p in pieces:
        s = np.linspace(0.0, 1.0, len(p.position))
        ps.append(np.column_stack([np.interp(grid, s, p.position[:, k]) for k in range(3)]))
        q = sign_continuous(p.quaternion)
        if float(np.dot(q[0], ref)) < 0.0:
            q = -q
        qs.append(np.column_stack([np.interp(grid, s, q[:, k]) for k in range(4)]))
    q_mean = np.mean(qs, axis=0)
    return np.mean(ps, axis=0), q_mean / np.linalg.norm(q_mean, axis=1, keepdims=True)


def peak_acceleration(x: FloatArray) -> float:
    """The largest |ẍ| [m/s²] of samples 1 ms apart (second differences)."""
    a = (x[2:] - 2.0 * x[1:-1] + x[:-2]) / DT**2
    return float(np.max(np.linalg.norm(a, axis=1)))


def peak_angular_acceleration(q: FloatArray) -> float:
    """The largest |ω̇| [rad/s²] of unit quaternions 1 ms apart."""
    r = qmul(q[1:], q[:-1] * CONJ)
    r = np.where(r[:, :1] < 0.0, -r, r)
    n = np.linalg.norm(r[:, 1:], axis=1, keepdims=True)
    angle = 2.0 * np.arctan2(n, r[:, :1])
    w = np.divide(r[:, 1:] * angle, n, out=np.zeros_like(r[:, 1:]), where=n > 1e-15) / DT
    return float(np.max(np.linalg.norm(np.diff(w, axis=0) / DT, axis=1)))


# --------------------------------------------------------------------------- the two libraries


class Motion:
    """A fitted DMP of either library: ``rollout(x0, q0, gx, gq)`` -> positions (T, 3) and
    unit quaternions (T, 4), 1 ms apart over λ (1 + SETTLE)."""

    def __init__(self, duration: float) -> None:
        self.duration = duration

    def rollout(
        self, x0: FloatArray, q0: FloatArray, gx: FloatArray, gq: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        raise NotImplementedError


class Ours(Motion):
    def __init__(self, fit: PrimitiveFit) -> None:
        super().__init__(fit.duration)
        self.fit = fit

    def rollout(
        self, x0: FloatArray, q0: FloatArray, gx: FloatArray, gq: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        r = rollout(self.fit, x0, q0, gx, gq)  # the controller's own integrator
        return r.position, r.quaternion


class Peer(Motion):
    def __init__(self, p: FloatArray, q: FloatArray, duration: float, n_basis: int) -> None:
        from movement_primitives.dmp import CartesianDMP

        super().__init__(duration)
        k = DmpConstants(n_basis=n_basis)
        self.dmp = CartesianDMP(
            execution_time=duration,
            dt=DT,
            n_weights_per_dim=n_basis,
            alpha_y=k.alpha_z,
            beta_y=k.beta_z,
        )
        t = np.arange(len(p), dtype=np.float64) * DT
        self.dmp.imitate(t, np.hstack((p, q)))

    def rollout(
        self, x0: FloatArray, q0: FloatArray, gx: FloatArray, gq: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        self.dmp.configure(start_y=np.hstack((x0, q0)), goal_y=np.hstack((gx, gq)))
        _, y = self.dmp.open_loop(run_t=self.duration * (1.0 + SETTLE))
        y = np.asarray(y, float)
        return y[:, :3], sign_continuous(y[:, 3:])


# --------------------------------------------------------------------------- measurement


def reproduction(
    m: Motion, p: FloatArray, q: FloatArray
) -> tuple[FloatArray, FloatArray, dict[str, float]]:
    """The rollout from the segment's start to its end and its errors over [0, λ] and after."""
    x, r = m.rollout(p[0], q[0], p[-1], q[-1])
    n = len(p)
    at = min(n - 1, len(x) - 1)
    return (
        x,
        r,
        {
            "rmse_mm": 1e3 * float(np.sqrt(np.mean(np.sum((x[:n] - p) ** 2, axis=1)))),
            "rmse_deg": math.degrees(float(np.sqrt(np.mean(qangle(r[:n], q) ** 2)))),
            "settle_mm": 1e3 * float(np.max(np.linalg.norm(x[at:] - p[-1], axis=1))),
            "settle_deg": math.degrees(float(np.max(qangle(r[at:], q[-1][None, :])))),
        },
    )


def goal_changes(m: Motion, p: FloatArray, q: FloatArray) -> dict[str, float]:
    """The worst of twelve moved goals: settle after λ, and the growth of the peak (angular)
    acceleration as a share of what the transformation system alone adds."""
    k = DmpConstants()
    spring = k.alpha_z * k.beta_z / m.duration**2
    x0, q0, gx, gq = p[0], q[0], p[-1], q[-1]
    bx, bq = m.rollout(x0, q0, gx, gq)
    base_a, base_w = peak_acceleration(bx), peak_angular_acceleration(bq)
    at = round(m.duration / DT)
    worst = {"settle_mm": 0.0, "settle_deg": 0.0, "excess": -math.inf}
    for j in range(3):
        axis = np.zeros(3)
        axis[j] = 1.0
        for sign in (1.0, -1.0):
            g = gx + sign * GOAL_SHIFT_M * axis
            x, r = m.rollout(x0, q0, g, gq)
            worst["settle_mm"] = max(
                worst["settle_mm"], 1e3 * float(np.max(np.linalg.norm(x[at:] - g, axis=1)))
            )
            worst["excess"] = max(
                worst["excess"],
                (peak_acceleration(x) - base_a) / (SMOOTH_FACTOR * spring * GOAL_SHIFT_M),
            )
            turned = rotate_goal(gq, axis, sign * GOAL_TURN_RAD)
            x, r = m.rollout(x0, q0, gx, turned)
            worst["settle_deg"] = max(
                worst["settle_deg"], math.degrees(float(np.max(qangle(r[at:], turned[None, :]))))
            )
            worst["excess"] = max(
                worst["excess"],
                (peak_angular_acceleration(r) - base_w) / (SMOOTH_FACTOR * spring * GOAL_TURN_RAD),
            )
    return worst


def noisy(fit: PrimitiveFit, rng: np.random.Generator) -> dict[str, Any]:
    """Ours (smoothed as teach smooths, fitted as teach fits) and the peer (raw, and smoothed
    alike) on the primitive's first piece with NOISE_M of position noise, against the clean
    piece (λ its own duration)."""
    clean = fit.pieces[0]
    p, q = clean.position, sign_continuous(clean.quaternion)
    noisy_p = p + rng.normal(0.0, NOISE_M, p.shape)
    window = max(5, round(DEFAULT_WINDOW_S / DT)) | 1
    smoothed_p, _, _ = savitzky_golay(noisy_p, window, DT)
    ours_fit = fit_primitive([replace(clean, position=smoothed_p)], fit.id, fit.kind)
    out: dict[str, Any] = {"piece_peak_acceleration_m_s2": peak_acceleration(p)}
    for name, m in (
        ("ours", Ours(ours_fit)),
        ("peer_raw", Peer(noisy_p, q, clean.duration, fit.n_basis)),
        ("peer_smoothed", Peer(smoothed_p, q, clean.duration, fit.n_basis)),
    ):
        # from the clean piece's start to its end: what is measured is the shape learned
        x, _, err = reproduction(m, p, q)
        out[name] = {
            "rmse_mm": err["rmse_mm"],
            "settle_mm": err["settle_mm"],
            "peak_acceleration_m_s2": peak_acceleration(x),
        }
    return out


def measure(fit: PrimitiveFit, rng: np.random.Generator) -> dict[str, Any]:
    p, q = segment_of(fit.pieces, fit.duration)
    ours: Motion = Ours(fit)
    peer: Motion = Peer(p, q, fit.duration, fit.n_basis)
    row: dict[str, Any] = {
        "id": fit.id,
        "kind": fit.kind,
        "pieces": len(fit.pieces),
        "lambda_s": fit.duration,
        "n_basis": fit.n_basis,
        "segment_peak_acceleration_m_s2": peak_acceleration(p),
        "ours_max_weight": fit.max_weight,
    }
    for name, m in (("ours", ours), ("peer", peer)):
        x, _, err = reproduction(m, p, q)
        row[name] = {
            **err,
            "peak_acceleration_m_s2": peak_acceleration(x),
            "goal_changes": goal_changes(m, p, q),
        }
    row["noisy"] = noisy(fit, rng)
    return row


def run_taught(scenes: tuple[str, ...] = SCENES, seed: int = 1) -> dict[str, Any]:
    """Record, teach and measure each scene's primitives."""
    rng = np.random.default_rng(seed)
    out: dict[str, Any] = {"scenes": {}, "noise_m": NOISE_M, "seed": seed}
    with tempfile.TemporaryDirectory(prefix="peer_taught_") as tmp:
        for scene in scenes:
            print(f"recording and teaching {scene} ...", file=sys.stderr)
            demo = Path(tmp) / scene
            record(REPO / "demos" / f"{scene}.operator.yaml", demo)
            result = teach(demo, name=f"{scene}_taught")
            fits = [f for plan in result.plans for f in plan.fits]
            out["scenes"][scene] = [measure(f, rng) for f in fits]
    return out


def print_taught(res: dict[str, Any]) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(
        title="What teach fits, against movement_primitives on the same segments (ours / peer)"
    )
    for head in (
        "primitive",
        "λ [s], N",
        "RMSE [mm]",
        "RMSE [°]",
        "settle after λ [mm]",
        "moved goals: settle [mm] / [°]",
        "moved goals: accel. excess",
        f"noise {res['noise_m'] * 1e3:g} mm: RMSE [mm] ours / peer raw / peer smoothed",
        "noise: settle [mm]",
        "noise: peak accel. [m/s²] (clean piece)",
    ):
        table.add_column(head, justify="right")

    def pair(a: float, b: float, fmt: str = "{:.3f}") -> str:
        return f"{fmt.format(a)} / {fmt.format(b)}"

    for scene, rows in res["scenes"].items():
        for r in rows:
            o, p, n = r["ours"], r["peer"], r["noisy"]
            og, pg = o["goal_changes"], p["goal_changes"]
            table.add_row(
                f"{scene} {r['id']} ({r['pieces']})",
                f"{r['lambda_s']:.2f}, {r['n_basis']}",
                pair(o["rmse_mm"], p["rmse_mm"]),
                pair(o["rmse_deg"], p["rmse_deg"]),
                pair(o["settle_mm"], p["settle_mm"]),
                f"{og['settle_mm']:.2f}/{og['settle_deg']:.2f} · "
                f"{pg['settle_mm']:.2f}/{pg['settle_deg']:.2f}",
                pair(og["excess"], pg["excess"], "{:.2f}"),
                f"{n['ours']['rmse_mm']:.3f} / {n['peer_raw']['rmse_mm']:.3f} / "
                f"{n['peer_smoothed']['rmse_mm']:.3f}",
                f"{n['ours']['settle_mm']:.2f} / {n['peer_raw']['settle_mm']:.2f} / "
                f"{n['peer_smoothed']['settle_mm']:.2f}",
                f"{n['ours']['peak_acceleration_m_s2']:.2g} / "
                f"{n['peer_raw']['peak_acceleration_m_s2']:.2g} / "
                f"{n['peer_smoothed']['peak_acceleration_m_s2']:.2g} "
                f"({n['piece_peak_acceleration_m_s2']:.2g})",
            )
    console = Console()
    if not console.is_terminal:
        console = Console(width=220)
    console.print(table)
