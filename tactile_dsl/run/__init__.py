"""Running: the one 1 kHz loop, the run API, the typed summaries, and the preflight.

- :mod:`.loop`: the loop that closes any commander around any backend, with its guards and
  statistics.
- :mod:`.skill`: a compiled skill's blended policy as the loop's commander, and its summary.
- :mod:`.api`: :func:`run_skill` (a file, its options, a summary back), the only place a
  concrete backend is chosen (:func:`open_backend`).
- :mod:`.options`: :class:`RunOptions` and :class:`RobotTarget`, and parsing of their values.
- :mod:`.summary`: :class:`RunSummary` and :class:`RecordSummary`, whose JSON is
  ``summary.json``.
- :mod:`.outputs`: what a run leaves after its loop (the summary before the plot), and
  :class:`RunOutputError` when an output failed (the summary kept in it).
- :mod:`.preflight` and :mod:`.preflight_record`: a skill checked in simulation against the
  Panda's limits, and the record a robot run requires.
"""

from .api import CheckedRun, check_run, open_backend, prepare, run_skill
from .loop import Commander, LoopLimits, LoopStats, OutputFault, Progress, RunLoop
from .options import RobotTarget, RunOptions, parse_disturbance, parse_task_pose, split_overrides
from .outputs import RunOutputError
from .skill import RunResult, run_on_backend
from .summary import RecordSummary, RunSummary

__all__ = [
    "CheckedRun",
    "Commander",
    "LoopLimits",
    "LoopStats",
    "OutputFault",
    "Progress",
    "RecordSummary",
    "RobotTarget",
    "RunLoop",
    "RunOptions",
    "RunOutputError",
    "RunResult",
    "RunSummary",
    "check_run",
    "open_backend",
    "parse_disturbance",
    "parse_task_pose",
    "prepare",
    "run_on_backend",
    "run_skill",
    "split_overrides",
]
