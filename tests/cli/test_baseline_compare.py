"""``tskill run --baseline impedance`` and ``tskill compare`` through typer's CliRunner.

Two runs of the shipped unscrew skill, shared by the module (cut to its first stroke with
``--set params.rise_to_remove=0.00015``: the claims here, the same θ, the control recorded, f_d
carried, the comparison's figures, hold for any length of run): the framework and the
baseline. The physical claim asserted of the baseline is the one its law makes: the contact force
over P2 is f_d = 5 N within 1 N (the seed's ≈ 5 N), with no force controller acting (ρ
recorded 0) and f_d recorded as the desired force, as the framework records it.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from tactile_dsl.cli.app import app
from typer.testing import CliRunner

from tactile_dsl.recording_reader import read_recording

from ..conftest import ROOT

runner = CliRunner()
UNSCREW = str(ROOT / "skills" / "unscrew.yaml")
SHORT = ["--set", "params.rise_to_remove=0.00015"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    base = tmp_path_factory.mktemp("fig5")
    out = (base / "framework", base / "impedance")
    for d, extra in zip(out, ([], ["--baseline", "impedance"]), strict=True):
        result = runner.invoke(app, ["run", UNSCREW, *SHORT, *extra, "--out", str(d)])
        # ran (0: its criterion met, 3: not); whether the baseline succeeds is measured, not
        # asserted (README, docs/notes/baseline.md)
        assert result.exit_code in (0, 3), result.output
    return out


def _summary(d: Path) -> dict[str, object]:
    s = json.loads((d / "summary.json").read_text())
    assert isinstance(s, dict)
    return s


def test_the_baseline_runs_the_same_skill_and_theta_and_records_its_mode(
    runs: tuple[Path, Path],
) -> None:
    fw, bl = (_summary(d) for d in runs)
    assert fw["control"] == "framework" and bl["control"] == "impedance"
    assert fw["params"] == bl["params"] and fw["skill_file"] == bl["skill_file"]
    cf = bl["contact_force_n"]
    assert isinstance(cf, dict) and abs(cf["mean_apply"] - 5.0) <= 1.0, cf
    rec_fw, rec_bl = (read_recording(d) for d in runs)
    assert rec_bl.header["control"] == "impedance" and rec_fw.header["control"] == "framework"
    assert np.all(rec_bl.column("rho") == 0.0)  # no force controller: ρ_frc does not act
    for rec in (rec_fw, rec_bl):  # f_d recorded as the desired force in both
        applying = rec.column("primitive") == 1
        assert np.median(np.abs(rec.column("fd_z")[applying])) == pytest.approx(5.0, abs=1e-9)


def test_baseline_with_no_feedforward_or_a_robot_is_refused(tmp_path: Path) -> None:
    for extra, says in (
        (["--no-feedforward"], "not both"),
        (["--backend", "franka", "--robot-ip", "sim"], "framework only"),
    ):
        result = runner.invoke(
            app, ["run", UNSCREW, "--baseline", "impedance", *extra, "--out", str(tmp_path)]
        )
        assert result.exit_code == 1, result.output
        assert says in result.output and "Traceback" not in result.output
    assert runner.invoke(app, ["run", UNSCREW, "--baseline", "hybrid"]).exit_code == 2


def test_compare_prints_one_table_and_writes_the_plot(
    runs: tuple[Path, Path], tmp_path: Path
) -> None:
    png = tmp_path / "fig5.png"
    result = runner.invoke(app, ["compare", *map(str, runs), "-o", str(png)])
    assert result.exit_code == 0, result.output
    rows = ("control", "success metric", "P2 contact force mean", "coefficient of")
    rows += ("peak contact force", "contact losses", "recoveries", "time simulated")
    for row in rows:
        assert row in result.stdout, row
    assert "framework" in result.stdout and "impedance" in result.stdout
    assert png.stat().st_size > 10_000
    svg = tmp_path / "fig5.svg"
    result = runner.invoke(app, ["compare", *map(str, runs), "-o", str(svg), "--json"])
    assert result.exit_code == 0, result.output
    assert svg.read_text().lstrip().startswith("<?xml")
    comp = json.loads(result.stdout)
    for key, d in (("a", runs[0]), ("b", runs[1])):
        s, f = _summary(d), comp[key]
        cf = s["contact_force_n"]
        assert isinstance(cf, dict)
        assert f["force_mean_n"] == cf["mean_apply"] and f["force_std_n"] == cf["std_apply"]
        assert f["force_cv"] == pytest.approx(cf["std_apply"] / cf["mean_apply"], abs=1e-4)
        assert f["force_max_n"] == cf["max"] and f["contact_losses"] == s["contact_losses"]
        assert f["metric"] == "screw_turns" and f["success"] == s["success"]
    assert comp["same_skill"] and comp["same_params"] and comp["warnings"] == []


def _copy(run: Path, to: Path) -> Path:
    shutil.copytree(run, to)
    return to


def test_compare_refuses_what_it_cannot_read_naming_the_path(
    runs: tuple[Path, Path], tmp_path: Path
) -> None:
    good = str(runs[0])
    no_summary = _copy(runs[1], tmp_path / "no_summary")
    (no_summary / "summary.json").unlink()
    not_json = _copy(runs[1], tmp_path / "not_json")
    (not_json / "summary.json").write_text("{ not json")
    no_field = _copy(runs[1], tmp_path / "no_field")
    s = _summary(no_field)
    del s["phases"]
    (no_field / "summary.json").write_text(json.dumps(s))
    bad_header = _copy(runs[1], tmp_path / "bad_header")
    (bad_header / "recording.tsrec").write_bytes(b"garbage\n" + b"\0" * 64)
    for other, says in (
        (tmp_path / "nowhere", "no such run directory"),
        (no_summary, "no run summary there"),
        (not_json, "not valid JSON"),
        (no_field, "phases: missing"),
        (bad_header, "not a tskill recording"),
    ):
        result = runner.invoke(app, ["compare", good, str(other), "-o", str(tmp_path / "x.png")])
        assert result.exit_code == 1, (other, result.output)
        assert str(other) in result.output and says in result.output, result.output
        assert "Traceback" not in result.output
    result = runner.invoke(app, ["compare", good, good, "-o", str(tmp_path / "x.txt")])
    assert result.exit_code == 1 and ".png or .svg" in result.output


def test_compare_warns_of_a_damaged_recording_and_of_different_skills(
    runs: tuple[Path, Path], tmp_path: Path
) -> None:
    cut_short = _copy(runs[1], tmp_path / "cut_short")
    rec = cut_short / "recording.tsrec"
    rec.write_bytes(rec.read_bytes()[:-100])  # a last chunk cut short, as from a write cut short
    other = _copy(runs[1], tmp_path / "other_skill")
    s = _summary(other)
    s["skill"] = "lever"
    (other / "summary.json").write_text(json.dumps(s))
    png = str(tmp_path / "x.png")
    result = runner.invoke(app, ["compare", str(runs[0]), str(cut_short), "-o", png])
    assert result.exit_code == 0, result.output
    assert f"{rec}: row" in result.stderr and "an incomplete chunk" in result.stderr
    result = runner.invoke(app, ["compare", str(runs[0]), str(other), "-o", png])
    assert result.exit_code == 0, result.output
    assert "different skills" in result.stderr and str(other) in result.stderr
