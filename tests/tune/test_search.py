"""CMA-ES in the box, told ranks; the objectives' keys."""

from __future__ import annotations

import math

import pytest

from tactile_dsl.errors import TskillError
from tactile_dsl.sweep.record import RunRecord
from tactile_dsl.tune.objective import OBJECTIVES, measure
from tactile_dsl.tune.search import CmaSearch, TunedParam, parse_param, rank


def test_ranks_share_ties() -> None:
    assert rank([(-1.0, 3.0), (-0.5, 1.0), (-1.0, 3.0), (-1.0, 2.0)]) == [1.0, 2.0, 1.0, 0.0]


@pytest.mark.parametrize("dim", [1, 2])
def test_cma_es_told_ranks_finds_a_quadratics_minimum_inside_the_box(dim: int) -> None:
    params = [TunedParam(f"p{i}", 2.0, 14.0, 2.5) for i in range(dim)]
    search = CmaSearch(params, None, seed=0)
    best = math.inf
    for _ in range(25):
        thetas = search.ask()
        assert all(2.0 <= v <= 14.0 for t in thetas for v in t.values())
        keys = [(sum((v - 10.0) ** 2 for v in t.values()),) for t in thetas]
        best = min(best, *(k[0] for k in keys))
        search.tell(rank(keys))
    assert best < 0.05 * dim  # within ~0.2 of 10 in every coordinate


@pytest.mark.parametrize(
    ("text", "says"), [("f=1", "NAME=LOW:HIGH"), ("f=2:1", "below HIGH"), ("f=a:2", "numbers")]
)
def test_bad_params(text: str, says: str) -> None:
    with pytest.raises(TskillError, match=says):
        parse_param(text)


def _rec(success: bool, tracking: float | None, rho: float, t: float) -> RunRecord:
    ft = None if tracking is None else {"error_rms_percent": tracking, "rho_mean": rho}
    s = {"success": success, "sim_time_s": t, "force_tracking": ft}
    return RunRecord("r", 0, 1, {}, "done", s)


def test_the_lexicographic_key_puts_success_first_then_tracking_then_time() -> None:
    lex = OBJECTIVES["lexicographic"]
    a = measure([_rec(True, 9.0, 1.0, 30.0), _rec(True, 7.0, 1.0, 30.0)])
    b = measure([_rec(True, 2.0, 1.0, 10.0), _rec(False, 2.0, 1.0, 10.0)])
    c = measure([_rec(True, 8.0, 1.0, 20.0), _rec(True, 8.0, 1.0, 20.0)])
    assert lex.key(a) == (-1.0, 8.0, 30.0)
    assert sorted([a, b, c], key=lex.key) == [c, a, b]


def test_a_force_faded_by_design_is_not_tracking() -> None:
    m = measure([_rec(True, 70.0, 0.2, 10.0)])
    assert math.isnan(m.tracking_percent)
    assert OBJECTIVES["lexicographic"].key(m) == (-1.0, math.inf, 10.0)
