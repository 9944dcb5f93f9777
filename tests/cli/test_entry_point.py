"""The installed console script runs (not only the typer app object)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

from ..conftest import ROOT


def _tskill() -> list[str]:
    script = Path(sys.executable).with_name("tskill")
    if script.exists():
        return [str(script)]
    found = shutil.which("tskill")
    assert found, "the tskill console script is not installed"
    return [found]


def test_console_script_validates_and_reports_without_traceback() -> None:
    ok = subprocess.run(
        [*_tskill(), "validate", "-q", "skills/unscrew.yaml"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    assert ok.returncode == 0 and ok.stdout == "" and ok.stderr == ""
    bad = subprocess.run(
        [*_tskill(), "validate", "tests/corpus/tab_indent.yaml"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    assert bad.returncode == 1
    assert bad.stdout.startswith("tests/corpus/tab_indent.yaml:12:1: YAML syntax error: tab")
    assert "Traceback" not in bad.stdout + bad.stderr
