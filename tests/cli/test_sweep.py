"""``tskill sweep`` and ``tskill tune`` as a user runs them: bad specs refused before any run,
a killed sweep resumed with only its missing runs made, a mistuned press tuned back."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from tactile_dsl.cli.app import app
from typer.testing import CliRunner

from tactile_dsl.language.compiler import load_skill

from ..conftest import ROOT

PRESS = ROOT / "skills" / "press.yaml"
runner = CliRunner()


@pytest.mark.parametrize(
    ("vary", "says"),
    [
        ("scene.nope=1", "--vary scene.nope=1: the surface scene has no setting 'nope'"),
        ("params.x=a:b", "--vary params.x=a:b: 'a' is not a number"),
        ("scene.stiffness_n_m=", "no values after '=' (an empty grid)"),
        ("params.press_force=5,30", "the skill refuses params.press_force=30"),
    ],
)
def test_bad_specs_are_errors_before_any_run(tmp_path: Path, vary: str, says: str) -> None:
    out = tmp_path / "sweep"
    r = runner.invoke(app, ["sweep", str(PRESS), "--vary", vary, "--out", str(out)])
    assert r.exit_code == 1, r.output
    assert says in r.output and "Traceback" not in r.output
    assert not out.exists()  # nothing ran, nothing was written


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--seeds", "0"], "at least one seed"),
        (["--vary", "scene.stiffness_n_m=1000:20000:100000000"], "at most 10000"),
        (
            ["--vary", "scene.stiffness_n_m=1000:20000:10000", "--seeds", "20"],
            "more than 100000",
        ),
        (["--keep-recordings", "--ray", "auto"], "scattered over its nodes"),
    ],
)
def test_sweeps_too_big_or_impossible_are_refused(args: list[str], says: str) -> None:
    r = runner.invoke(app, ["sweep", str(PRESS), *args])
    assert r.exit_code == 1 and says in r.output, r.output


def test_a_tune_will_not_overwrite_a_file_or_the_skill(tmp_path: Path) -> None:
    there = tmp_path / "tuned.yaml"
    there.write_text("keep me")
    base = ["tune", str(PRESS), "--param", "press_force=8:12", "--out", str(tmp_path / "t")]
    r = runner.invoke(app, [*base, "--output", str(there)])
    assert r.exit_code == 1 and "give --force" in r.output and there.read_text() == "keep me"
    r = runner.invoke(app, [*base, "--output", str(PRESS), "--force"])
    assert r.exit_code == 1 and "is the skill file being tuned" in r.output
    assert not (tmp_path / "t").exists()


def test_workers_and_ray_are_one_or_the_other(tmp_path: Path) -> None:
    r = runner.invoke(app, ["sweep", str(PRESS), "--workers", "2", "--ray", "auto"])
    assert r.exit_code == 1 and "give one or the other" in r.output


def _sweep(out: Path) -> list[str]:
    return [
        sys.executable, "-m", "tactile_dsl.cli", "sweep", str(PRESS),
        "--vary", "scene.stiffness_n_m=5000,10000,20000", "--seeds", "2", "--workers", "2",
        "--out", str(out),
    ]  # fmt: skip


def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines() if path.exists() else []


def _started(out: Path, runs: int) -> subprocess.Popen[bytes]:
    """The sweep of :func:`_sweep` started, once ``runs`` of its runs are in runs.jsonl."""
    sweep = subprocess.Popen(_sweep(out), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 240
    while len(_lines(out / "runs.jsonl")) < runs and time.monotonic() < deadline:
        if sweep.poll() is not None:
            break
        time.sleep(0.2)
    return sweep


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_a_killed_sweep_resumed_makes_only_the_missing_runs(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    runs = out / "runs.jsonl"
    first = _started(out, 2)
    first.send_signal(signal.SIGKILL)  # no clean stop: as the machine going down
    first.communicate()
    kept = _lines(runs)
    assert 2 <= len(kept) < 6, "the sweep was killed part-way"
    # its workers do not run on without it
    pids = {int(json.loads(x)["worker"].rpartition(":")[2]) for x in kept}
    time.sleep(3.0)
    assert not any(_alive(p) for p in pids)
    again = subprocess.run(_sweep(out), capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert f"{len(kept)} of 6 runs already in the directory: resumed" in again.stderr
    lines = _lines(runs)
    assert lines[: len(kept)] == kept  # what was kept is kept as it was
    ids = [json.loads(x)["run_id"] for x in lines]
    assert len(ids) == 6 == len(set(ids))  # each run made once over the two sweeps


def test_a_mistuned_press_is_tuned_back(tmp_path: Path) -> None:
    """The press's force set to half its 10 N fails its criterion (the force held at 9-11 N);
    a tune of press_force in [4, 14] finds a force that holds it, on fresh seeds too."""
    text = PRESS.read_text()
    assert "    value: 10.0\n" in text
    mistuned = tmp_path / "press.yaml"
    mistuned.write_text(text.replace("    value: 10.0\n", "    value: 5.0\n", 1))
    out = tmp_path / "tune"
    args = ["tune", str(mistuned), "--param", "press_force=4:14", "--seeds", "1"]
    args += ["--budget", "9", "--check-seeds", "2", "--out", str(out), "--json"]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    report = json.loads(r.stdout)
    start, best = report["candidates"][0], report["best"]
    assert start["theta"] == {"press_force": 5.0} and start["rate"] == 0.0
    assert best["rate"] == 1.0 and 4.0 <= best["theta"]["press_force"] <= 14.0
    assert report["check"]["successes"] == report["check"]["runs"] == 2
    assert len(report["candidates"]) == 9 and report["runs_used"] == 9
    tuned = load_skill(out / "press.tuned.yaml")
    assert tuned.params["press_force"] == best["theta"]["press_force"]
    comment = (out / "press.tuned.yaml").read_text().splitlines()[1]
    assert comment.startswith("# Tuned by tskill tune on ")
    assert (out / "convergence.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_sweep_keeps_what_finished_and_says_how_to_go_on(
    tmp_path: Path, sig: signal.Signals
) -> None:
    out = tmp_path / "sweep"
    runs = out / "runs.jsonl"
    first = _started(out, 1)
    first.send_signal(sig)
    _, err = first.communicate(timeout=60)
    text = err.decode()
    assert first.returncode == 130, text
    assert "interrupted with" in text and "the same --out" in text and "Traceback" not in text
    kept = _lines(runs)
    table = (out / "runs.csv").read_text().splitlines()
    assert len(table) == len(kept) + 1  # the table holds what finished
    pids = {int(json.loads(x)["worker"].rpartition(":")[2]) for x in kept}
    assert not any(_alive(p) for p in pids)  # stopped, not left running
