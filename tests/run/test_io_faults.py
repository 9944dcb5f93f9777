"""I/O faults after a run starts are user errors with the result kept (issue 12, item 4).

Each fault ends `tskill run` with exit 1 and a message naming the path and what failed, never
a traceback: a full disk (in-process, :mod:`tests.faults`; and the kernel's own EFBIG under a
file size limit, in a subprocess), an --out that takes no files, a run file's name taken by a
directory, the directory removed mid-run. What was written before the fault is kept: the
recording's flushed rows read back, the summary is in summary.json or, where it cannot go, in
the message as JSON; the run stops through the loop's clean stop (the Franka path: the motion
finished).
"""

from __future__ import annotations

import errno
import json
import os
import re
import resource
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from tactile_dsl.cli.app import app
from typer.testing import CliRunner, Result

from tactile_dsl.errors import TskillError
from tactile_dsl.recording_reader import read_recording

from ..conftest import ROOT
from ..faults import NO_SPACE, fill_disk, rows_kept, summary_in
from .standin import started_controls

CUT = str(ROOT / "skills" / "cut.yaml")
UNSCREW = str(ROOT / "skills" / "unscrew.yaml")
ROOM = 50_000  # [bytes] for the recording: about 0.5 s of rows


def _run(out: Path, *args: str) -> Result:
    return CliRunner().invoke(app, ["run", CUT, "--out", str(out), *args])


def _at(monkeypatch: pytest.MonkeyPatch, t_s: float, action: Callable[[], None]) -> None:
    """Do ``action`` once, from `tskill run`'s progress report, when the run reaches ``t_s``."""
    from tactile_dsl.cli import live

    real = live.LiveProgress.update
    done: list[float] = []

    def update(self: live.LiveProgress, p: object) -> None:
        if not done and getattr(p, "t", 0.0) >= t_s:
            done.append(t_s)
            action()
        real(self, p)  # type: ignore[arg-type]

    monkeypatch.setattr(live.LiveProgress, "update", update)


def _assert_clean(r: Result) -> None:
    assert r.exit_code == 1, r.output
    assert "Traceback" not in r.output and "internal error" not in r.output


def _assert_rows_read_back(out: Path, n: int) -> None:
    t = read_recording(out).column("t")
    assert len(t) == n
    np.testing.assert_allclose(t, np.arange(n) / 1000.0)


