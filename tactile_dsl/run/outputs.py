"""What a run leaves once its loop has ended, in the order that loses least.

The loop ends cleanly whatever fails (the robot stopped, the recording closed: an output that
fails mid-run stops the run as a guard does, :class:`~tactile_dsl.run.loop.OutputFault`). Then
the summary is written (:func:`save_summary`, whole or not at all), before anything else that can
fail; then the plot, drawn from the recording unless the recording itself failed.

When anything failed after the run started, :func:`keep_outputs` raises
:class:`RunOutputError` (a user's error: exit 1), whose message names each path and what failed
there, the time the run was stopped and that the robot is stopped, the rows the recording keeps,
and where the summary is. A summary that cannot go to ``summary.json`` goes into the message
itself as JSON (the command line prints it on stderr): no sidecar file, since the full disk or
the removed directory that refused the summary would refuse a sidecar beside it too.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..errors import TskillError
from ..panda_limits import CONTROL_PERIOD_S as DT
from .loop import LoopStats, OutputFault
from .summary import RecordSummary, RunSummary, write_summary

__all__ = ["RunOutputError", "keep_outputs", "save_summary"]

SUMMARY_NAME = "summary.json"


class RunOutputError(TskillError):
    """A run that started could not keep every output; the message says which and why, and
    where the summary is (or holds it as JSON); ``summary`` is the run's summary."""

    def __init__(self, message: str, summary: RunSummary | RecordSummary) -> None:
        super().__init__(message)
        self.summary = summary


def save_summary(out: Path | None, summary: RunSummary | RecordSummary) -> TskillError | None:
    """Write ``out/summary.json`` (nothing when ``out`` is None); the error when it could not
    be written, which :func:`keep_outputs` reports with the summary itself."""
    if out is None:
        return None
    try:
        write_summary(out, summary)
    except TskillError as exc:
        return exc
    return None


def keep_outputs(
    out: Path | None,
    summary: RunSummary | RecordSummary,
    stats: LoopStats,
    unsaved: TskillError | None,
    plot_name: str,
) -> None:
    """Draw the plot ``out/plot_name`` (when the recording is whole and has two rows or more),
    then raise :class:`RunOutputError` if the loop's output (``stats.fault``), the summary
    (``unsaved``, from :func:`save_summary`) or the plot failed."""
    fault = stats.fault
    lines = [] if fault is None else [_fault_line(fault)]
    plot_error = None
    if out is not None and stats.steps >= 2 and (fault is None or not fault.recording):
        from ..plot import plot_run

        try:
            plot_run(out, out / plot_name)
        except TskillError as exc:  # cannot be written (or its recording read)
            plot_error = str(exc)
    if fault is None and unsaved is None and plot_error is None:
        return
    if unsaved is not None:
        text = json.dumps(summary.to_dict(), indent=2)
        lines.append(f"{unsaved}; the summary follows as JSON:\n{text}")
    elif out is not None:
        lines.append(f"the summary is in {out / SUMMARY_NAME}")
    if plot_error is not None:
        lines.append(f"{plot_error} (redraw it with tskill plot {out})")
    raise RunOutputError("\n".join(lines), summary)


def _fault_line(fault: OutputFault) -> str:
    when = "was stopped" if fault.stopped_run else "had ended"
    line = f"{fault.message}; the run {when} at t = {fault.at_s:.3f} s, the robot is stopped"
    if fault.recording:
        n = fault.rows_kept
        line += (
            f"; the recording keeps its first {n} rows (to t = {(n - 1) * DT:.3f} s)"
            if n
            else "; the recording keeps no rows"
        )
    return line
