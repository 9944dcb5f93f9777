"""The shipped cut against the cut scene: the whole line cut to depth in one pass across material
thresholds, with the press force tracked; pressing in one place cutting only there; a drag that
does not chatter. (Recovery from a contact loss in the draw: tests/run/test_recovery.py.)

The draw presses with eq. 8 at the measured blade position, f = Ω (x_zf − x) bounded by
max_force (skills/cut.yaml: Ω = 5000 N/m, x_zf 7.4 mm below where the blade touched, 12.5 N),
so the blade settles where the law falls to what the material holds: an edge depth of
(7.4 mm + r − z_touch) − |f| / Ω, z_touch the blade axis's height at the touch.

Tolerances: least depth ≥ the skill's 3 mm on the whole 50 mm line; the contact force under
limits.max_contact_force (15 N) by 0.5 N (14.3 N at 10 N material, the deeper groove's; 13.3 N
when it was cut to the depth asked); P2's force within 6.5 % RMS of f_d with ρ_frc ≥ 0.975
(nothing faded: the groove is cut 1.8 mm deeper than the depth asked, for a misperceived tilt,
and the deeper groove's segments ripple the drag more: 5.96 % at 3 N, 4.46 % when it was cut
to the depth asked); the steady edge depth within 0.1 mm of the law's where its bound does not
act (at 10 N the law asks more than its 12.5 N bound throughout, and the press is the bound's,
within 0.5 N); the drag
(the along-cut force on the blade) changing sign at most twice in the steady middle of the draw.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tactile_dsl.backends.mujoco_backend import MuJoCoBackend
from tactile_dsl.recording_reader import read_recording
from tactile_dsl.run import RunOptions, prepare, run_on_backend, run_skill
from tactile_dsl.sim.scenes.cut import BLADE_RADIUS_M, CutScene

from ..conftest import ROOT

CUT = ROOT / "skills" / "cut.yaml"
OMEGA_N_M = 5000.0  # skills/cut.yaml: press_stiffness z [N/m]
ZERO_FORCE_BELOW_TOUCH_M = 0.0074  # ... x_zf: the blade axis this far below its touch [m]
MAX_FORCE_N = 12.5  # ... press_force, eq. 8's bound


def _steady(s: dict[str, Any], t: np.ndarray) -> np.ndarray:
    """The middle 60 % of the first draw (its first and last 20 % left out)."""
    p2 = next(p for p in s["phases"] if p["kind"] == "apply_force")
    start, duration = p2["start_s"], p2["end_s"] - p2["start_s"]
    return (t > start + 0.2 * duration) & (t < start + 0.8 * duration)


@pytest.mark.parametrize("threshold", [3.0, 5.0, 8.0, 10.0])
def test_the_whole_line_is_cut_to_depth_in_one_pass_from_3_to_10_n(
    tmp_path: Path, threshold: float
) -> None:
    s = run_skill(
        CUT, RunOptions([f"scene.material_threshold_n={threshold}"], out_dir=tmp_path)
    ).summary.to_dict()
    assert s["success"], s["reason"]
    assert s["outcome"]["cut_depth_mm"] >= 3.0
    assert s["outcome"]["cut_length_mm"] == pytest.approx(50.0)
    assert [p["id"] for p in s["phases"]] == ["touch", "draw", "lift"]
    assert s["contact_force_n"]["max"] < 15.0 - 0.5, s["contact_force_n"]
    ft = s["force_tracking"]
    assert ft["error_rms_percent"] < 6.5 and ft["rho_mean"] >= 0.975, ft
    assert s["warnings"] == []
    rec = read_recording(tmp_path)
    assert rec.path.stat().st_size <= rec.data.nbytes / 3  # issue 17: a third of float64 rows
    steady = _steady(s, rec.column("t"))
    z = rec.column("z")
    z_touch = float(z[np.argmax(rec.column("primitive") > 0.5)])  # the draw's start
    zero_force_edge_depth = ZERO_FORCE_BELOW_TOUCH_M + BLADE_RADIUS_M - z_touch
    edge_depth = BLADE_RADIUS_M - z[steady]  # the tip frame is r above the edge
    press = -rec.column("fz")[steady]
    asked = OMEGA_N_M * (zero_force_edge_depth - edge_depth)  # eq. 8 unbounded [N]
    free = asked < MAX_FORCE_N - 0.5  # where the bound does not act
    if free.sum() > 1000:  # the edge settled where the law falls to what the material holds
        law = zero_force_edge_depth - press[free] / OMEGA_N_M
        assert np.median(np.abs(edge_depth[free] - law)) < 1e-4
    else:  # 10 N material: the law asks more than its bound all the way, and the bound presses
        assert np.median(np.abs(press - MAX_FORCE_N)) < 0.5, np.median(press)
    assert 3e-3 <= np.median(edge_depth) <= zero_force_edge_depth


def test_material_that_holds_more_than_the_press_is_not_cut(tmp_path: Path) -> None:
    """At 12 N the material holds the bounded press (12.5 N, the edge's neighbours sharing the
    load): the blade stays within 1.5 mm of the surface and the force within its bound."""
    s = run_skill(
        CUT, RunOptions(["scene.material_threshold_n=12"], out_dir=tmp_path)
    ).summary.to_dict()
    assert not s["success"]
    assert s["outcome"]["cut_depth_mm"] < 1.5
    assert s["contact_force_n"]["max"] < 15.0 - 1.5, s["contact_force_n"]
    assert s["contact_force_n"]["steps_over_limit"] == 0


def test_pressing_in_one_place_cuts_only_there(tmp_path: Path) -> None:
    """The shipped cut with its draw's goal at the line's start: the blade presses there only."""
    text = CUT.read_text(encoding="utf-8")
    old = "line_end: [0.05, 0.0, -0.0064]"
    assert old in text
    path = tmp_path / "press.yaml"
    path.write_text(text.replace(old, "line_end: [0.0, 0.0, -0.0064]", 1), encoding="utf-8")
    options = RunOptions(out_dir=tmp_path / "run")
    skill, scene = prepare(path, options)
    assert isinstance(scene, CutScene)
    s = run_on_backend(path, skill, MuJoCoBackend(scene), options).summary.to_dict()
    assert not s["success"]
    depth, x = scene.depths(), scene.line_x()
    assert depth[x < 0.006].min() > 3e-3  # under the blade: cut
    assert np.all(depth[x > 0.025] < 1e-5)  # far along the line: untouched
    assert s["outcome"]["cut_depth_mm"] < 0.01
    assert s["outcome"]["cut_length_mm"] < 25.0


def test_the_drag_does_not_chatter(tmp_path: Path) -> None:
    s = run_skill(CUT, RunOptions(out_dir=tmp_path)).summary.to_dict()
    assert s["success"], s["reason"]
    rec = read_recording(tmp_path)
    t, fx = rec.column("t"), rec.column("fx")  # the blade pushes the material along +x
    steady = _steady(s, t)
    assert steady.sum() > 6000
    assert np.count_nonzero(np.diff(np.sign(fx[steady])) != 0) <= 2
    assert np.median(fx[steady]) > 0.5  # resisted: the drag is there
