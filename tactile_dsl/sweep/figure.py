"""``sweep.png``: the success rate over the sweep's first two keys.

Two or more keys on a grid: a heat map of the (sensed) rate (red 0 to green 1), each cell
annotated with its successes of its runs and, where the simulation's ground truth judged some of
them otherwise, how many (``≠ truth``); with more keys the runs of the other keys' values are
pooled, as the title says. One key: the rate against its values, with Wilson 95 % intervals as
error bars. A sampled key (drawn, not on a grid) is drawn as a scatter of its cells' rates over
the drawn values. No key: one bar.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ..plot import save_figure
from .plan import SweepPlan
from .record import RunRecord
from .stats import CellStats, wilson

__all__ = ["plot_sweep"]


def _pooled(
    records: Sequence[RunRecord], keys: Sequence[str]
) -> dict[tuple[float, ...], tuple[int, int, int]]:
    """By the values of ``keys``, pooled over every other key: (successes, runs, runs the
    simulation's ground truth judged otherwise than the sensing)."""
    out: dict[tuple[float, ...], tuple[int, int, int]] = {}
    for r in records:
        at = tuple(r.values[k] for k in keys)
        gt = (r.summary or {}).get("ground_truth") or {}
        k, n, d = out.get(at, (0, 0, 0))
        out[at] = (k + int(r.success), n + 1, d + int(gt.get("agrees") is False))
    return out


def plot_sweep(
    plan: SweepPlan, stats: Sequence[CellStats], records: Sequence[RunRecord], out: Path
) -> Path:
    """Draw the sweep's figure into ``out`` (PNG), written whole."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = plan.keys
    sampled = any(v.sampled for v in plan.varies[:2])
    pooled_over = keys[2:]  # the figure's axes are the first two keys
    title = f"{Path(plan.skill_file).name}: success over {len(plan.seeds)} seed(s) per cell"
    title += f", plant {plan.plant}"
    if pooled_over:
        title += f"\n(pooled over {', '.join(pooled_over)})"
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    try:
        if not keys:
            s = stats[0]
            ax.bar([0], [s.rate or 0.0], yerr=[[(s.rate or 0) - s.low], [s.high - (s.rate or 0)]])
            ax.set_xticks([0], ["all runs"])
            ax.set_ylabel("success rate")
            ax.set_ylim(0, 1.05)
        elif sampled:
            xs = [s.values[keys[0]] for s in stats]
            rates = [s.rate if s.rate is not None else float("nan") for s in stats]
            if len(keys) >= 2:
                ys = [s.values[keys[1]] for s in stats]
                sc = ax.scatter(xs, ys, c=rates, cmap="RdYlGn", vmin=0, vmax=1, s=60)
                ax.set_ylabel(keys[1])
                fig.colorbar(sc, ax=ax, label="success rate")
            else:
                ax.scatter(xs, rates)
                ax.set_ylabel("success rate")
                ax.set_ylim(-0.05, 1.05)
            ax.set_xlabel(keys[0])
        elif len(keys) == 1:
            pooled = _pooled(records, keys[:1])
            xs = sorted(v for (v,) in pooled)
            rates, lo, hi = [], [], []
            for x in xs:
                k, n, _ = pooled[(x,)]
                a, b = wilson(k, n)
                rates.append(k / n)
                lo.append(k / n - a)
                hi.append(b - k / n)
            ax.errorbar(xs, rates, yerr=[lo, hi], marker="o", capsize=4)
            ax.set_xlabel(keys[0])
            ax.set_ylabel("success rate (Wilson 95 %)")
            ax.set_ylim(-0.05, 1.05)
        else:
            pooled = _pooled(records, keys[:2])
            xs = list(plan.varies[0].values)
            ys = list(plan.varies[1].values)
            grid = [[float("nan")] * len(xs) for _ in ys]
            for j, y in enumerate(ys):
                for i, x in enumerate(xs):
                    k, n, d = pooled.get((x, y), (0, 0, 0))
                    if n:
                        grid[j][i] = k / n
                    text = f"{k}/{n}"
                    if d:
                        text += f"\n{d} ≠ truth"
                    ax.text(i, j, text, ha="center", va="center", fontsize=9)
            im = ax.imshow(grid, cmap="RdYlGn", vmin=0, vmax=1, origin="lower", aspect="auto")
            ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs])
            ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys])
            ax.set_xlabel(keys[0])
            ax.set_ylabel(keys[1])
            fig.colorbar(im, ax=ax, label="success rate")
        ax.set_title(title, fontsize=10)
    except BaseException:
        plt.close(fig)
        raise
    return save_figure(fig, out, "sweep figure")
