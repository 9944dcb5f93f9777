"""The search over θ: CMA-ES (Hansen's ``cma`` package) on the box the user gives.

Why CMA-ES rather than Optuna's samplers: the θ tuned are few continuous numbers in a box; the
objective is measured, noisy and partly discrete (a success rate in steps of 1/runs), and
lexicographic. CMA-ES compares candidates only by rank, so each generation is told the ranks of
its candidates' keys and no weighting of success against tracking against time is invented; a
generation's candidates are evaluated together, filling every worker (or a Ray cluster) at
once; it is invariant to the units of θ once the box is mapped to the unit cube; and ``cma`` is a
small pure-Python package on numpy. A tree-structured Parzen estimator (Optuna's default) earns
its keep on categorical and conditional spaces and long budgets, neither of which a skill's θ
have, and evaluates one trial at a time.

The box is searched in normalised coordinates u ∈ [0, 1]ⁿ (``cma``'s bound transform keeps every
candidate inside); the search starts at the file's θ (clipped into the box) with step size
:data:`SIGMA0`, held to at most :data:`MAX_STD` of the box; candidates are rounded to
:data:`DIGITS` significant digits in the file's units.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import TskillError
from ..sweep.spec import round_value

__all__ = ["DIGITS", "MAX_STD", "SIGMA0", "CmaSearch", "TunedParam", "parse_param", "rank"]

_RANK_BLIND = ("tolfun", "tolfunhist", "tolflatfitness", "tolfunrel", "tolstagnation")
SIGMA0 = 0.3  # the initial step size, as a share of the box
# the largest standard deviation of the search in any coordinate, as a share of the box (cma's
# own default with bounds): without it the step size of a small population on a flat or noisy
# ranking grows past the box, the bound transform folds the mean back in, and the search walks
# the box at random instead of converging
MAX_STD = 0.25
DIGITS = 4  # significant digits of a candidate's values


@dataclass(frozen=True)
class TunedParam:
    """A θ parameter tuned in [``low``, ``high``] (the file's units), from ``start``."""

    name: str
    low: float
    high: float
    start: float

    @property
    def key(self) -> str:
        return f"params.{self.name}"

    def to_unit(self, v: float) -> float:
        return (min(max(v, self.low), self.high) - self.low) / (self.high - self.low)

    def from_unit(self, u: float) -> float:
        u = min(max(u, 0.0), 1.0)
        return round_value(self.low + u * (self.high - self.low), DIGITS)


def parse_param(text: str) -> tuple[str, float, float]:
    """``NAME=LOW:HIGH`` (NAME with or without ``params.``) -> (name, low, high)."""
    where = f"--param {text}"
    name, sep, box = text.partition("=")
    name = name.strip().removeprefix("params.")
    parts = box.split(":")
    if not sep or not name.isidentifier() or len(parts) != 2:
        raise TskillError(f"{where}: expected NAME=LOW:HIGH, NAME a θ parameter of the skill")
    try:
        low, high = float(parts[0]), float(parts[1])
    except ValueError:
        raise TskillError(f"{where}: LOW and HIGH must be numbers") from None
    if not (math.isfinite(low) and math.isfinite(high) and low < high):
        raise TskillError(f"{where}: LOW must be a finite number below HIGH")
    return name, low, high


def rank(keys: Sequence[tuple[float, ...]]) -> list[float]:
    """Each key's rank among ``keys`` (0 the best; equal keys share their rank)."""
    order = sorted(set(keys))
    return [float(order.index(k)) for k in keys]


class CmaSearch:
    """CMA-ES over ``params``' box; :meth:`ask` a generation, :meth:`tell` its ranks."""

    def __init__(self, params: Sequence[TunedParam], popsize: int | None, seed: int) -> None:
        import cma

        self.params = list(params)
        x0 = [p.to_unit(p.start) for p in self.params]
        opts: dict[str, object] = {
            "bounds": [0.0, 1.0],
            "seed": seed + 1,  # cma reads 0 as "seed from the clock"
            "verbose": -9,
            "verb_log": 0,
            "verb_disp": 0,
            # cma's own limit of the step size per coordinate (set from the bounds) fails in
            # one dimension (cma 4.6: "not yet initialized"): tell() applies MAX_STD instead
            "maxstd": math.inf,
        }
        if popsize is not None:
            if popsize < 2:
                raise TskillError(f"--popsize {popsize}: CMA-ES needs two candidates or more")
            opts["popsize"] = popsize
        self.es = cma.CMAEvolutionStrategy(x0, SIGMA0, opts)
        self._asked: list[np.ndarray] = []

    @property
    def popsize(self) -> int:
        return int(self.es.popsize)

    def ask(self) -> list[dict[str, float]]:
        """The next generation's candidates, θ by name in the file's units."""
        self._asked = [np.asarray(x, float) for x in self.es.ask()]
        return [
            {p.name: p.from_unit(float(u)) for p, u in zip(self.params, x, strict=True)}
            for x in self._asked
        ]

    def tell(self, ranks: Sequence[float]) -> None:
        """The ranks of the candidates :meth:`ask` gave, in its order; then the step size is
        held to :data:`MAX_STD` of the box in every coordinate."""
        self.es.tell(self._asked, list(ranks))
        widest = float(np.max(self.es.stds))
        if widest > MAX_STD:
            self.es.sigma *= MAX_STD / widest

    def stopped(self) -> str | None:
        """Why CMA-ES would stop (its step size has collapsed, ...), or None."""
        # the f-value criteria mean nothing here: the values told are ranks
        why = {k: v for k, v in self.es.stop().items() if k not in _RANK_BLIND}
        return ", ".join(f"{k} {v}" for k, v in why.items()) or None
