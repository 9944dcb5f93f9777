"""A sweep's directory: ``sweep.json`` (what the sweep is), ``runs.jsonl`` (one
:class:`~tactile_dsl.sweep.record.RunRecord` per line, appended and flushed to the disk as each
run ends) and ``runs.csv`` (the same runs as a flat table, one row each).

A sweep re-run into the same directory resumes: the runs ``runs.jsonl`` holds as ``done`` or
``error`` are not made again (a ``crashed`` run is: its worker's death may have been the
machine's, not the run's; so is a run that met a bug of ours). One sweep at a time writes into
a directory (:func:`~tactile_dsl.dirlock.lock_directory`). The directory must hold the same
sweep in what makes its runs (the tskill version, the skill file's bytes, the plant, the fixed
``--set``): otherwise it is refused, since its results would be another skill's. Its cells and
seeds may differ (a grid widened, seeds added); runs outside the plan are kept in the file and
left out of the table. A last line torn by a kill in mid-write is dropped (that run is made
again).

The CSV is written whole (never torn) at the sweep's end and when it is interrupted; Parquet
would need pyarrow, which tskill does not depend on.
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import IO, Any

from ..dirlock import lock_directory, unlock_directory
from ..errors import TskillError
from ..writing import check_directory, os_reason, write_whole
from .record import RunRecord

__all__ = ["CSV_COLUMNS", "SweepStore"]

MANIFEST = "sweep.json"
RUNS = "runs.jsonl"
TABLE = "runs.csv"
# what must agree for a directory's runs to be this sweep's (the tskill version too: another
# version's runs may be another physics)
IDENTITY = ("tskill", "skill_sha256", "plant", "set")
INTERNAL = "internal error"  # how a record's error starts when the run met a bug of ours

CSV_COLUMNS = (
    "run_id",
    "cell",
    "seed",
    "status",
    "success",
    "reason",
    "truth_agrees",
    "sim_time_s",
    "contact_force_max_n",
    "contact_force_mean_p2_n",
    "steps_over_force_limit",
    "torque_clipped_steps",
    "torque_rate_clipped_steps",
    "max_torque_ratio",
    "tracking_rms_percent",
    "true_tracking_rms_percent",
    "contact_losses",
    "recoveries",
    "elapsed_s",
    "error",
)


def csv_row(rec: RunRecord, keys: Sequence[str] = ()) -> dict[str, Any]:
    """A record as a row of ``runs.csv``: its values of ``keys`` first."""
    s = rec.summary or {}
    params = s.get("params") or {}
    # a tune's θ are not among the cell's values: they are in the summary's params
    theta = {k: params.get(k.partition(".")[2], "") for k in keys if k not in rec.values}
    cf = s.get("contact_force_n") or {}
    lim = s.get("limits") or {}
    ft = s.get("force_tracking") or {}
    tt = s.get("true_force_tracking") or {}
    gt = s.get("ground_truth") or {}
    return {
        **rec.values,
        **theta,
        "run_id": rec.run_id,
        "cell": rec.cell,
        "seed": rec.seed,
        "status": rec.status,
        "success": s.get("success", ""),
        "reason": s.get("reason", ""),
        "truth_agrees": gt.get("agrees", ""),
        "sim_time_s": s.get("sim_time_s", ""),
        "contact_force_max_n": cf.get("max", ""),
        "contact_force_mean_p2_n": cf.get("mean_apply", ""),
        "steps_over_force_limit": cf.get("steps_over_limit", ""),
        "torque_clipped_steps": lim.get("torque_clipped_steps", ""),
        "torque_rate_clipped_steps": lim.get("torque_rate_clipped_steps", ""),
        "max_torque_ratio": lim.get("max_torque_ratio", ""),
        "tracking_rms_percent": ft.get("error_rms_percent", ""),
        "true_tracking_rms_percent": tt.get("error_rms_percent", ""),
        "contact_losses": s.get("contact_losses", ""),
        "recoveries": s.get("recoveries", ""),
        "elapsed_s": rec.elapsed_s,
        "error": (rec.error or "").splitlines()[0] if rec.error else "",
    }


class SweepStore:
    """The sweep directory ``out`` for the sweep ``manifest`` describes."""

    def __init__(self, out: Path, manifest: dict[str, Any], keys: Sequence[str]) -> None:
        self.out = out
        self.manifest = manifest
        self.keys = list(keys)
        self.records: dict[str, RunRecord] = {}
        self._file: IO[str] | None = None
        self._lock: int | None = None

    @property
    def runs_path(self) -> Path:
        return self.out / RUNS

    def open(self) -> SweepStore:
        """Check the directory, read what it holds, write the manifest; raises
        :class:`~tactile_dsl.errors.TskillError` for another sweep's directory or one that
        cannot be written."""
        check_directory(self.out)
        self._lock = lock_directory(self.out, self.out, "tskill sweep or tune")
        try:
            self._open()
        except BaseException:
            self.close()
            raise
        return self

    def _open(self) -> None:
        mpath = self.out / MANIFEST
        if mpath.exists():
            try:
                old = json.loads(mpath.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                raise TskillError(f"{mpath}: not a sweep's manifest ({exc})") from None
            differs = [k for k in IDENTITY if old.get(k) != self.manifest.get(k)]
            if differs:
                what = ", ".join(
                    f"{k} {old.get(k)!r} there, {self.manifest.get(k)!r} here" for k in differs
                )
                raise TskillError(
                    f"{self.out}: holds another sweep ({what}); its runs would not be this "
                    "sweep's: give another --out, or remove that directory"
                )
        self._read_runs()
        write_whole(mpath, json.dumps(self.manifest, indent=2) + "\n", "sweep manifest")
        try:
            self._file = self.runs_path.open("a", encoding="utf-8")
        except OSError as exc:
            raise TskillError(f"{self.runs_path}: cannot be written ({os_reason(exc)})") from None

    def _read_runs(self) -> None:
        path = self.runs_path
        if not path.exists():
            return
        try:
            raw = path.read_bytes()
        except OSError as exc:
            raise TskillError(f"{path}: cannot be read ({os_reason(exc)})") from None
        whole = raw[: raw.rfind(b"\n") + 1]  # a last line torn by a kill is dropped
        if len(whole) != len(raw):
            try:
                with path.open("r+b") as f:
                    f.truncate(len(whole))
            except OSError as exc:
                raise TskillError(f"{path}: cannot be repaired ({os_reason(exc)})") from None
        for n, line in enumerate(whole.decode("utf-8", "replace").splitlines(), start=1):
            if not line.strip():
                continue
            try:
                rec = RunRecord.from_dict(json.loads(line))
            except (ValueError, KeyError, TypeError) as exc:
                raise TskillError(
                    f"{path}:{n}: not a run's record ({exc}); the file was edited or belongs to "
                    "something else"
                ) from None
            self.records[rec.run_id] = rec

    def done(self, run_id: str) -> bool:
        """Whether the directory holds this run: ``done``, or an ``error`` the skill raised;
        not a ``crashed`` run, nor one that met a bug of ours (it may be fixed since)."""
        rec = self.records.get(run_id)
        if rec is None or rec.status == "crashed":
            return False
        return not (rec.status == "error" and (rec.error or "").startswith(INTERNAL))

    def add(self, rec: RunRecord) -> None:
        """Append ``rec`` to ``runs.jsonl``, on the disk before this returns."""
        assert self._file is not None, "open() first"
        self.records[rec.run_id] = rec
        try:
            self._file.write(json.dumps(rec.to_dict()) + "\n")
            self._file.flush()
            os.fsync(self._file.fileno())
        except OSError as exc:
            raise TskillError(
                f"{self.runs_path}: cannot be written ({os_reason(exc)}); the runs before this "
                "one are kept there, and re-running the sweep with the same --out makes the rest"
            ) from None

    def write_table(self, records: Iterable[RunRecord]) -> Path:
        """``runs.csv``, written whole, of ``records``."""
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=[*self.keys, *CSV_COLUMNS], extrasaction="ignore")
        w.writeheader()
        for rec in records:
            w.writerow(csv_row(rec, self.keys))
        path = self.out / TABLE
        write_whole(path, buf.getvalue(), "sweep table")
        return path

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
        if self._lock is not None:
            unlock_directory(self._lock)
            self._lock = None
