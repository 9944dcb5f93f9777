"""Sweeps: a skill's success rate over variations of its θ, its scene and its plant, and seeds.

- :mod:`.spec`: ``--vary KEY=SPEC``, a list, a range or a distribution (:data:`DISTRIBUTIONS`).
- :mod:`.plan`: the cells, the seeds and every run (:class:`RunSpec`), checked before any runs.
- :mod:`.worker`: one run, as a worker process makes it (:func:`execute`, which never raises).
- :mod:`.executors`: where the runs are made: processes on this machine, or a Ray cluster.
- :mod:`.record`, :mod:`.store`: a run's record, and the sweep directory that resumes.
- :mod:`.stats`, :mod:`.figure`: success rates with Wilson intervals per cell, and the figure.
- :mod:`.sweep`: plan to table (:func:`run_sweep`; :func:`make_runs`, shared with tuning).
"""

from .executors import Executor, LocalPool, RayCluster, default_workers, open_executor
from .plan import Cell, RunSpec, SweepPlan, build_plan, parse_seeds
from .record import RunRecord
from .spec import DISTRIBUTIONS, Vary, parse_vary
from .stats import CellStats, cell_stats, wilson
from .store import SweepStore
from .sweep import SweepListener, SweepResult, make_runs, run_sweep

__all__ = [
    "DISTRIBUTIONS",
    "Cell",
    "CellStats",
    "Executor",
    "LocalPool",
    "RayCluster",
    "RunRecord",
    "RunSpec",
    "SweepListener",
    "SweepPlan",
    "SweepResult",
    "SweepStore",
    "Vary",
    "build_plan",
    "cell_stats",
    "default_workers",
    "make_runs",
    "open_executor",
    "parse_seeds",
    "parse_vary",
    "run_sweep",
    "wilson",
]
