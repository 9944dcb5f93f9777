"""I/O faults of `tskill record` and `tskill teach` (issue 12, item 4): exit 1 and a message
naming the path and what failed, never a traceback; what was written before is kept (the
recording's rows and the summary of a demonstration stopped by a full disk; an earlier skill
file, whole, when the new one cannot be written); an output that cannot be written is found
before the teaching, not after it."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from tactile_dsl.cli.app import app
from typer.testing import CliRunner, Result

from tactile_dsl.recording_reader import read_recording
from tactile_dsl.teach.record import record

from ..conftest import ROOT
from ..faults import NO_SPACE, fill_disk, rows_kept

DEMOS = ROOT / "demos"


def _short_operator(tmp: Path) -> Path:
    """The unscrew operator with one stroke (a few seconds of demonstration)."""
    op = tmp / "op.yaml"
    op.write_text(
        (DEMOS / "unscrew.operator.yaml")
        .read_text(encoding="utf-8")
        .replace("  - repeat: 10\n", "  - repeat: 1\n"),
        encoding="utf-8",
    )
    return op


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("demo")
    out = tmp / "rec"
    record(_short_operator(tmp), out)
    return out


def _assert_clean(r: Result) -> None:
    assert r.exit_code == 1, r.output
    assert "Traceback" not in r.output and "internal error" not in r.output


def test_record_on_a_full_disk_stops_and_keeps_its_summary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "rec"
    fill_disk(monkeypatch, 200_000)
    r = CliRunner().invoke(
        app,
        ["record", "--scene", "unscrew", "--operator", str(_short_operator(tmp_path))]
        + ["--out", str(out)],
    )
    _assert_clean(r)
    assert f"{out / 'recording.tsrec'}: cannot write the recording: {NO_SPACE}" in r.output
    assert "the run was stopped at t = " in r.output and "the robot is stopped" in r.output
    s = json.loads((out / "summary.json").read_text())
    assert s["completed"] is False and NO_SPACE in s["reason"]
    t = read_recording(out).column("t")
    n = rows_kept(r.output)
    assert len(t) == n and n > 0
    np.testing.assert_allclose(t, np.arange(n) / 1000.0)


def _no_teaching(*args: Any, **kwargs: Any) -> Any:
    raise AssertionError("taught before the output was checked")


def test_teach_checks_its_outputs_before_teaching(
    demo: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from tactile_dsl.teach import taught_file

    monkeypatch.setattr(taught_file, "teach", _no_teaching)
    (tmp_path / "file").write_text("")
    through_file = tmp_path / "file" / "x.yaml"
    r = CliRunner().invoke(app, ["teach", str(demo), "-o", str(through_file)])
    _assert_clean(r)
    assert f"{tmp_path / 'file'}: is not a directory" in r.output
    (tmp_path / "dir.yaml").mkdir()
    r = CliRunner().invoke(app, ["teach", str(demo), "-o", str(tmp_path / "dir.yaml"), "--force"])
    _assert_clean(r)
    assert f"{tmp_path / 'dir.yaml'}: is a directory" in r.output
    skill = tmp_path / "x.yaml"
    r = CliRunner().invoke(
        app, ["teach", str(demo), "-o", str(skill), "--report", str(tmp_path / "file" / "rep")]
    )
    _assert_clean(r)
    assert f"{tmp_path / 'file' / 'rep'}: cannot write into this directory: Not a directory" in (
        r.output
    )
    assert not skill.exists()


def test_teach_on_a_full_disk_leaves_the_earlier_skill_whole(
    demo: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    skill = tmp_path / "x.yaml"
    skill.write_text("# an earlier skill\n")
    fill_disk(monkeypatch, 0, whole_files_room=100)
    r = CliRunner().invoke(app, ["teach", str(demo), "-o", str(skill), "--force"])
    _assert_clean(r)
    assert f"{skill}: cannot write the skill file: {NO_SPACE}" in r.output
    assert skill.read_text() == "# an earlier skill\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.yaml"]  # no torn temporary file


def test_a_report_that_cannot_be_written_says_the_skill_was(demo: Path, tmp_path: Path) -> None:
    skill, report = tmp_path / "x.yaml", tmp_path / "report"
    (report / "report.png").mkdir(parents=True)
    r = CliRunner().invoke(app, ["teach", str(demo), "-o", str(skill), "--report", str(report)])
    _assert_clean(r)
    assert f"{report / 'report.png'}: cannot write the report's plot: Is a directory" in r.output
    assert f"(the skill file {skill} was written)" in r.output
    assert skill.read_text().startswith("#") and (report / "report.json").exists()


def test_a_report_written_whole(demo: Path, tmp_path: Path) -> None:
    skill, report = tmp_path / "x.yaml", tmp_path / "report"
    r = CliRunner().invoke(app, ["teach", str(demo), "-o", str(skill), "--report", str(report)])
    assert r.exit_code == 0, r.output
    assert json.loads((report / "report.json").read_text())["primitives"]
    assert (report / "report.png").read_bytes().startswith(b"\x89PNG")
    assert sorted(p.name for p in report.iterdir()) == ["report.json", "report.png"]
