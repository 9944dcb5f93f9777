"""--vary specs: lists, ranges and distributions, and the errors of bad ones."""

from __future__ import annotations

import numpy as np
import pytest

from tactile_dsl.errors import TskillError
from tactile_dsl.sweep.spec import Normal, Uniform, parse_vary


def test_a_list_keeps_its_values_in_order() -> None:
    v = parse_vary("scene.friction_scale=1.4,0.6,1")
    assert (v.key, v.values, v.sampled) == ("scene.friction_scale", (1.4, 0.6, 1.0), False)


def test_a_range_has_n_values_both_ends_included_as_set_would_give_them() -> None:
    v = parse_vary("scene.friction_scale=0.6:1.4:5")
    assert v.values == (0.6, 0.8, 1.0, 1.2, 1.4)  # not 0.6000000000000001
    assert repr(v.values[1]) == "0.8"


def test_distributions_draw_from_their_law() -> None:
    u, n = parse_vary("params.press_force=uniform(4,6)"), parse_vary("plant.x=normal(5,0.5)")
    assert isinstance(u.distribution, Uniform) and isinstance(n.distribution, Normal)
    rng = np.random.default_rng(3)
    draws = np.array([n.distribution.draw(rng) for _ in range(4000)])
    assert abs(draws.mean() - 5.0) < 0.03 and abs(draws.std() - 0.5) < 0.02
    ud = np.array([u.distribution.draw(rng) for _ in range(4000)])
    assert ud.min() >= 4.0 and ud.max() < 6.0 and abs(ud.mean() - 5.0) < 0.03


@pytest.mark.parametrize(
    ("text", "says"),
    [
        ("params.x=a:b", "'a' is not a number"),
        ("params.x=1:2", "a range is LOW:HIGH:N"),
        ("params.x=2:1:3", "LOW must be below HIGH"),
        ("params.x=1:2:1", "N in LOW:HIGH:N must be 2 or more"),
        ("params.x=1:2:2.5", "N in LOW:HIGH:N must be a whole number"),
        ("params.x=", "an empty grid"),
        ("params.x=1,,2", "an empty value"),
        ("params.x=1,1", "listed twice"),
        ("params.x=nan", "not a finite number"),
        ("params.x=gauss(1,2)", "no distribution 'gauss'"),
        ("params.x=uniform(2,1)", "LOW must be below HIGH in uniform(LOW,HIGH)"),
        ("params.x=normal(1,0)", "STD must be positive"),
        ("params.x=normal(1)", "expected normal(MEAN,STD)"),
        ("robot.x=1", "KEY one of params.NAME, scene.NAME, plant.NAME"),
        ("scene.friction_scale", "expected KEY=SPEC"),
    ],
)
def test_bad_specs_say_what_is_wrong(text: str, says: str) -> None:
    with pytest.raises(TskillError) as exc:
        parse_vary(text)
    assert says in str(exc.value) and f"--vary {text}" in str(exc.value)
