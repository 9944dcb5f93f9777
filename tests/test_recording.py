"""The streaming recording: readable while written and after either process is killed; a
failed write kept to its complete chunks and reported once."""

from __future__ import annotations

import errno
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

from tactile_dsl import recording_writer
from tactile_dsl.errors import TskillError
from tactile_dsl.recording import CSV_COLUMNS, RecordingWriteError, RecordingWriter
from tactile_dsl.recording_codec import ChunkCodec, decode_chunks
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
    raw = rec.path.read_bytes()
    last = raw.rindex(b"tsrc")
    with open(tmp_path / "recording.tsrec", "ab") as f:  # a chunk of 3 rows, cut short
        f.write(ChunkCodec(rec.header["storage"]).encode(rows[:3], 1000)[:40])
    torn = read_recording(tmp_path)
    np.testing.assert_array_equal(torn.data[:, 0], rows[:, 0])
    (d,) = torn.damage
    assert d.row == 1000 and d.rows == 3 and "a write cut short" in d.message, d.message
    assert f"from byte {len(raw)})" in d.message and last > 0


def test_adjacent_damaged_chunks_count_every_row_lost(tmp_path: Path) -> None:
    """Rows keep their numbers as written (each chunk's head numbers its first row): the rows
    lost between two chunks that read are counted exactly, and the damage names the first."""
    path = tmp_path / "recording.tsrec"
    w = RecordingWriter(path, {}, ["t", "primitive"], flush_every=100)
    for i in range(1000):
        w.row[:] = (i * 1e-3, 0 if i != 750 else 0.5)  # row 750: not a primitive's index
        w.commit()
        if i % 100 == 99:
            _wait_for(lambda i=i: w.rows_written == i + 1, "the writer's chunk")
    w.close()
    raw = bytearray(path.read_bytes())
    chunks = [m for m in range(len(raw)) if raw[m : m + 4] == b"tsrc"]
    for k in (3, 4):
        raw[chunks[k] + 30] ^= 0xFF
    raw[chunks[5] + 8] ^= 0x01  # the sixth's row count: its checksum fails too
    path.write_bytes(bytes(raw))
    rec = read_recording(path, needs=["primitive"])
    kept = np.r_[np.arange(300), np.arange(600, 1000)]
    np.testing.assert_array_equal(rec.column("t"), np.delete(kept, 450) * 1e-3)
    lost, bad_index = rec.damage
    assert (lost.row, lost.rows) == (300, 300) and "checksum" in lost.message
    assert bad_index.row == 750 and "row 750" in bad_index.message  # its number as written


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


def test_a_chunked_body_of_chunk_heads_everywhere_is_one_damaged_span() -> None:
    """A body made of plausible chunk heads (each one's payload running over the next) is
    searched within its budget and reported as one span; a good chunk after it still reads."""
    codec = ChunkCodec(["f8"])
    head = b"tsrc" + (0).to_bytes(8, "little") + (1).to_bytes(4, "little")
    fake = b"".join(head + (4000).to_bytes(4, "little") + b"\x00" * 4 for _ in range(20000))
    good = codec.encode(np.array([[1.0], [2.0]]), 7)
    got = decode_chunks(codec, fake + good)
    np.testing.assert_array_equal(got.rows[:, 0], [1.0, 2.0])
    assert list(got.numbers) == [7, 8]
    (span,) = got.damage
    assert span.start == 0 and span.length == len(fake) and span.rows == 7 and not span.torn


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
    for i in range(64 * 7 + 30):
        w.row[0] = i * 1e-3
        w.commit()
    _wait_for(lambda: w.rows_written == 64 * 7, "the writer's chunks")  # seven of 64 rows
    time.sleep(0.05)  # 25 of its polls: it writes no chunk of fewer than 64 rows
    os.kill(w.pid, signal.SIGKILL)
    with pytest.raises(RecordingWriteError, match="its writer process ended unexpectedly"):
        w.close()
    assert w.rows_kept == 64 * 7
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


def test_a_signalling_nan_in_a_float32_column_codes(tmp_path: Path) -> None:
    """The cast of a signalling NaN warns (RuntimeWarning: invalid value), which the suite
    makes an error: the writer neither dies of it nor prints it."""
    snan = np.array([0x7FF0000000000001], dtype=np.int64).view(np.float64)[0]
    w = RecordingWriter(tmp_path / "recording.tsrec", {}, ["t", "vx"])
    for i in range(10):
        w.row[:] = (i * 1e-3, snan if i == 4 else 0.5)
        w.commit()
    w.close()
    vx = read_recording(tmp_path).column("vx")
    assert np.isnan(vx[4]) and np.all(np.delete(vx, 4) == 0.5)


