"""The streaming recording: readable while written and after either process is killed; a
failed write kept to its complete chunks and reported once."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from tactile_dsl.cli.app import app
from typer.testing import CliRunner

from tactile_dsl.errors import TskillError
from tactile_dsl.recording import CSV_COLUMNS, RecordingWriteError, RecordingWriter
from tactile_dsl.recording_reader import read_recording

from .conftest import ROOT


def _wait_for(cond: Callable[[], bool], what: str, timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond():
        assert time.monotonic() < deadline, f"{what}: not within {timeout_s} s"
        time.sleep(0.005)


def test_rows_round_trip_and_a_torn_chunk_is_ignored(tmp_path: Path) -> None:
    """The exported columns read back bit for bit, the others to float32's 2⁻²⁴; a chunk cut
    short at the end is ignored with a warning."""
    cols = ["t", "x", "vx", "tau1"]  # t, x exported (exact); vx, tau1 stored in float32
    w = RecordingWriter(tmp_path / "recording.tsrec", {"skill": "x"}, cols, flush_every=3)
    rng = np.random.default_rng(1)
    rows = rng.normal(size=(1000, 4)) * [1, 0.1, 0.5, 80]
    rows[:, 0] = np.arange(1000) * 1e-3
    rows[5, 2], rows[6, 3] = np.nan, np.inf  # every bit pattern codes: NaN, infinities
    for r in rows:
        w.row[:] = r
        w.commit()
    w.close()
    assert w.rows_kept == 1000
    rec = read_recording(tmp_path)
    assert rec.damage == ()
    np.testing.assert_array_equal(rec.data[:, :2], rows[:, :2])
    np.testing.assert_allclose(rec.data[:, 2:], rows[:, 2:], rtol=2**-24, atol=0)
    assert rec.header["storage"] == ["f8", "f8", "f4", "f4"]
    with open(tmp_path / "recording.tsrec", "ab") as f:
        f.write(rec.path.read_bytes()[-40:])  # the start of a chunk's copy: a torn last chunk
    torn = read_recording(tmp_path)
    np.testing.assert_array_equal(torn.data[:, 0], rows[:, 0])
    (d,) = torn.damage
    assert d.row == 1000 and "a write cut short" in d.message and "ignored" in d.message


def test_a_damaged_chunk_costs_its_rows_only(tmp_path: Path) -> None:
    w = RecordingWriter(tmp_path / "recording.tsrec", {}, ["t"], flush_every=100)
    for i in range(1000):
        w.row[0] = i * 1e-3
        w.commit()
        if i % 100 == 99:  # one chunk each 100 rows
            _wait_for(lambda i=i: w.rows_written == i + 1, "the writer's chunk")
    w.close()
    path = tmp_path / "recording.tsrec"
    raw = bytearray(path.read_bytes())
    chunks = [m for m in range(len(raw)) if raw[m : m + 4] == b"tsrc"]
    assert len(chunks) == 10
    raw[chunks[3] + 20] ^= 0xFF  # a bit flipped inside the fourth chunk's payload
    path.write_bytes(bytes(raw))
    rec = read_recording(tmp_path)
    np.testing.assert_array_equal(
        rec.column("t"), np.r_[np.arange(300), np.arange(400, 1000)] * 1e-3
    )
    (d,) = rec.damage
    assert d.row == 300 and d.rows == 100 and "checksum" in d.message


def test_format_1_still_reads(tmp_path: Path) -> None:
    rows = np.c_[np.arange(10) * 1e-3, np.arange(10.0)]
    head = {"format": "tskill-recording/1", "columns": ["t", "a"]}
    (tmp_path / "recording.tsrec").write_bytes(
        json.dumps(head).encode() + b"\n" + rows.astype("<f8").tobytes() + b"\x00" * 5
    )
    rec = read_recording(tmp_path)
    np.testing.assert_array_equal(rec.data, rows)
    (d,) = rec.damage
    assert "partial row" in d.message


def test_the_writer_killed_loses_only_the_rows_not_yet_a_chunk(tmp_path: Path) -> None:
    """A SIGKILL of the writer (of both processes: the run's rows die with it) loses only the
    rows pending when it died: fewer than ``flush_every``, once it has looked at the ring."""
    path = tmp_path / "recording.tsrec"
    w = RecordingWriter(path, {}, ["t"], flush_every=64)
    for i in range(64 * 7 + 63):
        w.row[0] = i * 1e-3
        w.commit()
        if i == 64 * 7 + 5:  # all that is pending is written, as one chunk or more
            _wait_for(lambda: w.rows_written == 64 * 7 + 6, "the writer's chunks")
    time.sleep(0.05)  # ten of its polls: it writes no chunk of fewer than 64 rows
    os.kill(w.pid, signal.SIGKILL)
    with pytest.raises(RecordingWriteError, match="its writer process ended unexpectedly"):
        w.close()
    assert w.rows_kept == 64 * 7 + 6
    np.testing.assert_array_equal(read_recording(path).column("t"), np.arange(w.rows_kept) * 1e-3)


def test_the_run_killed_loses_nothing(tmp_path: Path) -> None:
    """A SIGKILL of the run's process: its writer writes every row it had committed."""
    path = tmp_path / "recording.tsrec"
    script = (
        "import sys, time; from pathlib import Path; "
        "from tactile_dsl.recording import RecordingWriter; "
        f"w = RecordingWriter(Path({str(path)!r}), {{}}, ['t']); "
        "[(w.row.__setitem__(0, i * 1e-3), w.commit()) for i in range(1234)]; "
        "print(w.pid, flush=True); time.sleep(600)"
    )
    with subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, cwd=ROOT) as proc:
        assert proc.stdout is not None
        writer = int(proc.stdout.readline())
        proc.kill()

    def gone() -> bool:
        try:
            os.kill(writer, 0)
        except ProcessLookupError:
            return True
        return False

    _wait_for(gone, "the writer's end after the run's")
    np.testing.assert_array_equal(read_recording(path).column("t"), np.arange(1234) * 1e-3)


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
            if rec_path.exists() and rec_path.stat().st_size > 3000 * 41 * 8 / 3:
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
    """A full disk part-way through a chunk: the rows before it read back whole, the writer
    raises once (at a commit once the writer has reported it), names the file, and writes
    nothing after (its close does not raise again)."""
    from .faults import NO_SPACE, fill_disk

    path = tmp_path / "recording.tsrec"
    fill_disk(monkeypatch, 600)  # the header, then a few chunks of 4 rows
    w = RecordingWriter(path, {"skill": "x"}, ["t", "a"], flush_every=4)

    def write_rows() -> None:
        for i in range(100000):
            w.row[:] = (i * 1e-3, i)
            w.commit()
            if i == 3:  # the writer started: then a chunk of a few rows each poll
                _wait_for(lambda: w.rows_written == 4, "the first chunk")
            time.sleep(5e-4)

    with pytest.raises(RecordingWriteError, match=f"cannot write the recording: {NO_SPACE}"):
        write_rows()
    assert w.error is not None and w.error.path == path
    w.commit()  # nothing after the failure, and no second raise
    w.close()
    w.close()
    rec = read_recording(path)
    kept = rec.column("a")
    assert len(kept) == w.rows_kept and 0 < w.rows_kept < w.rows_committed
    np.testing.assert_array_equal(kept, np.arange(w.rows_kept))
    assert path.stat().st_size <= 600


