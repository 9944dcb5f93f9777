"""``tskill tune``: θ tuned in simulation, by CMA-ES over the runs of a sweep.

Every candidate θ is measured on the same runs (the sweep's cells, the same seeds: common random
numbers, so that candidates differ by their θ and not by their luck); the file's own θ is measured
first, as generation 0. Each generation's runs go to the executor together; the candidates are
ranked by the objective's keys (:mod:`.objective`) and CMA-ES is told the ranks
(:mod:`.search`). The budget counts runs, the file's own included: the search stops before a
generation that would exceed it. A candidate the skill refuses (it does not compile: a force
above the skill's limit) is ranked last without a run.

The best candidate (the least key; the earlier among equals) is then checked on a fresh set of
seeds over the same variations, and the tuned copy of the file is written
(:mod:`.tuned_file`) with a comment saying how it was tuned and how well it did, beside the
convergence plot. Every run lands in the tune directory's ``runs.jsonl``: a tune re-run into the
same directory replays what it holds (CMA-ES is seeded, so it asks for the same candidates)
and makes only the runs that are missing.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import TskillError, did_you_mean, number_text
from ..language.compiler import load_skill
from ..sweep.executors.base import Executor
from ..sweep.plan import SweepPlan, override_text
from ..sweep.stats import wilson
from ..sweep.store import SweepStore
from ..sweep.sweep import SweepListener, make_runs
from ..writing import write_whole
from .figure import plot_convergence
from .objective import Measured, Objective, measure
from .search import CmaSearch, TunedParam, rank
from .tuned_file import write_tuned

__all__ = ["Candidate", "TuneResult", "check_params", "tune"]

FIGURE = "convergence.png"
REPORT = "tune.json"


@dataclass(frozen=True)
class Candidate:
    """One θ measured: its generation (0: the file's own), its values, its numbers and key,
    and why it was not run (the skill refused it), if so."""

    generation: int
    theta: dict[str, float]
    measured: Measured
    key: tuple[float, ...]
    refused: str | None = None

    def to_dict(self) -> dict[str, Any]:
        m = self.measured
        return {
            "generation": self.generation,
            "theta": self.theta,
            "successes": m.successes,
            "runs": m.runs,
            "rate": round(m.rate, 4),
            "progress": round(m.progress, 4),
            "tracking_percent": None
            if math.isnan(m.tracking_percent)
            else round(m.tracking_percent, 3),
            "time_s": None if math.isnan(m.time_s) else round(m.time_s, 3),
            "refused": self.refused,
        }


@dataclass(frozen=True)
class TuneResult:
    """A finished tune: every candidate in order, the best, its check on fresh seeds, the runs
    the search used, the tuned file and the plot."""

    candidates: list[Candidate]
    best: Candidate
    check: Measured
    check_seeds: tuple[int, ...]
    runs_used: int
    stopped: str
    tuned_file: Path
    figure: Path

    @property
    def start(self) -> Candidate:
        return self.candidates[0]


def check_params(
    path: str | Path, boxes: Sequence[tuple[str, float, float]], plan: SweepPlan
) -> list[TunedParam]:
    """The tuned parameters: each a θ of the skill that is one number, not varied or fixed by
    the sweep, its box's ends accepted by the skill (each end with the others at the file's
    values); raises naming the problem."""
    fixed_params = [t for t in plan.fixed if t.startswith("params.")]
    skill = load_skill(path, fixed_params)
    out: list[TunedParam] = []
    for name, low, high in boxes:
        where = f"--param {name}={number_text(low)}:{number_text(high)}"
        value = skill.params.get(name)
        if value is None:
            raise TskillError(
                f"{where}: the skill has no θ parameter '{name}'; "
                f"{did_you_mean(name, skill.params)}"
            )
        if not isinstance(value, float):
            raise TskillError(
                f"{where}: params.{name} is a vector; tune parameters that are one number"
            )
        key = f"params.{name}"
        if key in plan.keys or any(t.startswith(key + "=") for t in plan.fixed):
            raise TskillError(f"{where}: {key} is also varied or fixed; tune it or vary it")
        if any(p.name == name for p in out):
            raise TskillError(f"{where}: params.{name} is tuned twice")
        for end in (low, high):
            try:
                load_skill(path, [*fixed_params, override_text(key, end)])
            except TskillError as exc:
                raise TskillError(
                    f"{where}: the skill refuses {key}={number_text(end)}:\n{exc}"
                ) from None
        out.append(TunedParam(name, low, high, value))
    if not out:
        raise TskillError("--param NAME=LOW:HIGH: at least one θ parameter to tune")
    return out


def _refusal(path: str | Path, plan: SweepPlan, extra: Sequence[str]) -> str | None:
    try:
        load_skill(path, [*(t for t in plan.fixed if t.startswith("params.")), *extra])
    except TskillError as exc:
        return str(exc)
    return None


def tune(
    path: str | Path,
    plan: SweepPlan,
    params: Sequence[TunedParam],
    objective: Objective,
    budget: int,
    executor: Executor,
    out: Path,
    *,
    check_seeds: Sequence[int],
    popsize: int | None = None,
    search_seed: int = 0,
    tuned_path: Path | None = None,
    listener: SweepListener | None = None,
) -> TuneResult:
    """Tune ``params`` of the skill at ``path`` over ``plan``'s runs; see the module."""
    per = len(plan.cells) * len(plan.seeds)
    search = CmaSearch(params, popsize, search_seed)
    if budget < per * (1 + search.popsize):
        raise TskillError(
            f"--budget {budget}: the file's θ and one generation of {search.popsize} candidates "
            f"take {per * (1 + search.popsize)} runs ({len(plan.cells)} cell(s) × "
            f"{len(plan.seeds)} seed(s) each)"
        )
    manifest = {**plan.manifest(), "tune": [f"{p.name}={p.low:g}:{p.high:g}" for p in params]}
    store = SweepStore(out, manifest, [*plan.keys, *(p.key for p in params)]).open()
    candidates: list[Candidate] = []
    used = 0

    def evaluate(generation: int, thetas: list[dict[str, float]]) -> list[Candidate]:
        nonlocal used
        batch, ran = [], []
        for theta in thetas:
            extra = [override_text(f"params.{n}", v) for n, v in theta.items()]
            refused = _refusal(path, plan, extra)
            specs = [] if refused else plan.runs(extra=extra)
            batch.append((theta, refused, specs))
            ran.extend(specs)
        make_runs(ran, executor, store, listener)
        used += len(ran)
        out_: list[Candidate] = []
        for theta, refused, specs in batch:
            recs = [store.records[s.run_id] for s in specs]
            m = measure(recs) if not refused else Measured(0, 0, 0.0, float("nan"), float("nan"))
            key = objective.key(m) if not refused else (float("inf"),)
            out_.append(Candidate(generation, theta, m, key, refused))
        candidates.extend(out_)
        return out_

    try:
        evaluate(0, [{p.name: p.start for p in params}])
        generation = 0
        stopped = "the budget"
        while used + per * search.popsize <= budget:
            if (why := search.stopped()) is not None:
                stopped = f"CMA-ES ({why})"
                break
            generation += 1
            gen = evaluate(generation, search.ask())
            search.tell(rank([c.key for c in gen]))
        best = min(candidates, key=lambda c: c.key)  # the earlier among equals
        fresh = dataclasses.replace(plan, seeds=tuple(check_seeds))
        extra = [override_text(f"params.{n}", v) for n, v in best.theta.items()]
        check_specs = fresh.runs(extra=extra)
        make_runs(check_specs, executor, store, listener)
        check = measure([store.records[s.run_id] for s in check_specs])
    finally:
        store.write_table(store.records.values())
        store.close()
    source = Path(path)
    target = tuned_path or out / f"{source.stem}.tuned{source.suffix}"
    comment = _comment(
        source,
        plan,
        params,
        objective,
        best,
        candidates[0],
        check,
        check_seeds,
        used,
        budget,
        generation,
    )
    figure = plot_convergence(candidates, params, objective, out / FIGURE, per)
    result = TuneResult(candidates, best, check, tuple(check_seeds), used, stopped, target, figure)
    write_whole(out / REPORT, json.dumps(report_dict(result, plan), indent=2) + "\n", "tune report")
    # from the text the runs were made with (the file may have changed since)
    write_tuned(plan.skill_text, plan.skill_file, target, best.theta, comment)
    return result


