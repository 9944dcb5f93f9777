"""The plan: keys checked against the skill, cells built and checked, run ids stable; every
mistake an error before any run."""

from __future__ import annotations

import pytest

from tactile_dsl.errors import TskillError
from tactile_dsl.sweep.plan import build_plan, parse_seeds
from tactile_dsl.sweep.spec import parse_vary

from ..conftest import ROOT

UNSCREW = ROOT / "skills" / "unscrew.yaml"
PRESS = ROOT / "skills" / "press.yaml"


def _plan(*varies: str, samples: int | None = None, fixed: tuple[str, ...] = (), path=UNSCREW):
    return build_plan(
        path, [parse_vary(v) for v in varies], (1, 2), "realistic", fixed, samples=samples
    )


def test_a_grid_is_the_product_of_its_keys_and_each_cell_runs_every_seed() -> None:
    plan = _plan("scene.friction_scale=0.5:1.5:3", "scene.pitch_mm=0.35,0.5,0.65,0.8")
    assert len(plan.cells) == 12
    assert plan.cells[5].values == (("scene.friction_scale", 1.0), ("scene.pitch_mm", 0.5))
    runs = plan.runs()
    assert len(runs) == 24 and len({r.run_id for r in runs}) == 24
    assert runs[0].overrides == ("scene.friction_scale=0.5", "scene.pitch_mm=0.35")
    again = _plan("scene.friction_scale=0.5:1.5:3", "scene.pitch_mm=0.35,0.5,0.65,0.8")
    assert [r.run_id for r in again.runs()] == [r.run_id for r in runs]  # stable: resumable


def test_draws_multiply_the_grid_and_are_reproducible() -> None:
    plan = _plan("params.press_force=4,6", "scene.friction_scale=uniform(0.8,1.2)", samples=3)
    assert len(plan.cells) == 6
    drawn = [dict(c.values)["scene.friction_scale"] for c in plan.cells]
    assert drawn[:3] == drawn[3:]  # the same draws at each grid value
    assert all(0.8 <= d < 1.2 for d in drawn) and len(set(drawn)) == 3
    more = _plan("params.press_force=4,6", "scene.friction_scale=uniform(0.8,1.2)", samples=5)
    assert [dict(c.values)["scene.friction_scale"] for c in more.cells[:3]] == drawn[:3]


def test_no_key_is_one_cell_of_seeds() -> None:
    plan = _plan()
    assert len(plan.cells) == 1 and len(plan.runs()) == 2


@pytest.mark.parametrize(
    ("varies", "kw", "says"),
    [
        (("scene.nope=1",), {}, "the unscrew scene has no setting 'nope'"),
        (("params.nope=1",), {}, "the skill has no θ parameter 'nope'"),
        (("plant.nope=1",), {}, "the plant has no knob 'nope'"),
        (("params.bit_turned=1",), {}, "is a vector"),
        (("scene.pitch_mm=1", "scene.pitch_mm=2"), {}, "varied twice"),
        (("scene.pitch_mm=1",), {"fixed": ("scene.pitch_mm=2",)}, "also fixed by --set"),
        (("scene.pitch_mm=0.01,0.5",), {}, "the value 0.01; must lie in [0.05, 5]"),
        (("scene.friction_scale=normal(0.2,1)",), {"samples": 20}, "draw "),
        (("scene.friction_scale=uniform(1,2)",), {}, "give --samples"),
        (("scene.friction_scale=1,2",), {"samples": 3}, "none is"),
        (("params.press_force=1,5",), {}, "the skill refuses params.press_force=1"),
        (("params.press_force=16",), {}, "below limits.max_contact_force"),
    ],
)
def test_mistakes_are_errors_before_any_run(varies, kw, says: str) -> None:
    with pytest.raises(TskillError) as exc:
        _plan(*varies, **kw)
    assert says in str(exc.value)


def test_a_value_the_skill_refuses_names_the_file_and_line() -> None:
    with pytest.raises(TskillError) as exc:
        _plan("params.press_force=16")
    assert "skills/unscrew.yaml:" in str(exc.value)


@pytest.mark.parametrize(("text", "seeds"), [("3", (1, 2, 3)), ("21-23", (21, 22, 23))])
def test_seeds(text: str, seeds: tuple[int, ...]) -> None:
    assert parse_seeds(text) == seeds


@pytest.mark.parametrize("text", ["x", "3-1", "-2", "0-"])
def test_bad_seeds(text: str) -> None:
    with pytest.raises(TskillError, match="--seeds"):
        parse_seeds(text)
