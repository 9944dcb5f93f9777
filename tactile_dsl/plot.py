"""The run plot, laid out as the seed's Figs. 4–7: x(1), x(2), x(3) and the force against time,
the primitives shaded and labelled, contact losses marked."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np

from .errors import TskillError
from .recording import Recording
from .recording_reader import read_recording
from .writing import write_whole

__all__ = ["PLOT_COLUMNS", "plot_recording", "plot_run", "read_for_plot", "save_figure"]

PLOT_COLUMNS: tuple[str, ...] = (
    "t", "x", "y", "z", "xd_x", "xd_y", "xd_z", "fx", "fy", "fz", "fd_x", "fd_y", "fd_z",
    "primitive", "mu",
)  # fmt: skip
"""The columns the plot draws from (a recording without one of them is refused)."""

MAX_DRAWN_VALUE = 1e9  # [m, N]: beyond any pose or force of a run; matplotlib overflows near 1e308
_COLOURS = {"establish_contact": "#cfe2f3", "apply_force": "#f4cccc", "break_contact": "#d9ead3"}
_SYMBOL = {"establish_contact": "P1", "apply_force": "P2", "break_contact": "P3"}


def save_figure(fig: Any, out: Path, what: str, fmt: str = "png") -> Path:
    """Lay ``fig`` out, close it and write it to ``out`` whole (a full disk leaves no torn
    image); ``what`` names it in a message."""
    import matplotlib.pyplot as plt

    image = io.BytesIO()
    try:
        fig.tight_layout()
        fig.savefig(image, format=fmt, dpi=110)
    finally:
        plt.close(fig)
    write_whole(out, image.getvalue(), what)
    return out


def read_for_plot(run: str | Path) -> Recording:
    """The recording of ``run`` as the plot reads it: :data:`PLOT_COLUMNS` checked, at least
    two usable rows (what was damaged in ``damage``)."""
    return read_recording(run, needs=PLOT_COLUMNS, min_rows=2)


def plot_run(run: str | Path, out: Path) -> Path:
    """Draw the recording of ``run`` into ``out`` (.png or .svg)."""
    return plot_recording(read_for_plot(run), out)


def plot_recording(rec: Recording, out: Path) -> Path:
    """Draw ``rec`` (as :func:`read_for_plot` reads it) into ``out`` (.png or .svg), written
    whole; raises :class:`~tactile_dsl.errors.TskillError` when it cannot be written."""
    fmt = out.suffix.lstrip(".").lower()
    if fmt not in ("png", "svg"):
        raise TskillError(f"{out}: the plot is written as .png or .svg")
    if len(rec.data) < 2:
        raise TskillError(f"{rec.path}: the recording has fewer than two rows")
    drawn = [rec.columns.index(c) for c in PLOT_COLUMNS if c in rec.columns]
    with np.errstate(invalid="ignore"):
        huge = np.abs(rec.data[:, drawn]) > MAX_DRAWN_VALUE
    if huge.any():
        row, j = (int(v) for v in np.argwhere(huge)[0])
        name = rec.columns[drawn[j]]
        raise TskillError(
            f"{rec.path}: row {row}: {name} = {rec.data[row, drawn[j]]:g} cannot be drawn (the "
            f"plot draws values up to {MAX_DRAWN_VALUE:g} in magnitude; export reads the rows as "
            "they are)"
        )
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = rec.column("t")
    kinds = rec.header.get("kinds", [])
    ids = rec.primitive_ids
    prim = rec.column("primitive").astype(int)
    force = np.linalg.norm(rec.data[:, [rec.columns.index(c) for c in ("fx", "fy", "fz")]], axis=1)
    fd = np.linalg.norm(
        rec.data[:, [rec.columns.index(c) for c in ("fd_x", "fd_y", "fd_z")]], axis=1
    )
    fig, axes = plt.subplots(4, 1, figsize=(9, 8), sharex=True)
    rows = (("x", "x(1) [m]"), ("y", "x(2) [m]"), ("z", "x(3) [m]"))
    for ax, (col, label) in zip(axes[:3], rows, strict=True):
        ax.plot(t, rec.column(col), color="k", lw=1.0, label="x")
        ax.plot(t, rec.column(f"xd_{col}"), color="C0", lw=0.8, ls="--", label="x_d")
        ax.set_ylabel(label)
    axes[3].plot(t, force, color="k", lw=0.8, label="|f_ext|")
    axes[3].plot(t, fd, color="C3", lw=0.8, ls="--", label="|f_d|")
    axes[3].set_ylabel("Force [N]")
    axes[3].set_xlabel("t [s]")
    axes[0].legend(loc="upper right", fontsize=7)
    axes[3].legend(loc="upper right", fontsize=7)
    # shade the primitives
    changes = np.flatnonzero(np.diff(prim)) + 1
    starts = np.concatenate(([0], changes))
    ends = np.concatenate((changes, [len(prim)]))
    for a, b in zip(starts, ends, strict=True):
        kind = kinds[prim[a]] if 0 <= prim[a] < len(kinds) else ""
        for ax in axes:
            ax.axvspan(t[a], t[min(b, len(t) - 1)], color=_COLOURS.get(kind, "#eeeeee"), lw=0)
        width = (t[min(b, len(t) - 1)] - t[a]) / (t[-1] - t[0])
        if width > 0.012:  # the name where it fits, the P-number where only that does
            name = ids[prim[a]] if 0 <= prim[a] < len(ids) else str(prim[a])
            symbol = _SYMBOL.get(kind, "")
            axes[0].text(
                0.5 * (t[a] + t[min(b, len(t) - 1)]),
                1.02,
                f"{symbol}\n{name}" if width > 0.04 else symbol,
                transform=axes[0].get_xaxis_transform(),
                ha="center",
                va="bottom",
                fontsize=6,
            )
    # the shading's key, for spans too narrow to label
    from matplotlib.patches import Patch

    key = [
        Patch(color=_COLOURS[k], label=f"{_SYMBOL[k]} {k.replace('_', ' ')}")
        for k in _COLOURS
        if k in kinds
    ]
    if key:
        fig.legend(handles=key, loc="lower center", ncol=len(key), fontsize=7, frameon=False)
    # contact losses: the steps where μ drops to 0
    mu = rec.column("mu")
    for i in np.flatnonzero((mu[1:] < 0.5) & (mu[:-1] > 0.5)) + 1:
        for ax in axes:
            ax.axvline(t[i], color="C3", lw=1.0, ls=":")
    fig.suptitle(
        f"skill {rec.header.get('skill', '')} in the {rec.header.get('scene', '')} scene: motion "
        "in the task frame and contact force",
        fontsize=10,
        y=0.995,
    )
    image = io.BytesIO()
    try:
        fig.tight_layout(rect=(0, 0.03, 1, 0.97))
        fig.savefig(image, format=fmt, dpi=110)
    except (OverflowError, ValueError) as exc:  # what the check above did not foresee
        raise TskillError(f"{rec.path}: cannot be drawn: {exc}") from None
    finally:
        plt.close(fig)
    write_whole(out, image.getvalue(), "plot")  # a full disk leaves no torn image
    return out