def test_a_run_whose_standard_streams_are_closed_records(tmp_path: Path) -> None:
    """Started with stdin and stdout closed, the recording's files land on descriptors 0 and
    1: the writer, which puts /dev/null there, keeps its own copies above them."""
    path = tmp_path / "recording.tsrec"
    script = (
        "import os, sys; from pathlib import Path; "
        "from tactile_dsl.recording import RecordingWriter; "
        f"w = RecordingWriter(Path({str(path)!r}), {{}}, ['t']); "
        "[(w.row.__setitem__(0, i * 1e-3), w.commit()) for i in range(3000)]; "
        "w.close(); sys.stderr.write(str(w.rows_kept))"
    )
    done = subprocess.run(
        [sys.executable, "-c", script],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        check=False,
        preexec_fn=lambda: (os.close(0), os.close(1)),
    )
    assert done.returncode == 0 and done.stderr.strip().endswith("3000"), done.stderr
    np.testing.assert_array_equal(read_recording(path).column("t"), np.arange(3000) * 1e-3)


def test_misuse_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"flush_every must be 1\.\.32 for a ring of 64 rows"):
        RecordingWriter(tmp_path / "a.tsrec", {}, ["t"], flush_every=40, ring_rows=64)
    assert not (tmp_path / "a.tsrec").exists()
    w = RecordingWriter(tmp_path / "b.tsrec", {}, ["t"])
    w.close()
    with pytest.raises(ValueError, match="a row committed after the recording was closed"):
        w.commit()


def _cmdline(pid: int) -> str:
    """The process's command line, once it has one (empty while an exec is under way)."""
    path = Path(f"/proc/{pid}/cmdline")
    _wait_for(lambda: path.read_bytes() != b"", "the writer's command line")
    return path.read_bytes().replace(b"\0", b" ").decode()


@pytest.mark.skipif(not Path("/proc/self/cmdline").exists(), reason="needs /proc")
@pytest.mark.parametrize("memfd", [True, False])
def test_the_writer_is_a_fresh_interpreter_unless_no_memfd_can_be_sized(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, memfd: bool
) -> None:
    """A ring in a memfd gets a writer started afresh (it shares none of the run's memory);
    where the memfd cannot be sized (a file size limit), a forked one on an anonymous ring.
    Both write every row."""
    if not memfd:

        def refused(*args: object) -> None:
            raise OSError(errno.EFBIG, os.strerror(errno.EFBIG))

        monkeypatch.setattr(os, "ftruncate", refused)
    w = RecordingWriter(tmp_path / "recording.tsrec", {}, ["t", "vx"])
    assert ("tactile_dsl.recording_writer" in _cmdline(w.pid)) is memfd
    for i in range(2000):
        w.row[:] = (i * 1e-3, 0.25)
        w.commit()
    w.close()
    np.testing.assert_array_equal(read_recording(tmp_path).column("t"), np.arange(2000) * 1e-3)


@pytest.mark.parametrize("memfd", [True, False])
def test_a_run_can_wait_for_its_writer_to_serve_the_ring(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, memfd: bool
) -> None:
    """``wait_ready`` returns once the writer (started afresh, or forked) serves the ring, and
    raises at once for a writer that has ended before it served: a run waits for its writer's
    start before its first cycle (not through the first cycles), and a writer that cannot start
    stops the run before the robot moves."""
    if not memfd:

        def refused(*args: object) -> None:
            raise OSError(errno.EFBIG, os.strerror(errno.EFBIG))

        monkeypatch.setattr(os, "ftruncate", refused)
    w = RecordingWriter(tmp_path / "recording.tsrec", {}, ["t"])
    assert w.wait_ready(timeout_s=30.0)
    w.row[0] = 1.0
    w.commit()
    w.close()
    assert read_recording(tmp_path).column("t").tolist() == [1.0]
    if memfd:  # a writer that ends before it serves: no wait for the timeout
        monkeypatch.setattr(
            recording_writer, "writer_argv", lambda spec: [sys.executable, "-c", "pass"]
        )
        dead = RecordingWriter(tmp_path / "dead.tsrec", {}, ["t"])
        with pytest.raises(RecordingWriteError, match="ended unexpectedly"):  # not a timeout
            dead.wait_ready(timeout_s=30.0)
        dead.close()  # raised once: close only cleans up
