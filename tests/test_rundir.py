"""One run per output directory: a second run while the first writes is refused naming its
PID; an earlier, finished run is moved aside whole; the directory never mixes two runs."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tactile_dsl.errors import TskillError
from tactile_dsl.recording_reader import read_recording
from tactile_dsl.rundir import RunDirectory

from .conftest import ROOT


def test_a_second_run_while_the_first_writes_is_refused_with_its_pid(tmp_path: Path) -> None:
    out = tmp_path / "run"
    held = rf"another tskill run \(PID {os.getpid()}\)"
    with RunDirectory(out), pytest.raises(TskillError, match=held):
        RunDirectory(out).__enter__()
    with RunDirectory(out):  # released when the first ended
        pass


def test_an_earlier_run_is_moved_aside_whole_and_other_files_stay(tmp_path: Path) -> None:
    out = tmp_path / "run"
    out.mkdir()
    for name in ("recording.tsrec", "summary.json", "plot.svg"):
        (out / name).write_text(f"first {name}")
    (out / "notes.txt").write_text("mine")
    with RunDirectory(out):
        assert not (out / "plot.svg").exists() and not (out / "summary.json").exists()
        (out / "recording.tsrec").write_text("second")
        (out / "plot.png").write_text("second plot")
    previous = tmp_path / "run.previous"
    assert {p.name for p in previous.iterdir()} == {"recording.tsrec", "summary.json", "plot.svg"}
    assert (previous / "recording.tsrec").read_text() == "first recording.tsrec"
    assert (out / "notes.txt").read_text() == "mine"
    with RunDirectory(out):  # the run before the previous one is dropped, not mixed in
        pass
    assert {p.name for p in previous.iterdir()} == {"recording.tsrec", "plot.png"}
    assert (previous / "recording.tsrec").read_text() == "second"


def test_two_runs_into_one_out_at_once_leave_one_whole_recording(tmp_path: Path) -> None:
    """Two `tskill run` started together into one --out: one runs, the other is refused before
    it writes anything, and the recording is the first run's, whole."""
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "tactile_dsl.cli", "run", "skills/cut.yaml", "--out", str(out)]
    first = subprocess.Popen(
        cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    deadline = time.monotonic() + 120
    while not (out / "recording.tsrec").exists() and time.monotonic() < deadline:
        time.sleep(0.05)  # the first holds the directory from before its recording starts
    second = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=False)
    assert second.returncode == 1, second.stderr
    assert f"another tskill run (PID {first.pid})" in second.stderr
    assert "Traceback" not in second.stderr
    _, err = first.communicate(timeout=300)
    assert first.returncode == 0, err
    summary = json.loads((out / "summary.json").read_text())
    rows = read_recording(out).column("t")
    assert len(rows) == round(summary["sim_time_s"] * 1000)
    assert (rows[1:] > rows[:-1]).all()  # one run's rows, in order
    assert not (tmp_path / "run.previous").exists()


def test_the_current_directory_and_a_dotted_path_have_a_previous_beside_them(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    run = tmp_path / "run"
    run.mkdir()
    (run / "summary.json").write_text("{}")
    monkeypatch.chdir(run)
    with RunDirectory(Path(".")):
        pass
    assert (tmp_path / "run.previous" / "summary.json").exists()
    (run / "summary.json").write_text("{}")
    with RunDirectory(run / "x" / ".."):
        pass
    assert not (run / "x").exists() or not list((run / "x").iterdir())
    assert (tmp_path / "run.previous" / "summary.json").read_text() == "{}"