def _share(m: Measured) -> str:
    lo, hi = wilson(m.successes, m.runs)
    interval = f"Wilson 95 % {100 * lo:.0f}-{100 * hi:.0f} %"
    return f"{m.successes}/{m.runs} ({100 * m.rate:.0f} %, {interval})"


def _seeds(seeds: Sequence[int]) -> str:
    return f"{seeds[0]}-{seeds[-1]}" if len(seeds) > 1 else str(seeds[0])


def _comment(
    source: Path,
    plan: SweepPlan,
    params: Sequence[TunedParam],
    objective: Objective,
    best: Candidate,
    start: Candidate,
    check: Measured,
    check_seeds: Sequence[int],
    used: int,
    budget: int,
    generations: int,
) -> list[str]:
    today = _dt.date.today().isoformat()
    changes = ", ".join(
        f"{p.name} {number_text(p.start)} -> {number_text(best.theta[p.name])} (searched in "
        f"[{number_text(p.low)}, {number_text(p.high)}])"
        for p in params
    )
    varied = "; ".join(v.describe() for v in plan.varies) or "none"
    if plan.samples:
        varied += f" ({plan.samples} draws, sample seed {plan.sample_seed})"
    fixed = f", --set {' '.join(plan.fixed)}" if plan.fixed else ""
    return [
        f"Tuned by tskill tune on {today} from {source.name} (sha256 {plan.skill_sha256[:12]}):",
        f"  {changes};",
        f"  CMA-ES, {generations} generation(s), {used} runs of a budget of {budget}; objective "
        f"{objective.name} ({objective.description});",
        f"  plant {plan.plant}{fixed}, seeds {_seeds(plan.seeds)}, variations: {varied}.",
        f"  Succeeded: the file's θ {_share(start.measured)}; the tuned θ "
        f"{_share(best.measured)} on the tuning seeds, {_share(check)} on fresh seeds "
        f"{_seeds(check_seeds)}.",
    ]


def report_dict(r: TuneResult, plan: SweepPlan) -> dict[str, Any]:
    return {
        "tune": plan.manifest(),
        "runs_used": r.runs_used,
        "stopped_by": r.stopped,
        "best": r.best.to_dict(),
        "check": {
            "seeds": [r.check_seeds[0], r.check_seeds[-1]],
            "successes": r.check.successes,
            "runs": r.check.runs,
            "rate": round(r.check.rate, 4),
            "wilson95": [round(x, 4) for x in wilson(r.check.successes, r.check.runs)],
        },
        "tuned_file": str(r.tuned_file),
        "figure": str(r.figure),
        "candidates": [c.to_dict() for c in r.candidates],
    }
