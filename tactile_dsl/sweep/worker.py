"""One run of a sweep, as a worker process (local or on a Ray node) makes it.

:func:`execute` never raises for the run's own sake: what the run raised is kept in its
:class:`~tactile_dsl.sweep.record.RunRecord` (``error``), so that one bad run never stops a
sweep. The skill is read from the path the sweep was given when that path holds the same bytes,
else from the text the :class:`~tactile_dsl.sweep.plan.RunSpec` carries (a Ray node elsewhere),
written once into a temporary directory named after its hash.
"""

from __future__ import annotations

import hashlib
import os
import socket
import tempfile
import time
import traceback
from pathlib import Path
from typing import Any

from ..errors import TskillError
from ..run.api import run_skill
from ..run.options import RunOptions
from ..run.outputs import RunOutputError
from .plan import RunSpec
from .record import RunRecord, RunStatus

__all__ = ["execute", "skill_path_for"]


def skill_path_for(spec: RunSpec) -> Path:
    """A path holding the skill file's exact bytes: the sweep's own, or a copy from its text."""
    own = Path(spec.skill_path)
    try:
        if hashlib.sha256(own.read_bytes()).hexdigest() == spec.skill_sha256:
            return own
    except OSError:
        pass
    copy = Path(tempfile.gettempdir()) / f"tskill-sweep-{spec.skill_sha256[:16]}" / own.name
    if not copy.exists():
        copy.parent.mkdir(parents=True, exist_ok=True)
        part = copy.with_suffix(f".{os.getpid()}.part")
        part.write_bytes(spec.skill_text.encode("utf-8"))
        part.replace(copy)
    return copy


def execute(spec: RunSpec) -> RunRecord:
    """Make the run ``spec`` describes and return its record (whatever happened)."""
    t0 = time.monotonic()
    worker = f"{socket.gethostname()}:{os.getpid()}"

    def record(
        status: RunStatus, summary: dict[str, Any] | None = None, error: str | None = None
    ) -> RunRecord:
        return RunRecord(
            run_id=spec.run_id,
            cell=spec.cell,
            seed=spec.seed,
            values=dict(spec.values),
            status=status,
            overrides=list(spec.overrides),
            summary=summary,
            error=error,
            elapsed_s=round(time.monotonic() - t0, 3),
            worker=worker,
        )

    options = RunOptions(
        overrides=list(spec.overrides),
        out_dir=None if spec.keep_dir is None else Path(spec.keep_dir),
        plant=spec.plant,
        seed=spec.seed,
    )
    try:
        result = run_skill(skill_path_for(spec), options)
    except RunOutputError as exc:  # it ran; an output (the kept recording) failed
        summary = exc.summary.to_dict()
        summary["skill_file"] = spec.skill_file
        return record("done", summary, str(exc))
    except TskillError as exc:
        return record("error", error=str(exc))
    except Exception:
        return record("error", error="internal error: " + traceback.format_exc())
    summary = result.summary.to_dict()
    summary["skill_file"] = spec.skill_file  # as the sweep was given it, as `tskill run` says
    return record("done", summary)
