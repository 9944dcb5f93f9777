"""Teaching that stands on its own (issue 16): for each shipped scene, `tskill record` with the
shipped operator -> `tskill teach` without a template -> `tskill validate` -> `tskill run`
succeeds, and the unscrew takes the screw out; the same under the realistic plant, seeds 1-10
(at least 9 succeed with the ground truth agreeing); every taught primitive within the weight
bound, smooth with its goal moved 5 mm and turned 10 degrees, holding its goal after lambda; a
noisy exported CSV (0.3 N, 0.2 mm) taught with `--tool` succeeds, ten times the noise is refused
or runs within its limits; two demonstrations teach a skill at least as successful as either."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from tactile_dsl.cli.app import app
from typer.testing import CliRunner

from tactile_dsl.language.compiler import check_skill
from tactile_dsl.recording import write_csv
from tactile_dsl.recording_reader import read_recording
from tactile_dsl.run import RunOptions, run_skill
from tactile_dsl.teach.quality import MAX_WEIGHT, goal_shifts
from tactile_dsl.teach.record import record
from tactile_dsl.teach.sources import CSV_NEEDED
from tactile_dsl.teach.teach import TeachResult, teach

from ..conftest import ROOT

DEMOS = ROOT / "demos"
SCENES = ("unscrew", "lever", "cut")
HOLD_M = 5e-4  # a taught primitive stays within this of its (moved) goal after λ [m] ...
HOLD_RAD = math.radians(2.0)  # ... and this [rad]


@pytest.fixture(scope="module")
def recordings(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Each scene's shipped operator demonstrations, recorded: 'unscrew' and 'unscrew-2', ..."""
    out = {}
    for scene in SCENES:
        for name in (scene, f"{scene}-2"):
            d = tmp_path_factory.mktemp(f"demo-{name}")
            record(DEMOS / f"{name}.operator.yaml", d)
            out[name] = d
    return out


def _write(result: TeachResult, path: Path) -> Path:
    path.write_text(result.text, encoding="utf-8")
    check = check_skill(path)
    assert check.ok, [p.format() for p in check.problems]
    return path


def _run(skill: Path, out: Path) -> dict:
    return run_skill(skill, RunOptions(out_dir=out)).summary.to_dict()


