"""``convergence.png``: how a tune went, against the runs it had used.

Top: each candidate's success rate (a dot; the file's own θ a square) and the best key's rate
so far (a line). Bottom: each tuned θ of each candidate, as a share of its box (0 its LOW,
1 its HIGH), the best so far drawn as a line.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ..plot import save_figure

if TYPE_CHECKING:
    from .objective import Objective
    from .search import TunedParam
    from .tune import Candidate

__all__ = ["plot_convergence"]


def plot_convergence(
    candidates: Sequence[Candidate],
    params: Sequence[TunedParam],
    objective: Objective,
    out: Path,
    runs_per_candidate: int,
) -> Path:
    """Draw the tune's convergence into ``out`` (PNG), written whole."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    used: list[int] = []
    n = 0
    for c in candidates:
        n += 0 if c.refused else runs_per_candidate
        used.append(n)
    best_rate: list[float] = []
    best_theta: list[dict[str, float]] = []
    best = None
    for c in candidates:
        if best is None or c.key < best.key:
            best = c
        best_rate.append(best.measured.rate)
        best_theta.append(best.theta)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7.5, 6.5), sharex=True)
    try:
        rates = [c.measured.rate for c in candidates]
        top.scatter(used[1:], rates[1:], s=18, label="candidate")
        top.scatter(used[:1], rates[:1], marker="s", s=40, color="k", label="the file's θ")
        top.step(used, best_rate, where="post", color="C2", label=f"best ({objective.name})")
        top.set_ylabel("success rate")
        top.set_ylim(-0.05, 1.05)
        top.legend(loc="lower right", fontsize=8)
        top.set_title(f"tune: {objective.description}", fontsize=10)
        for i, p in enumerate(params):
            share = [p.to_unit(c.theta[p.name]) for c in candidates]
            bottom.scatter(used, share, s=12, color=f"C{i}", alpha=0.6)
            bottom.step(
                used,
                [p.to_unit(t[p.name]) for t in best_theta],
                where="post",
                color=f"C{i}",
                label=f"{p.name} in [{p.low:g}, {p.high:g}]",
            )
        bottom.set_ylabel("θ (share of its box)")
        bottom.set_xlabel("runs used")
        bottom.set_ylim(-0.05, 1.05)
        bottom.legend(loc="best", fontsize=8)
    except BaseException:
        plt.close(fig)
        raise
    return save_figure(fig, out, "convergence plot")
