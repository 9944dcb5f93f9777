"""The streaming recording: readable while written and after the writer is killed."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from tactile_dsl.cli.app import app
from typer.testing import CliRunner

from tactile_dsl.errors import TskillError
from tactile_dsl.recording import CSV_COLUMNS, RecordingWriter
from tactile_dsl.recording_reader import read_recording

from .conftest import ROOT


def test_rows_round_trip_and_a_torn_row_is_ignored(tmp_path: Path) -> None:
    w = RecordingWriter(tmp_path / "recording.tsrec", {"skill": "x"}, ["t", "a"], flush_every=3)
    for i in range(10):
        w.row[:] = (i * 1e-3, i)
        w.commit()
    w.close()
    with open(tmp_path / "recording.tsrec", "ab") as f:
        f.write(b"\x00" * 5)  # a torn last row
    rec = read_recording(tmp_path)
    np.testing.assert_array_equal(rec.column("a"), np.arange(10))


def test_not_a_recording_is_a_clear_error(tmp_path: Path) -> None:
    (tmp_path / "recording.tsrec").write_bytes(b"hello")
    with pytest.raises(TskillError, match="not a tskill recording"):
        read_recording(tmp_path)
    with pytest.raises(TskillError, match="no recording there"):
        read_recording(tmp_path / "missing")


def test_a_run_killed_halfway_leaves_a_recording_that_export_reads(tmp_path: Path) -> None:
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "tactile_dsl.cli",
            "run",
            str(ROOT / "skills" / "unscrew.yaml"),
            "--out",
            str(out),
            "--json",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        cwd=ROOT,
    )
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:  # wait until a few seconds of the run are on disk
            rec_path = out / "recording.tsrec"
            if rec_path.exists() and rec_path.stat().st_size > 3000 * 50 * 8:
                break
            time.sleep(0.2)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    assert not (out / "summary.json").exists()  # it really died mid-run
    rec = read_recording(out)
    assert rec.data[-1, 0] > 2.0  # seconds of simulation survived
    csv = tmp_path / "run.csv"
    result = CliRunner().invoke(app, ["export", str(out), "--csv", str(csv)])
    assert result.exit_code == 0, result.output
    lines = csv.read_text().splitlines()
    assert lines[0] == ",".join([*CSV_COLUMNS, "screw_turns", "screw_out"])
    assert len(lines) == len(rec.data) + 1
    assert lines[1].split(",")[17] == "engage"  # the primitive by name


def test_a_write_that_fails_keeps_the_complete_rows_and_ends_the_writer(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A full disk part-way through a block: the rows before it read back whole, the writer
    raises once, names the file, and writes nothing after (its close does not raise again)."""
    from tactile_dsl.recording import RecordingWriteError

    from .faults import NO_SPACE, fill_disk

    path = tmp_path / "recording.tsrec"
    fill_disk(monkeypatch, 600)  # the header, then a few rows of 2 × 8 bytes
    w = RecordingWriter(path, {"skill": "x"}, ["t", "a"], flush_every=4)

    def write_rows() -> None:
        for i in range(1000):
            w.row[:] = (i * 1e-3, i)
            w.commit()

    with pytest.raises(RecordingWriteError, match=f"cannot write the recording: {NO_SPACE}"):
        write_rows()
    assert w.error is not None and w.error.path == path
    w.close()
    w.close()
    kept = read_recording(path).column("a")
    assert len(kept) == w.rows_kept and 0 < w.rows_kept < 1000 and w.rows_written <= w.rows_kept
    np.testing.assert_array_equal(kept, np.arange(w.rows_kept))


def test_a_recording_removed_while_written_ends_the_writer(tmp_path: Path) -> None:
    from tactile_dsl.recording import RecordingWriteError

    path = tmp_path / "run" / "recording.tsrec"
    path.parent.mkdir()
    w = RecordingWriter(path, {"skill": "x"}, ["t"], flush_every=2)
    w.commit()
    w.commit()  # flushed
    shutil.rmtree(path.parent)
    w.commit()
    with pytest.raises(RecordingWriteError, match="the file was removed while the run wrote it"):
        w.commit()  # the next flush finds it unlinked
    w.close()
    assert w.rows_kept == 0
