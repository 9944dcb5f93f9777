"""``tskill teach --report DIR``: how well each primitive's fit reproduces the demonstration.

``report.json``: per demonstration its noise, smoothing and segmentation; the groups of
episodes (which primitives, which episodes, the press and P1's threshold and depth); per
primitive its segments, λ (and the segments' range), N, the regulariser, the condition number,
the largest weight, the fit's RMSE in position [m], orientation [rad] and force [N] (the force
model against the demonstrated normal force, P2), the goals' spread; and how each derived number
was derived. ``report.png``: the first demonstration's x(1), x(2), x(3) and |f| against time,
the episodes' P1–P3 shaded, each primitive's reproduction of its first segment drawn over it.
"""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from ..writing import check_directory, write_whole
from .structure import describe_group
from .teach import TeachResult

__all__ = ["write_report"]

_COLOURS = {"establish_contact": "#cfe2f3", "apply_force": "#f4cccc", "break_contact": "#d9ead3"}


def report_dict(result: TeachResult) -> dict[str, Any]:
    demos = []
    for t in result.taught:
        seg = t.segmentation
        demos.append(
            {
                "source": t.demo.source,
                "duration_s": round(t.demo.duration, 4),
                "position_noise_m": t.smoothed.position_noise_m,
                "smoothing_window_s": t.smoothed.window_s,
                "segmentation": {
                    "f_on_n": round(seg.f_on, 4),
                    "f_off_n": round(seg.f_off, 4),
                    "noise_n": round(seg.noise_n, 4),
                    "episodes": [
                        {
                            kind: [round(float(t.demo.t[a]), 4), round(float(t.demo.t[b - 1]), 4)]
                            for kind, (a, b) in (("p1", e.p1), ("p2", e.p2), ("p3", e.p3))
                        }
                        for e in seg.episodes
                    ],
                },
            }
        )
    return {
        "demonstrations": demos,
        "groups": [
            {
                "primitives": [f.id for f in plan.fits],
                "episodes": describe_group(plan.group, result.taught),
                "repeated": plan.group.repeated,
                "threshold_n": plan.threshold,
                "normal": [float(v) for v in plan.press.normal],
                "held_force_n": plan.press.held_n,
                "depth_m": plan.press.depth,
            }
            for plan in result.plans
        ],
        "primitives": [
            {
                "id": f.id,
                "kind": f.kind,
                "segments": [
                    {
                        "source": p.source,
                        "episode": p.episode + 1,
                        "start_s": round(p.start_s, 4),
                        "end_s": round(p.end_s, 4),
                        "extended_s": round(p.extended_s, 4),
                    }
                    for p in f.pieces
                ],
                "duration_s": round(f.duration, 4),
                "duration_range_s": [round(v, 4) for v in f.duration_range],
                "goal_spread_m": f.goal_spread_m,
                "basis_functions": f.n_basis,
                "ridge": f.ridge,
                "condition_number": f.condition,
                "max_weight": f.max_weight,
                "rmse_position_m": f.rmse_position_m,
                "rmse_orientation_rad": f.rmse_orientation_rad,
                "rmse_force_n": f.rmse_force_n if f.force is not None else None,
                "mean_force_n": round(f.mean_force_n, 4),
                "held_force_range_n": list(f.held_range) if f.force is not None else None,
                "force": f.force,
            }
            for f in result.primitives
        ],
        "derived": result.notes,
    }


def write_report(result: TeachResult, out: Path) -> Path:
    """Write ``report.json`` and ``report.png`` into ``out``; returns the directory."""
    check_directory(out)
    write_whole(out / "report.json", json.dumps(report_dict(result), indent=2) + "\n", "report")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    demo, seg = result.demo, result.segmentation
    t = demo.t
    fig, axes = plt.subplots(4, 1, figsize=(9, 8), sharex=True)
    for k, ax in enumerate(axes[:3]):
        ax.plot(t, demo.position[:, k], color="k", lw=1.0, label="demonstration")
        ax.set_ylabel(f"x({k + 1}) [m]")
    axes[3].plot(t, demo.force, color="k", lw=0.6, label="|f| demonstrated")
    axes[3].plot(t, seg.filtered, color="C1", lw=0.8, label="|f| filtered")
    axes[3].axhline(seg.f_on, color="C1", lw=0.6, ls=":")
    axes[3].axhline(seg.f_off, color="C1", lw=0.6, ls=":")
    axes[3].set_ylabel("Force [N]")
    axes[3].set_xlabel("t [s]")
    kinds = ("establish_contact", "apply_force", "break_contact")
    for e in seg.episodes:
        for kind, (a, b) in zip(kinds, (e.p1, e.p2, e.p3), strict=True):
            for ax in axes:
                ax.axvspan(t[a], t[b - 1], color=_COLOURS[kind], lw=0)
    for f in result.primitives:
        if f.pieces[0].source != demo.source:
            continue
        i0 = round((f.pieces[0].start_s - t[0]) / demo.dt)
        n = len(f.reproduced_position)
        tt = t[i0 : i0 + n]
        for k, ax in enumerate(axes[:3]):
            ax.plot(tt, f.reproduced_position[: len(tt), k], color="C0", lw=1.0, ls="--")
        if f.force is not None and len(f.reproduced_force):
            mag = np.linalg.norm(f.reproduced_force, axis=1)
            axes[3].plot(tt, mag[: len(tt)], color="C3", lw=1.0, ls="--", label="|f_d| taught")
    axes[0].plot([], [], color="C0", ls="--", label="DMP reproduction")
    axes[0].legend(loc="upper right", fontsize=7)
    axes[3].legend(loc="upper right", fontsize=7)
    fig.suptitle(
        f"teaching from {Path(demo.source).name}: segmentation and reproduction",
        fontsize=10,
        y=0.995,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    image = io.BytesIO()
    try:
        fig.savefig(image, format="png", dpi=110)
    finally:
        plt.close(fig)
    write_whole(out / "report.png", image.getvalue(), "report's plot")
    return out
