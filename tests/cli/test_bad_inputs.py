"""The inputs a tester found giving internal errors, hangs or unbounded allocations, through the
command line as a user gives them: each is a clear message naming the file (and, for a value,
its line and field) with exit 1 (2 for a command-line option typer refuses), never exit 70 or a
traceback, and a warning where a value is legal but doubtful."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import pytest
from tactile_dsl.cli.app import app
from typer.testing import CliRunner

from tactile_dsl.language.source import MAX_SKILL_FILE_BYTES

from ..conftest import ROOT

UNSCREW = ROOT / "skills" / "unscrew.yaml"
runner = CliRunner()


def _edited(tmp_path: Path, old: str, new: str) -> Path:
    text = UNSCREW.read_text(encoding="utf-8")
    assert old in text, old
    f = tmp_path / "skill.yaml"
    f.write_text(text.replace(old, new, 1), encoding="utf-8")
    return f


def _clean(output: str) -> None:
    assert "Traceback" not in output and "internal error" not in output, output


VALUES = [
    ("timeout: 200.0", "timeout: 1.0e+7", "skill.yaml:120:12: limits.timeout: must lie in"),
    ("timeout: 200.0", "timeout: 1.0e+308", "limits.timeout: must lie in (0, 3600] s"),
    ("duration: 5.0", "duration: 30000", "primitives.1.motion.duration: must lie in"),
    ("duration: 5.0", "duration: 1.0e+308", "got 1e+308"),
    ("tip: [0.0, 0.0, 0.16]", "tip: [0.0, 0.0, 3.4e+38]", "tool.tip: element 2: must lie in"),
    ("ratio: 1.0", "ratio: 100", "gains.damping.ratio: must lie in (0, 10]"),
    ("rotation: 40", "rotation: 1.0e+308", "gains.stiffness.rotation: must lie in"),
    ("max_count: 12", "max_count: 1_000", "repeat.max_count"),
]


@pytest.mark.parametrize(("old", "new", "expected"), VALUES, ids=[v[1] for v in VALUES])
def test_a_number_the_schema_let_through_is_refused_by_validate_and_run(
    tmp_path: Path, old: str, new: str, expected: str
) -> None:
    f = _edited(tmp_path, old, new)
    for args in (["validate", str(f)], ["run", str(f), "--out", str(tmp_path / "run")]):
        r = runner.invoke(app, args)
        assert r.exit_code == 1, r.output
        _clean(r.output)
        assert expected in r.output, r.output
    assert not (tmp_path / "run" / "recording.tsrec").exists()  # refused before it started


@pytest.mark.parametrize(
    ("old", "new", "warning"),
    [
        ("delta_frc: 0.005", "delta_frc: 1.0e-12", "gains.delta_frc: warning: δ_frc = 1e-12 m"),
        ("max_count: 12", "max_count: 0x0c", "'0x0c' is read as 12 (hexadecimal)"),
    ],
)
def test_a_doubtful_value_is_valid_with_a_warning(
    tmp_path: Path, old: str, new: str, warning: str
) -> None:
    r = runner.invoke(app, ["validate", str(_edited(tmp_path, old, new))])
    assert r.exit_code == 0 and "valid (1 warning)" in r.output and warning in r.output, r.output


def test_a_press_force_pointing_away_is_valid_with_a_warning() -> None:
    r = runner.invoke(app, ["validate", str(UNSCREW), "--set", "params.press_force=-5"])
    assert r.exit_code == 0, r.output
    assert "warning: the desired force [0, 0, 5] N points the way 'release'" in r.output


def test_a_named_pipe_is_refused_before_it_is_opened(tmp_path: Path) -> None:
    fifo = tmp_path / "skill.yaml"
    os.mkfifo(fifo)
    done: list[int] = []
    t = threading.Thread(
        target=lambda: done.append(runner.invoke(app, ["validate", str(fifo)]).exit_code),
        daemon=True,
    )
    t.start()
    t.join(60)  # a generous guard: opening the pipe would block for ever
    if t.is_alive():  # unblock the reader so the test process can end
        with open(fifo, "w") as writer:
            writer.write("")
    assert done == [1]


@pytest.mark.parametrize("path", ["/dev/zero", "/dev/null"])
def test_a_device_is_refused_without_reading_it(path: str) -> None:
    r = runner.invoke(app, ["validate", path])
    assert r.exit_code == 1 and f"{path}:" in r.output, r.output
    assert "not a regular file" in r.output, r.output
    _clean(r.output)


def test_a_directory_is_refused(tmp_path: Path) -> None:
    r = runner.invoke(app, ["validate", str(tmp_path)])
    assert r.exit_code == 1 and "directory" in r.output, r.output
    _clean(r.output)


def test_a_file_larger_than_the_limit_is_refused_after_reading_just_past_it(
    tmp_path: Path,
) -> None:
    f = tmp_path / "big.yaml"
    f.write_bytes(b"# " + b"x" * (4 * MAX_SKILL_FILE_BYTES) + b"\n")
    r = runner.invoke(app, ["validate", str(f)])
    assert r.exit_code == 1, r.output
    assert f"limited to {MAX_SKILL_FILE_BYTES // 1024} KiB" in r.output, r.output
    _clean(r.output)


def test_a_negative_seed_is_a_usage_error(tmp_path: Path) -> None:
    r = runner.invoke(app, ["run", str(UNSCREW), "--seed", "-1", "--out", str(tmp_path)])
    assert r.exit_code == 2 and "--seed" in r.output, r.output
    _clean(r.output)
