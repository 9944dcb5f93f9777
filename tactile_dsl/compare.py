"""Two runs compared, as the seed compares its framework with impedance control alone (Fig. 5).

:func:`compare_runs` reads two run directories (``summary.json`` and ``recording.tsrec``) and
returns a :class:`Comparison`: for each run the :class:`RunFigures` the table shows (the
outcome and success metric, the contact force over the apply-force primitives P2: mean, spread
and its coefficient of variation, the peak, contact losses, recoveries, time) and its recording
for the plot (:mod:`tactile_dsl.compare_plot`), with the warnings to print: a recording read in
part (:mod:`tactile_dsl.recording_reader`'s rules), two runs of different skills or different
θ (compared all the same).

A run directory that cannot be compared is a :class:`~tactile_dsl.errors.TskillError` naming
the path and, for a summary, the field: a missing directory, no ``summary.json``, one that is not
JSON or lacks a field, a recording from which nothing usable can be read. Forces [N], times [s];
the metric in the unit the summary reports it in.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from .errors import TskillError
from .recording import RECORDING_NAME, Recording
from .recording_reader import read_recording
from .run.summary import RunSummary
from .scene_catalog import METRICS, SCENES, TaskMetric

__all__ = [
    "COMPARE_COLUMNS",
    "Comparison",
    "LoadedRun",
    "RunFigures",
    "compare_runs",
    "load_run",
]

SUMMARY_NAME = "summary.json"
COMPARE_COLUMNS: tuple[str, ...] = (
    "t", "fx", "fy", "fz", "fd_x", "fd_y", "fd_z", "primitive", "mu",
)  # fmt: skip
"""The recording columns a comparison reads (a recording without one of them is refused)."""

_DEFAULTED = {
    "control",
    "force_tracking",
    "true_force_tracking",
    "warnings",
}  # summary fields an older summary may lack (read back with a default)


@dataclass(frozen=True)
class RunFigures:
    """What the comparison table shows of one run. ``control``: ``framework``, ``framework
    without feed-forward`` or ``impedance``; ``metric``: the success metric's name (None when
    the run's scene reports none), its value and unit as the summary reports them; the contact
    force over P2 [N]: mean, standard deviation and their ratio (NaN for a zero mean), peak
    over the run [N]; P2's steady-state force tracking error (RMS as a percentage of f_d, and
    its mean [N]; NaN where the run had none), of the measured force and (``true_``) of the
    scene's true contact force (NaN where the backend reported none); ``sim_time_s`` [s]."""

    run: str
    skill: str
    control: str
    success: bool | None
    reason: str
    outcome: Mapping[str, float]
    metric: str | None
    metric_value: float
    metric_unit: str
    force_mean_n: float
    force_std_n: float
    force_cv: float
    force_max_n: float
    tracking_rms_percent: float
    tracking_error_mean_n: float
    true_tracking_rms_percent: float
    true_tracking_error_mean_n: float
    contact_losses: int
    recoveries: int
    sim_time_s: float

    def to_dict(self) -> dict[str, Any]:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["outcome"] = dict(self.outcome)
        d["force_cv"] = None if math.isnan(self.force_cv) else self.force_cv
        d["metric_value"] = None if math.isnan(self.metric_value) else self.metric_value
        for k in (
            "tracking_rms_percent",
            "tracking_error_mean_n",
            "true_tracking_rms_percent",
            "true_tracking_error_mean_n",
        ):
            d[k] = None if math.isnan(d[k]) else d[k]
        return d


@dataclass(frozen=True)
class LoadedRun:
    """A run directory read: its summary, its recording (read as far as it is good) and the
    task metric the plot draws (None: the recording has no column of it)."""

    path: Path
    summary: RunSummary
    recording: Recording
    metric: TaskMetric | None

    @property
    def label(self) -> str:
        """The run as the table's column and the plot's legend name it."""
        return f"{self.path.name or self.path} ({control_of(self.summary)})"


@dataclass(frozen=True)
class Comparison:
    """Two runs, their figures, and the warnings (one line each) to print before the table."""

    a: LoadedRun
    b: LoadedRun
    figures: tuple[RunFigures, RunFigures]
    warnings: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        return {
            "a": self.figures[0].to_dict(),
            "b": self.figures[1].to_dict(),
            "same_skill": self.a.summary.skill == self.b.summary.skill,
            "same_params": self.a.summary.params == self.b.summary.params,
            "warnings": list(self.warnings),
        }


def control_of(s: RunSummary) -> str:
    """The law a run ran with, as the comparison names it."""
    if s.control == "framework" and not s.feedforward:
        return "framework without feed-forward"
    return s.control


