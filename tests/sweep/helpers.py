"""Run functions for the pool's tests: importable by a spawned worker, no physics."""

from __future__ import annotations

import os
import signal

from tactile_dsl.sweep.plan import RunSpec
from tactile_dsl.sweep.record import RunRecord


def echo(spec: RunSpec) -> RunRecord:
    """A run that succeeds when its seed is even, with its worker's pid."""
    summary = {"success": spec.seed % 2 == 0, "pid": os.getpid()}
    return RunRecord(spec.run_id, spec.cell, spec.seed, dict(spec.values), "done", summary)


def dies_at_seed_3(spec: RunSpec) -> RunRecord:
    """Seed 3 kills its own worker (as a segmentation fault or the OOM killer would)."""
    if spec.seed == 3:
        os.kill(os.getpid(), signal.SIGKILL)
    return echo(spec)