def test_a_full_disk_stops_the_run_cleanly_and_the_summary_says_why(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "run"
    fill_disk(monkeypatch, ROOM)
    r = _run(out)
    _assert_clean(r)
    rec = out / "recording.tsrec"
    assert f"{rec}: cannot write the recording: {NO_SPACE}; the run was stopped at t = " in r.output
    assert "the robot is stopped" in r.output
    assert f"the summary is in {out / 'summary.json'}" in r.output
    s = json.loads((out / "summary.json").read_text())
    assert (
        s["success"] is False and NO_SPACE in s["reason"] and "the run was stopped" in s["reason"]
    )
    # stopped once the writer (its own process, a moment to start) reported the full disk: after
    # the rows kept, long before the cut's 20 s
    assert s["phases"][-1]["outcome"] == "aborted" and s["sim_time_s"] < 10.0
    assert rows_kept(r.output) <= round(s["sim_time_s"] * 1000)
    _assert_rows_read_back(out, rows_kept(r.output))  # every row flushed before it, whole
    assert not (out / "plot.png").exists()  # not drawn from a recording cut short


def test_a_disk_too_full_for_the_summary_gives_it_as_json(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "run"
    fill_disk(monkeypatch, ROOM, whole_files_room=0)
    r = _run(out)
    _assert_clean(r)
    assert f"cannot write the recording: {NO_SPACE}; the run was stopped" in r.output
    assert f"{out / 'summary.json'}: cannot write the summary: {NO_SPACE}" in r.output
    s = summary_in(r.output)
    assert s["skill"] == "cut" and s["success"] is False and NO_SPACE in s["reason"]
    assert sorted(p.name for p in out.iterdir()) == [".tskill.lock", "recording.tsrec"]  # no torn
    _assert_rows_read_back(out, rows_kept(r.output))


def test_a_file_size_limit_stops_the_run_on_the_kernels_own_error(tmp_path: Path) -> None:
    """RLIMIT_FSIZE (``ulimit -f``) in a child: its writes past the limit fail with EFBIG
    (Python ignores SIGXFSZ), a real OSError from the kernel."""
    out = tmp_path / "run"
    limit = 300_000  # [bytes]

    def limit_files() -> None:
        resource.setrlimit(
            resource.RLIMIT_FSIZE, (limit, resource.getrlimit(resource.RLIMIT_FSIZE)[1])
        )

    p = subprocess.run(
        [sys.executable, "-m", "tactile_dsl.cli", "run", CUT, "--out", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        preexec_fn=limit_files,
        timeout=600,
        check=False,
    )
    assert p.returncode == 1, p.stderr
    assert "Traceback" not in p.stderr
    big = os.strerror(27)  # EFBIG: 'File too large'
    assert f"{out / 'recording.tsrec'}: cannot write the recording: {big}" in p.stderr
    assert "the robot is stopped" in p.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["success"] is False and big in s["reason"]
    _assert_rows_read_back(out, rows_kept(p.stderr))
    assert (out / "recording.tsrec").stat().st_size <= limit


def test_the_out_directory_removed_mid_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "run"
    _at(monkeypatch, 0.5, lambda: shutil.rmtree(out))
    r = _run(out)
    _assert_clean(r)
    removed = f"{out / 'recording.tsrec'}: cannot write the recording: the file was removed"
    assert removed in r.output
    # at the writer's next chunk after the removal: soon after 0.5 s, later by the writer's own
    # start where it had not yet begun (its own process)
    assert re.search(r"the run was stopped at t = (0\.[5-9]|[12]\.\d)\d\d s", r.output)
    assert "the robot is stopped; the recording keeps no rows" in r.output
    assert f"{out / 'summary.json'}: cannot write the summary: No such file" in r.output
    s = summary_in(r.output)
    assert s["success"] is False and "the file was removed" in s["reason"]
    assert not out.exists()  # not made again behind the user's back


def test_a_summary_name_taken_mid_run_gives_the_summary_as_json(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "run"
    _at(monkeypatch, 0.5, lambda: (out / "summary.json").mkdir())
    r = _run(out)
    _assert_clean(r)
    assert f"{out / 'summary.json'}: cannot write the summary: Is a directory" in r.output
    s = summary_in(r.output)
    assert s["success"] is True  # the run itself went to its end
    _assert_rows_read_back(out, round(s["sim_time_s"] * 1000))
    assert (out / "plot.png").stat().st_size > 10_000  # the plot comes after, and is drawn


def test_a_plot_that_cannot_be_written_keeps_the_summary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "run"
    _at(monkeypatch, 0.5, lambda: (out / "plot.png").mkdir())
    r = _run(out)
    _assert_clean(r)
    assert f"{out / 'plot.png'}: cannot write the plot: Is a directory" in r.output
    assert f"redraw it with tskill plot {out}" in r.output
    s = json.loads((out / "summary.json").read_text())
    assert s["success"] is True
    _assert_rows_read_back(out, round(s["sim_time_s"] * 1000))


@pytest.mark.parametrize("name", ["summary.json", "recording.tsrec"])
def test_a_run_files_name_taken_by_a_directory_is_refused_before_the_run(
    tmp_path: Path, name: str
) -> None:
    out = tmp_path / "run"
    (out / name).mkdir(parents=True)
    other = "recording.tsrec" if name == "summary.json" else "summary.json"
    (out / other).write_text("an earlier run's")
    r = _run(out)
    _assert_clean(r)
    assert f"{out / name}: is a directory, where the run writes its " in r.output
    assert "remove it or give another --out" in r.output
    assert (out / other).read_text() == "an earlier run's"  # nothing moved aside, nothing run
    assert not (tmp_path / "run.previous").exists()


def test_an_out_path_through_a_file_is_refused_before_the_run(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("")
    r = _run(tmp_path / "file" / "run")
    _assert_clean(r)
    assert f"{tmp_path / 'file' / 'run'}: cannot create the run directory: Not a directory" in (
        r.output
    )
    r = _run(tmp_path / "file")
    _assert_clean(r)
    assert f"{tmp_path / 'file'}: is not a directory; give a run directory" in r.output


def test_a_read_only_out_directory_is_refused_before_the_run(tmp_path: Path) -> None:
    """Permission bits (0o555), where they stop this user's writes (not root's: see the
    read-only mount below)."""
    ro = tmp_path / "ro"
    ro.mkdir()
    (ro / ".tskill.lock").write_text("")  # an earlier run's: opening it would still succeed
    ro.chmod(0o555)
    try:
        if os.access(ro, os.W_OK):
            pytest.skip("permission bits do not stop this user's writes (root)")
        r = _run(ro)
        _assert_clean(r)
        assert f"{ro}: cannot write into this directory: Permission denied" in r.output
        assert not (ro / "recording.tsrec").exists()
    finally:
        ro.chmod(0o755)


def _in_mount_namespace(script: str) -> subprocess.CompletedProcess[str]:
    """``script`` (sh) as root in a mount namespace of its own, where it may mount a small
    tmpfs or a read-only bind (gone with the namespace); skipped where that is not allowed."""
    if os.geteuid() != 0 or shutil.which("unshare") is None:
        pytest.skip("needs root and unshare(1) to mount a file system of the test's own")
    probe = subprocess.run(
        ["unshare", "-m", "--propagation", "private", "true"], capture_output=True, check=False
    )
    if probe.returncode != 0:
        pytest.skip("mount namespaces are not allowed here")
    return subprocess.run(
        ["unshare", "-m", "--propagation", "private", "sh", "-ec", script],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )


def test_a_real_full_disk(tmp_path: Path) -> None:
    """A 256 KiB tmpfs as the disk: the kernel's ENOSPC, for the recording and the summary."""
    disk, kept = tmp_path / "disk", tmp_path / "kept"
    disk.mkdir()
    tskill = f"{sys.executable} -m tactile_dsl.cli"
    p = _in_mount_namespace(
        f"mount -t tmpfs -o size=256k tmpfs {disk}\n"
        f"rc=0; {tskill} run {CUT} --out {disk}/run || rc=$?\n"
        f"cp -r {disk}/run {kept}; exit $rc"
    )
    assert p.returncode == 1, p.stderr
    assert "Traceback" not in p.stderr
    assert f"{disk}/run/recording.tsrec: cannot write the recording: {NO_SPACE}" in p.stderr
    assert "the run was stopped at t = " in p.stderr and "the robot is stopped" in p.stderr
    if (kept / "summary.json").exists():  # (it fitted in what the recording left)
        s = json.loads((kept / "summary.json").read_text())
    else:
        assert f"{disk}/run/summary.json: cannot write the summary: {NO_SPACE}" in p.stderr
        s = summary_in(p.stderr)
    assert s["success"] is False and NO_SPACE in s["reason"]
    _assert_rows_read_back(kept, rows_kept(p.stderr))


def test_a_read_only_mount_as_the_out_directory(tmp_path: Path) -> None:
    """A read-only bind mount (EROFS, which stops root too), before anything runs."""
    ro = tmp_path / "ro"
    ro.mkdir()
    (ro / ".tskill.lock").write_text("")
    tskill = f"{sys.executable} -m tactile_dsl.cli"
    p = _in_mount_namespace(
        f"mount --bind {ro} {ro}; mount -o remount,bind,ro {ro}\n{tskill} run {CUT} --out {ro}"
    )
    assert p.returncode == 1, p.stderr
    assert "Traceback" not in p.stderr
    assert f"{ro}: cannot write into this directory: Read-only file system" in p.stderr
    assert sorted(q.name for q in ro.iterdir()) == [".tskill.lock"]


# -- the Franka path (the pylibfranka stand-in)


def _franka_backend(address: str, monkeypatch: pytest.MonkeyPatch) -> tuple[object, list[object]]:
    """The unscrew skill's stand-in robot at ``address``, and its torque controls as started."""
    from tactile_dsl.backends import franka_standin
    from tactile_dsl.backends.franka_backend import FrankaBackend
    from tactile_dsl.language.compiler import load_skill
    from tactile_dsl.robot.panda import build_pinocchio
    from tactile_dsl.sim.scenes import build_scene

    skill = load_skill(UNSCREW)
    scene = build_scene("unscrew", skill.tool)
    franka_standin.serve(address, scene, build_pinocchio(skill.tool))
    controls = started_controls(monkeypatch)
    backend = FrankaBackend(
        address,
        skill.tool,
        franka=franka_standin,  # type: ignore[arg-type]
        task_position=scene.perceived_position,
        task_quaternion=scene.task_quaternion,
        metrics={},
    )
    return (skill, backend), controls


def test_a_full_disk_on_the_franka_path_finishes_the_motion(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from tactile_dsl.run import RunOptions, run_on_backend
    from tactile_dsl.run.outputs import RunOutputError

    (skill, backend), controls = _franka_backend("sim-full-disk", monkeypatch)
    out = tmp_path / "run"
    fill_disk(monkeypatch, ROOM)
    with pytest.raises(RunOutputError) as caught:
        run_on_backend(UNSCREW, skill, backend, RunOptions(out_dir=out))  # type: ignore[arg-type]
    message = str(caught.value)
    assert f"cannot write the recording: {NO_SPACE}; the run was stopped at t = " in message
    assert "the robot is stopped" in message
    assert controls and controls[0]._finished  # type: ignore[attr-defined]  # motion_finished
    s = json.loads((out / "summary.json").read_text())
    assert s["backend"] == "franka" and s["success"] is False and NO_SPACE in s["reason"]
    assert caught.value.summary.reason == s["reason"]
    _assert_rows_read_back(out, rows_kept(message))


def test_the_out_directory_is_checked_before_the_robot_is_connected(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from tactile_dsl.backends.franka_backend import FrankaBackend
    from tactile_dsl.run import RunOptions, run_on_backend

    (skill, backend), _ = _franka_backend("sim-no-out", monkeypatch)

    def connect(self: FrankaBackend) -> None:
        raise AssertionError("the robot was connected before the run directory was checked")

    monkeypatch.setattr(FrankaBackend, "connect", connect)
    (tmp_path / "file").write_text("")
    with pytest.raises(TskillError, match="Not a directory"):
        run_on_backend(
            UNSCREW,
            skill,  # type: ignore[arg-type]
            backend,  # type: ignore[arg-type]
            RunOptions(out_dir=tmp_path / "file" / "run"),
        )


def test_a_recording_that_cannot_be_started_leaves_the_robot_unmoved(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "run"
    fill_disk(monkeypatch, 100)  # not even the header
    r = _run(out)
    _assert_clean(r)
    assert f"{out / 'recording.tsrec'}: cannot write the recording: {NO_SPACE}" in r.output
    assert "the run did not start: the robot did not move" in r.output
    assert not (out / "summary.json").exists()


def test_other_io_of_the_loop_that_fails_stops_the_run_cleanly(tmp_path: Path) -> None:
    """The progress report's terminal gone (EPIPE): a clean stop, the recording and summary
    kept."""
    from tactile_dsl.run import RunOptions, RunOutputError, run_skill

    def progress(p: object) -> None:
        if getattr(p, "t", 0.0) >= 0.3:
            raise BrokenPipeError(errno.EPIPE, os.strerror(errno.EPIPE))

    out = tmp_path / "run"
    with pytest.raises(RunOutputError) as caught:
        run_skill(CUT, RunOptions(out_dir=out), progress)
    message = str(caught.value)
    assert re.search(r"the run's I/O failed: Broken pipe; the run was stopped at t = 0\.3", message)
    s = json.loads((out / "summary.json").read_text())
    assert s["success"] is False and "Broken pipe" in s["reason"]
    _assert_rows_read_back(out, round(s["sim_time_s"] * 1000))
