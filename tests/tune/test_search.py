"""CMA-ES in the box, told ranks; the objectives' keys."""

from __future__ import annotations

import math

import pytest

from tactile_dsl.errors import TskillError
from tactile_dsl.sweep.record import RunRecord
from tactile_dsl.tune.objective import OBJECTIVES, measure
from tactile_dsl.tune.search import MAX_STD, CmaSearch, TunedParam, parse_param, rank


def test_ranks_share_ties() -> None:
    assert rank([(-1.0, 3.0), (-0.5, 1.0), (-1.0, 3.0), (-1.0, 2.0)]) == [1.0, 2.0, 1.0, 0.0]


@pytest.mark.parametrize("dim", [1, 2])
def test_cma_es_told_ranks_converges_on_a_minimum_inside_the_box(dim: int) -> None:
    """From 2.5 in [2, 14] to the minimum at 10: every candidate in the box, and the last
    generation gathered within 0.5 of it in every coordinate (the step size held to a quarter
    of the box; without that hold a population of 4 walks the box, its mean folded back)."""
    params = [TunedParam(f"p{i}", 2.0, 14.0, 2.5) for i in range(dim)]
    search = CmaSearch(params, None, seed=0)
    for _ in range(30):
        thetas = search.ask()
        assert all(2.0 <= v <= 14.0 for t in thetas for v in t.values())
        search.tell(rank([(sum((v - 10.0) ** 2 for v in t.values()),) for t in thetas]))
        assert max(search.es.stds) <= MAX_STD + 1e-12
    assert all(abs(v - 10.0) < 0.5 for t in thetas for v in t.values())


@pytest.mark.parametrize(
    ("text", "says"), [("f=1", "NAME=LOW:HIGH"), ("f=2:1", "below HIGH"), ("f=a:2", "numbers")]
)
def test_bad_params(text: str, says: str) -> None:
    with pytest.raises(TskillError, match=says):
        parse_param(text)


def _rec(
    success: bool, tracking: float | None, rho: float, t: float, held_s: float = 0.0
) -> RunRecord:
    ft = None if tracking is None else {"error_rms_percent": tracking, "rho_mean": rho}
    crit = {"held": success, "value": 2.0 if success else held_s, "target": 2.0}
    s = {"success": success, "sim_time_s": t, "force_tracking": ft, "criterion": crit}
    return RunRecord("r", 0, 1, {}, "done", s)


def test_the_lexicographic_key_puts_success_first_then_tracking_then_time() -> None:
    lex = OBJECTIVES["lexicographic"]
    a = measure([_rec(True, 9.0, 1.0, 30.0), _rec(True, 7.0, 1.0, 30.0)])
    b = measure([_rec(True, 2.0, 1.0, 10.0), _rec(False, 2.0, 1.0, 10.0)])
    c = measure([_rec(True, 8.0, 1.0, 20.0), _rec(True, 8.0, 1.0, 20.0)])
    assert lex.key(a) == (-1.0, -1.0, 8.0, 30.0)
    assert sorted([a, b, c], key=lex.key) == [c, a, b]


def test_among_failures_the_one_that_got_further_ranks_first() -> None:
    """The criterion's progress breaks the ties of a flat success rate before the tracking."""
    lex = OBJECTIVES["lexicographic"]
    near = measure([_rec(False, 3.0, 1.0, 8.0, held_s=1.4), _rec(False, 3.0, 1.0, 8.0, 1.2)])
    far = measure([_rec(False, 1.0, 1.0, 8.0, held_s=0.1), _rec(False, 1.0, 1.0, 8.0, 0.1)])
    assert near.progress == pytest.approx(0.65) and far.progress == pytest.approx(0.05)
    assert sorted([far, near], key=lex.key) == [near, far]
    assert sorted([near, far], key=OBJECTIVES["tracking"].key) == [far, near]


def test_a_force_faded_by_design_is_not_tracking() -> None:
    m = measure([_rec(True, 70.0, 0.2, 10.0)])
    assert math.isnan(m.tracking_percent)
    assert OBJECTIVES["lexicographic"].key(m) == (-1.0, -1.0, math.inf, 10.0)