@pytest.fixture(scope="module")
def taught(recordings: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> dict:
    """Each scene's skill taught from its first demonstration alone, written."""
    out = {}
    d = tmp_path_factory.mktemp("taught")
    for scene in SCENES:
        result = teach(recordings[scene], name=f"{scene}_taught")
        out[scene] = (result, _write(result, d / f"{scene}_taught.yaml"))
    return out


@pytest.fixture(scope="module")
def ran(taught: dict, tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict]:
    """Each taught skill's run (ideal plant), once."""
    d = tmp_path_factory.mktemp("ran")
    return {scene: _run(skill, d / scene) for scene, (_, skill) in taught.items()}


@pytest.mark.parametrize("scene", SCENES)
def test_taught_without_a_template_succeeds(scene: str, taught: dict, ran: dict) -> None:
    result, skill = taught[scene]
    doc = yaml.safe_load(skill.read_text(encoding="utf-8"))
    # what a hand-written skill states, derived: limits, a sensed criterion, the scene's check
    assert {"limits", "success", "simulation"} <= doc.keys()
    assert doc["simulation"]["check"]["metric"] in {"screw_turns", "lid_angle", "cut_depth"}
    s = ran[scene]
    assert s["success"], s["reason"]
    assert s["ground_truth"]["agrees"], s["ground_truth"]
    if scene == "unscrew":
        assert s["outcome"]["screw_out"] == 1.0
        # every episode used: the ten strokes one repeated block, fitted from ten segments
        assert doc["repeat"]["first"] == "approach" and doc["repeat"]["max_count"] >= 10
        assert len(result.primitives[1].pieces) == 10
    assert s["contact_force_n"]["max"] <= doc["limits"]["max_contact_force"]


@pytest.mark.parametrize("demo", [n for s in SCENES for n in (s, f"{s}-2")])
def test_taught_primitives_are_bounded_smooth_and_hold_their_goal(
    demo: str, taught: dict, recordings: dict[str, Path]
) -> None:
    """Every taught primitive of every shipped demonstration: no weight above MAX_WEIGHT, its fit
    within 1 mm; rolled out with its goal moved ±5 mm along and turned ±10° about each task
    axis, no more acceleration than eq. (6) scales the shape to plus what the transformation
    system itself adds for the move (×1.5), and after λ within HOLD_M and HOLD_RAD of its
    goal."""
    result = taught[demo][0] if demo in taught else teach(recordings[demo])
    for fit in result.primitives:
        assert fit.max_weight <= MAX_WEIGHT, (fit.id, fit.max_weight)
        assert fit.rmse_position_m <= 1e-3, (fit.id, fit.rmse_position_m)
        base, shifts = goal_shifts(fit)
        assert base.hold_m(fit.goal_position) <= HOLD_M, fit.id
        for g in shifts:
            assert g.excess <= 1.0, (fit.id, g)
            assert g.hold_m <= HOLD_M and g.hold_rad <= HOLD_RAD, (fit.id, g)


def _realistic(skill: Path, out: Path) -> list[dict]:
    r = CliRunner().invoke(
        app,
        [
            "sweep",
            str(skill),
            "--plant",
            "realistic",
            "--seeds",
            "1-10",
            "--workers",
            "2",
            "--out",
            str(out),
            "--json",
        ],
    )
    assert r.exit_code == 0, r.output
    return [json.loads(line)["summary"] for line in (out / "runs.jsonl").read_text().splitlines()]


@pytest.mark.parametrize("scene", SCENES)
def test_taught_skill_under_the_realistic_plant(scene: str, taught: dict, tmp_path: Path) -> None:
    """Seeds 1-10: at least 9 runs succeed with the ground truth agreeing (the unscrew's taking
    the screw out)."""
    _, skill = taught[scene]
    runs = _realistic(skill, tmp_path / "sweep")
    good = [s for s in runs if s["success"] and s["ground_truth"]["agrees"]]
    print(scene, [(s["success"], s["ground_truth"]["value"]) for s in runs])
    assert len(runs) == 10 and len(good) >= 9, [s["reason"] for s in runs]
    if scene == "unscrew":
        assert all(s["outcome"]["screw_out"] == 1.0 for s in good)


def _noisy_csv(recording: Path, out: Path, force_n: float, position_m: float, seed: int) -> Path:
    """The recording exported as CSV, with seeded Gaussian noise on the force and position."""
    clean = out.with_suffix(".clean.csv")
    write_csv(read_recording(recording), clean)
    with open(clean, encoding="utf-8", newline="") as f:
        rows = list(csv.reader(f))
    cols = [rows[0].index(c) for c in CSV_NEEDED]
    head = list(CSV_NEEDED)
    data = np.array([[float(r[c]) for c in cols] for r in rows[1:]])
    rng = np.random.default_rng(seed)
    for name, sigma in (("x", position_m), ("y", position_m), ("z", position_m)):
        data[:, head.index(name)] += rng.normal(0.0, sigma, len(data))
    for name in ("fx", "fy", "fz"):
        data[:, head.index(name)] += rng.normal(0.0, force_n, len(data))
    np.savetxt(out, data, delimiter=",", header=",".join(head), comments="", fmt="%.9g")
    return out


@pytest.mark.parametrize("scene", SCENES)
def test_a_noisy_csv_teaches_a_skill_that_succeeds(
    scene: str, recordings: dict[str, Path], tmp_path: Path
) -> None:
    """0.3 N on each force axis and 0.2 mm on each position axis (seeded); the CSV names no
    tool: `--tool` gives the operator file's tool, gains and scene."""
    noisy = _noisy_csv(recordings[scene], tmp_path / "noisy.csv", 0.3, 2e-4, seed=16)
    out = tmp_path / f"{scene}_noisy.yaml"
    r = CliRunner().invoke(
        app,
        ["teach", str(noisy), "-o", str(out), "--tool", str(DEMOS / f"{scene}.operator.yaml")],
    )
    assert r.exit_code == 0, r.output
    assert check_skill(out).ok
    s = _run(out, tmp_path / "run")
    assert s["success"], s["reason"]
    assert s["ground_truth"]["agrees"], s["ground_truth"]


@pytest.mark.parametrize("scene", SCENES)
def test_ten_times_the_noise_is_refused_or_runs_within_its_limits(
    scene: str, recordings: dict[str, Path], tmp_path: Path
) -> None:
    """3 N and 2 mm: teach refuses with a clear message (exit 1, nothing written), or the skill
    it writes runs without leaving its workspace or exceeding its force limit."""
    noisy = _noisy_csv(recordings[scene], tmp_path / "noisy.csv", 3.0, 2e-3, seed=160)
    out = tmp_path / f"{scene}_noisy.yaml"
    r = CliRunner().invoke(
        app,
        ["teach", str(noisy), "-o", str(out), "--tool", str(DEMOS / f"{scene}.operator.yaml")],
    )
    assert "Traceback" not in r.output
    if r.exit_code == 1:
        assert not out.exists()
        assert str(noisy) in r.output or "demonstration" in r.output, r.output
        return
    assert r.exit_code == 0, r.output
    doc = yaml.safe_load(out.read_text(encoding="utf-8"))
    s = _run(out, tmp_path / "run")
    assert "workspace" not in s["reason"] and "max_contact_force" not in s["reason"], s["reason"]
    assert s["contact_force_n"]["max"] <= doc["limits"]["max_contact_force"]


@pytest.mark.parametrize("scene", SCENES)
def test_two_demonstrations_teach_a_skill_as_good_as_either(
    scene: str, recordings: dict[str, Path], ran: dict, tmp_path: Path
) -> None:
    """The second operator file approaches slower and presses harder: taught from both, every
    primitive is fitted from both (the header gives the spread) and the skill succeeds at least
    whenever either alone does (the first alone: its run above)."""
    a, b = recordings[scene], recordings[f"{scene}-2"]
    outcomes = {"a": ran[scene]["success"] and ran[scene]["ground_truth"]["agrees"]}
    for name, recs in (("b", [b]), ("ab", [a, b])):
        result = teach(recs, name=f"{scene}_{name}")
        if name == "ab":
            assert all(len({p.source for p in f.pieces}) == 2 for f in result.primitives)
            assert "the demonstrations' spread" in result.text or len(result.primitives) == 3
        skill = _write(result, tmp_path / f"{scene}_{name}.yaml")
        s = _run(skill, tmp_path / f"run_{name}")
        outcomes[name] = s["success"] and s["ground_truth"]["agrees"]
    assert outcomes["ab"] >= max(outcomes["a"], outcomes["b"]), outcomes
