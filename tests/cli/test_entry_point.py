"""The installed console script runs (not only the typer app object)."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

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


@pytest.mark.parametrize("after_s", [0.3, 1.5])
def test_ctrl_c_during_start_up_ends_with_one_line_not_a_traceback(
    after_s: float, tmp_path: Path
) -> None:
    """SIGINT while the run is still loading (imports, the model, the scene) exits 130 with one
    line; should the loop have started already, the run itself ends cleanly as a failure whose
    summary says it was interrupted. Never a traceback."""
    proc = subprocess.Popen(
        [*_tskill(), "run", "skills/cut.yaml", "--out", str(tmp_path / "run")],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(after_s)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert "Traceback" not in out + err, err
    if proc.returncode == 130:
        assert err.strip().splitlines()[-1] == "tskill: interrupted", err
    else:
        assert proc.returncode == 3, (proc.returncode, err)
        summary = json.loads((tmp_path / "run" / "summary.json").read_text())
        assert summary["reason"].startswith("interrupted")


def test_each_group_registers_the_commands_the_root_routes_to_it() -> None:
    import importlib

    import typer
    from tactile_dsl.cli.app import GROUPS

    for group, commands in GROUPS.items():
        app = typer.Typer()
        importlib.import_module(f"tactile_dsl.cli.{group}").register(app)
        assert tuple(c.callback.__name__ for c in app.registered_commands if c.callback) == (
            commands
        ), group


@pytest.mark.parametrize("command", ["validate", "show", "schema"])
def test_the_language_commands_load_no_simulation_plot_bag_or_console_library(
    command: str,
) -> None:
    """Issue 17, item 3: a command imports what it needs (validate, show and schema: the
    language, not MuJoCo, pinocchio, matplotlib, rosbags, nor the other commands' modules)."""
    args = [command] if command == "schema" else [command, "skills/unscrew.yaml"]
    code = (
        "import sys; from tactile_dsl.cli.app import app_for\n"
        f"try: app_for({args!r})(args={args!r})\n"
        "except SystemExit as e: assert e.code in (0, None), e.code\n"
        "print(' '.join(sorted(m for m in sys.modules)))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True
    )
    loaded = set(done.stdout.splitlines()[-1].split())  # the last line: the modules
    heavy = {"mujoco", "pinocchio", "matplotlib", "rosbags", "tactile_dsl.cli.run"}
    assert not heavy & loaded, heavy & loaded
    if command == "validate":
        assert "rich" not in loaded  # the tree and tables only for show's and the runs' output