def _read_summary(run: Path) -> RunSummary:
    path = run / SUMMARY_NAME
    if not path.is_file():
        raise TskillError(f"{path}: no run summary there (is {run} a run directory?)")
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise TskillError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise TskillError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    except json.JSONDecodeError as exc:
        raise TskillError(f"{path}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
    if not isinstance(d, dict):
        raise TskillError(f"{path}: not a run summary (a JSON object)")
    missing = [f for f in RunSummary.__dataclass_fields__ if f not in d and f not in _DEFAULTED]
    if "backend" not in d:
        missing.insert(0, "backend")
    if missing:
        raise TskillError(
            f"{path}: {missing[0]}: missing; not the summary of a `tskill run` "
            f"(missing: {', '.join(missing)})"
        )
    try:
        return RunSummary.from_dict(d)
    except (TypeError, ValueError, KeyError, AttributeError) as exc:
        raise TskillError(f"{path}: not a run summary tskill can read: {exc}") from None


def _metric(s: RunSummary, rec: Recording) -> TaskMetric | None:
    """The run's success metric: as its recording names it, else its scene's."""
    name = rec.header.get("success_metric")
    if isinstance(name, str) and name in METRICS:
        return METRICS[name]
    scene = s.backend.get("scene")
    if isinstance(scene, str) and scene in SCENES:
        return SCENES[scene].success_metric
    return None


def load_run(run: str | Path) -> LoadedRun:
    """Read a run directory for comparison (raises :class:`TskillError` naming the path)."""
    path = Path(run)
    if not path.exists():
        raise TskillError(f"{path}: no such run directory")
    if not path.is_dir():
        raise TskillError(f"{path}: not a run directory (give the directory of a `tskill run`)")
    summary = _read_summary(path)
    if not (path / RECORDING_NAME).exists():
        raise TskillError(f"{path / RECORDING_NAME}: no recording there")
    rec = read_recording(path, needs=COMPARE_COLUMNS, min_rows=2)
    metric = _metric(summary, rec)
    if metric is not None and f"task.{metric.name}" not in rec.columns:
        metric = None
    return LoadedRun(path, summary, rec, metric)


def figures_of(run: LoadedRun) -> RunFigures:
    """The table's figures of ``run``, from its summary."""
    s = run.summary
    cf, ft, tt = s.contact_force_n, s.force_tracking, s.true_force_tracking
    m = run.metric
    if m is None:
        scene = s.backend.get("scene")
        m = SCENES[scene].success_metric if isinstance(scene, str) and scene in SCENES else None
    value = math.nan
    if m is not None and m.outcome_key in s.outcome:
        value = float(s.outcome[m.outcome_key])
    return RunFigures(
        run=str(run.path),
        skill=s.skill,
        control=control_of(s),
        success=s.success,
        reason=s.reason,
        outcome=dict(s.outcome),
        metric=m.name if m is not None else None,
        metric_value=value,
        metric_unit=m.reported_unit if m is not None else "",
        force_mean_n=cf.mean_apply,
        force_std_n=cf.std_apply,
        force_cv=round(cf.std_apply / cf.mean_apply, 4) if cf.mean_apply > 0 else math.nan,
        force_max_n=cf.max,
        tracking_rms_percent=ft.error_rms_percent if ft is not None else math.nan,
        tracking_error_mean_n=ft.error_mean_n if ft is not None else math.nan,
        true_tracking_rms_percent=tt.error_rms_percent if tt is not None else math.nan,
        true_tracking_error_mean_n=tt.error_mean_n if tt is not None else math.nan,
        contact_losses=s.contact_losses,
        recoveries=s.recoveries,
        sim_time_s=s.sim_time_s,
    )


def compare_runs(run_a: str | Path, run_b: str | Path) -> Comparison:
    """Read both runs and compare them; the warnings name what differs beyond the control."""
    a, b = load_run(run_a), load_run(run_b)
    warnings = [d.format() for r in (a, b) for d in r.recording.damage]
    sa, sb = a.summary, b.summary
    if sa.skill != sb.skill:
        warnings.append(
            f"warning: {a.path} is a run of '{sa.skill}', {b.path} of '{sb.skill}': "
            "different skills, compared all the same"
        )
    elif sa.params != sb.params:
        differ = sorted(k for k in {*sa.params, *sb.params} if sa.params.get(k) != sb.params.get(k))
        warnings.append(
            f"warning: {a.path} and {b.path} ran with different θ ({', '.join(differ)}): "
            "not only the control differs"
        )
    return Comparison(a, b, (figures_of(a), figures_of(b)), tuple(warnings))
