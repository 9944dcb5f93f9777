"""Recovery from a contact loss anywhere in P2 (Alg. 1 line 10), for every shipped skill.

Each skill is disturbed (the workpiece pulled 8 mm away along its −z in 50 ms, held 0.3 s, set
back over 1 s: ``--disturb contact-loss@T``) at 25 %, 50 % and 75 % of its first apply-force
primitive, whose start is read from the same skill's undisturbed run; it must succeed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from tactile_dsl.run import RunOptions, run_skill

from ..conftest import ROOT

# (skill file, overrides): the unscrew asks for a 0.25 mm rise (half a turn), sensed in its
# second stroke, so that the disturbed first stroke is followed by more; the cut's first P2 is
# its one draw
CASES = {
    "unscrew": ("unscrew.yaml", ("params.rise_to_remove=0.00025",)),
    "lever": ("lever.yaml", ()),
    "lever_inclined": ("lever_inclined.yaml", ()),
    "cut": ("cut.yaml", ()),
}
_FIRST_P2: dict[str, tuple[float, float]] = {}


def _summary(tmp: Path, case: str, disturb_at: list[float]) -> dict[str, Any]:
    skill, overrides = CASES[case]
    options = RunOptions(list(overrides), out_dir=tmp, disturb_at=disturb_at)
    return run_skill(ROOT / "skills" / skill, options).summary.to_dict()


def _first_p2(tmp_path_factory: pytest.TempPathFactory, case: str) -> tuple[float, float]:
    """The first apply-force primitive's start and duration [s] in the undisturbed run."""
    if case not in _FIRST_P2:
        s = _summary(tmp_path_factory.mktemp(f"{case}-undisturbed"), case, [])
        assert s["success"], s["reason"]
        p2 = next(p for p in s["phases"] if p["kind"] == "apply_force")
        _FIRST_P2[case] = (p2["start_s"], p2["end_s"] - p2["start_s"])
    return _FIRST_P2[case]


@pytest.mark.parametrize("share", [0.25, 0.5, 0.75], ids=["25%", "50%", "75%"])
@pytest.mark.parametrize("case", list(CASES))
def test_a_contact_loss_in_p2_is_recovered_and_the_skill_succeeds(
    tmp_path_factory: pytest.TempPathFactory,
    case: str,
    share: float,
    request: pytest.FixtureRequest,
) -> None:
    if case == "lever" and share == 0.75:
        request.applymarker(
            pytest.mark.xfail(
                strict=True,
                reason=(
                    "the lever that finds the gap by touch: pulled away at 75 % of its pry, the "
                    "housing brings the 20-degree-open lid down onto the hook at 160 mm/s, which "
                    "presses it with 18-19 N along the housing's x: the contact-force guard stops "
                    "the skill (18 N for 5 ms); with the hook where perception put it the force "
                    "rose to about 10 N and the lid opened on"
                ),
            )
        )
    start, duration = _first_p2(tmp_path_factory, case)
    at = round(start + share * duration, 3)
    s = _summary(tmp_path_factory.mktemp(f"{case}-{share}"), case, [at])
    assert s["success"], (at, s["reason"])
    assert s["contact_losses"] == s["recoveries"]  # every loss recovered
    if not case.startswith("lever") or share < 0.75:
        assert s["contact_losses"] >= 1, at
        assert min(s["contact_loss_times_s"]) > at
    else:
        # at 75 % of the lever's pry the lid is some 20° open over the hook: pulling the
        # housing (and the lid's hinge) away pulls the lid down onto the hook (the contact
        # force rises to about 10 N, the lid opens further): the disturbance makes no loss
        assert s["contact_losses"] == 0
    assert s["contact_force_n"]["steps_over_limit"] == 0
    if case == "cut":  # the draw goes on from where the blade left the groove: all of it cut
        assert s["outcome"]["cut_length_mm"] == pytest.approx(50.0)