def test_a_recording_removed_while_written_ends_the_writer(tmp_path: Path) -> None:
    path = tmp_path / "run" / "recording.tsrec"
    path.parent.mkdir()
    w = RecordingWriter(path, {"skill": "x"}, ["t"], flush_every=2)
    w.commit()
    w.commit()
    _wait_for(lambda: w.rows_written == 2, "the first chunk")
    shutil.rmtree(path.parent)
    w.commit()
    w.commit()  # the next chunk's write finds the file unlinked
    with pytest.raises(RecordingWriteError, match="the file was removed while the run wrote it"):
        w.close()
    w.close()
    assert w.rows_kept == 0  # the removed file's rows: nothing of it is left to read


def test_a_full_ring_waits_for_the_writer_and_loses_nothing(tmp_path: Path) -> None:
    w = RecordingWriter(tmp_path / "recording.tsrec", {}, ["t"], flush_every=8, ring_rows=64)
    for i in range(5000):  # far faster than the writer polls: the ring fills, commits wait
        w.row[0] = i * 1e-3
        w.commit()
    w.close()
    assert w.rows_kept == 5000
    np.testing.assert_array_equal(read_recording(tmp_path).column("t"), np.arange(5000) * 1e-3)


def test_a_stalled_writer_ends_the_recording_after_a_bounded_wait(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from tactile_dsl import recording

    monkeypatch.setattr(recording, "STALL_S", 0.2)
    w = RecordingWriter(tmp_path / "recording.tsrec", {}, ["t"], flush_every=8, ring_rows=64)
    for i in range(16):
        w.row[0] = i * 1e-3
        w.commit()
    _wait_for(lambda: w.rows_written == 16, "the first rows")
    os.kill(w.pid, signal.SIGSTOP)  # a disk that hangs: the writer takes no more rows

    def commit_rows() -> None:
        for i in range(16, 1000):
            w.row[0] = i * 1e-3
            w.commit()

    try:
        with pytest.raises(RecordingWriteError, match=r"its writer fell 64 rows behind for 0\.2 s"):
            commit_rows()
    finally:
        os.kill(w.pid, signal.SIGCONT)
    w.close()  # raised once: the close does not raise again
    t = read_recording(tmp_path).column("t")
    assert len(t) == w.rows_kept >= 16
    np.testing.assert_array_equal(t, np.arange(len(t)) * 1e-3)
