"""A sweep's plan: its cells (one combination of the varied values each), its seeds, and every
run (:class:`RunSpec`) that the sweep makes, all checked before the first run starts.

:func:`build_plan` checks each ``--vary`` key against the skill (a θ parameter that is one
number, a setting of the skill's scene, a knob of the plant) and every cell's values against
what they may be (compiling the skill with each cell's θ, so that a value the language refuses is
refused here, naming the cell), and draws the sampled keys' values. A run is identified by
:func:`run_id`, a hash of what makes it (the skill file's bytes, the plant, the overrides and the
seed), so that a sweep re-run into the same directory knows which runs it has.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..errors import TskillError, did_you_mean, number_text
from ..language.compiler import load_skill
from ..plant import PLANT_KNOBS
from ..run.api import CheckedRun, check_run
from ..run.options import RunOptions, split_run_overrides
from ..scene_catalog import SCENE_SETTINGS
from .spec import DRAW_DIGITS, Vary, round_value

__all__ = ["Cell", "RunSpec", "SweepPlan", "build_plan", "parse_seeds", "run_id"]

MAX_RUNS = 100_000  # the most runs a sweep plans (a day of 1 s runs on a 1-core machine)
Values = tuple[tuple[str, float], ...]  # (key, value) pairs in the order of the --vary options


def parse_seeds(text: str) -> tuple[int, ...]:
    """``N`` (seeds 1 to N) or ``A-B`` (seeds A to B, both included)."""
    where = f"--seeds {text}"
    first, dash, last = text.strip().partition("-")
    try:
        a, b = (int(first), int(last)) if dash else (1, int(first))
    except ValueError:
        raise TskillError(f"{where}: give N (seeds 1 to N) or A-B (seeds A to B)") from None
    if not dash and b < 1:
        raise TskillError(f"{where}: at least one seed (N >= 1)")
    if a < 0 or b < a or b > 2**32 - 1:
        raise TskillError(f"{where}: A-B runs upwards from 0 or more (A <= B)")
    if b - a + 1 > MAX_RUNS:
        raise TskillError(f"{where}: at most {MAX_RUNS} seeds")
    return tuple(range(a, b + 1))


def override_text(key: str, value: float) -> str:
    """The ``--set`` text of ``key`` at ``value`` (the same text ``tskill run`` would be given)."""
    return f"{key}={value!r}"


def run_id(skill_sha256: str, plant: str, overrides: Sequence[str], seed: int) -> str:
    """A run's identity: 16 hex digits of a hash of what makes the run."""
    text = json.dumps([skill_sha256, plant, sorted(overrides), seed])
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Cell:
    """One combination of the varied values; ``sample``: the draw it holds (1-based, 0 when
    no key is sampled)."""

    index: int
    values: Values
    sample: int = 0


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep, everything a worker process (or a Ray worker on another machine)
    needs: the skill file as given (``skill_file``, for the summary), where to read it
    (``skill_path``) and its text (used where that path does not hold the same bytes), the
    overrides, the plant, the seed, and the run directory when its recording is kept."""

    run_id: str
    cell: int
    seed: int
    values: Values
    overrides: tuple[str, ...]
    plant: str
    skill_file: str
    skill_path: str
    skill_text: str
    skill_sha256: str
    keep_dir: str | None = None


@dataclass(frozen=True)
class SweepPlan:
    """The cells and seeds of a sweep of ``skill_file`` under ``plant``, the fixed overrides
    (``--set``) and the varied keys."""

    skill_file: str
    skill_path: str
    skill_text: str
    skill_sha256: str
    plant: str
    fixed: tuple[str, ...]
    varies: tuple[Vary, ...]
    samples: int
    sample_seed: int
    seeds: tuple[int, ...]
    cells: tuple[Cell, ...]

    @property
    def keys(self) -> list[str]:
        return [v.key for v in self.varies]

    def runs(self, keep_root: Path | None = None, extra: Sequence[str] = ()) -> list[RunSpec]:
        """Every run, cell by cell and seed by seed; ``keep_root``: where each run keeps its
        recording (``keep_root/RUN_ID``), None for none; ``extra``: overrides every run takes
        besides (tune: a candidate's θ)."""
        out = []
        for cell in self.cells:
            overrides = (
                *self.fixed,
                *extra,
                *(override_text(k, v) for k, v in cell.values),
            )
            for seed in self.seeds:
                rid = run_id(self.skill_sha256, self.plant, overrides, seed)
                out.append(
                    RunSpec(
                        run_id=rid,
                        cell=cell.index,
                        seed=seed,
                        values=cell.values,
                        overrides=overrides,
                        plant=self.plant,
                        skill_file=self.skill_file,
                        skill_path=self.skill_path,
                        skill_text=self.skill_text,
                        skill_sha256=self.skill_sha256,
                        keep_dir=None if keep_root is None else str(keep_root / rid),
                    )
                )
        return out

    def manifest(self) -> dict[str, Any]:
        """What the sweep is, as ``sweep.json`` keeps it."""
        return {
            "tskill": __version__,
            "skill_file": self.skill_file,
            "skill_sha256": self.skill_sha256,
            "plant": self.plant,
            "set": sorted(self.fixed),
            "vary": [v.describe() for v in self.varies],
            "samples": self.samples,
            "sample_seed": self.sample_seed,
            "seeds": [self.seeds[0], self.seeds[-1]] if self.seeds else [],
            "cells": len(self.cells),
            "runs": len(self.cells) * len(self.seeds),
        }


def _check_key(v: Vary, checked: CheckedRun) -> None:
    where = f"--vary {v.text}"
    if v.namespace == "params":
        params = checked.skill.params
        if v.name not in params:
            raise TskillError(
                f"{where}: the skill has no θ parameter '{v.name}'; {did_you_mean(v.name, params)}"
            )
        if not isinstance(params[v.name], float):
            raise TskillError(
                f"{where}: params.{v.name} is a vector; a sweep varies parameters that are one "
                "number"
            )
    elif v.namespace == "scene":
        names = [s.name for s in SCENE_SETTINGS[checked.scene]]
        if v.name not in names:
            raise TskillError(
                f"{where}: the {checked.scene} scene has no setting '{v.name}'; "
                f"{did_you_mean(v.name, names)}"
            )
    else:
        names = [k.name for k in PLANT_KNOBS]
        if v.name not in names:
            raise TskillError(
                f"{where}: the plant has no knob '{v.name}'; {did_you_mean(v.name, names)}"
            )


def _value_problem(v: Vary, value: float, checked: CheckedRun) -> str | None:
    """Why ``value`` is not allowed for ``v``'s scene setting or plant knob (θ parameters are
    checked by compiling the skill)."""
    if v.namespace == "scene":
        spec = next(s for s in SCENE_SETTINGS[checked.scene] if s.name == v.name)
        return spec.check(value)
    if v.namespace == "plant":
        return next(k for k in PLANT_KNOBS if k.name == v.name).check(value)
    return None


def _cells(varies: Sequence[Vary], samples: int, sample_seed: int) -> list[Cell]:
    grid = [v for v in varies if not v.sampled]
    drawn = [v for v in varies if v.sampled]
    rng = np.random.default_rng(sample_seed)
    draws: list[dict[str, float]] = []
    for _ in range(samples if drawn else 0):
        draws.append(
            {
                v.key: round_value(v.distribution.draw(rng), DRAW_DIGITS)
                for v in drawn
                if v.distribution is not None
            }
        )
    cells: list[Cell] = []
    for combo in itertools.product(*(v.values for v in grid)):
        at = dict(zip((v.key for v in grid), combo, strict=True))
        for s, draw in enumerate(draws or [{}], start=1 if drawn else 0):
            values = tuple((v.key, {**at, **draw}[v.key]) for v in varies)
            cells.append(Cell(len(cells), values, s))
    return cells


def build_plan(
    path: str | Path,
    varies: Sequence[Vary],
    seeds: Sequence[int],
    plant: str,
    fixed: Sequence[str] = (),
    samples: int | None = None,
    sample_seed: int = 0,
) -> SweepPlan:
    """The checked plan of a sweep (raises :class:`~tactile_dsl.errors.TskillError` for every
    mistake before anything runs: an unknown key, a key varied twice or also fixed by
    ``--set``, a value the skill or the scene refuses, samples without a distribution)."""
    fixed = list(fixed)
    split_run_overrides(fixed)  # the fixed overrides parse (raises naming the bad one)
    checked = check_run(path, RunOptions(overrides=fixed, plant=plant))
    fixed_keys = {t.partition("=")[0].strip() for t in fixed}
    seen: set[str] = set()
    for v in varies:
        if v.key in seen:
            raise TskillError(f"--vary {v.text}: {v.key} is varied twice")
        if v.key in fixed_keys:
            raise TskillError(f"--vary {v.text}: {v.key} is also fixed by --set")
        seen.add(v.key)
        _check_key(v, checked)
    sampled = [v for v in varies if v.sampled]
    if sampled and samples is None:
        raise TskillError(
            f"--vary {sampled[0].text}: a distribution is drawn --samples N times; give --samples"
        )
    if samples is not None and not sampled:
        raise TskillError("--samples draws the --vary keys given as distributions; none is")
    if samples is not None and samples < 1:
        raise TskillError(f"--samples {samples}: draw at least once")
    if not seeds:
        raise TskillError("--seeds: at least one seed")
    n_cells = math.prod(len(v.values) for v in varies if not v.sampled) * (samples or 1)
    if n_cells * len(seeds) > MAX_RUNS:
        raise TskillError(
            f"the sweep would make {n_cells} cell(s) × {len(seeds)} seed(s) = "
            f"{n_cells * len(seeds)} runs, more than {MAX_RUNS}: vary fewer values"
        )
    cells = _cells(varies, samples or 0, sample_seed)
    if not cells:
        raise TskillError("the sweep has no cells (an empty grid)")
    if len({c.values for c in cells}) != len(cells):
        raise TskillError(
            f"two draws of --samples {samples} coincide to {DRAW_DIGITS} significant digits: "
            "draw from a wider distribution, or fewer times"
        )
    _check_cells(path, varies, cells, fixed, checked)
    p = Path(path)
    text = p.read_bytes().decode("utf-8")  # exactly its bytes (no newline translation)
    return SweepPlan(
        skill_file=str(path),
        skill_path=str(p.resolve()),
        skill_text=text,
        skill_sha256=checked.skill.source_sha256,
        plant=plant,
        fixed=tuple(fixed),
        varies=tuple(varies),
        samples=samples or 0,
        sample_seed=sample_seed,
        seeds=tuple(seeds),
        cells=tuple(cells),
    )


def _check_cells(
    path: str | Path,
    varies: Sequence[Vary],
    cells: Sequence[Cell],
    fixed: Sequence[str],
    checked: CheckedRun,
) -> None:
    by_key = {v.key: v for v in varies}
    fixed_params = [t for t in fixed if t.strip().startswith("params.")]
    compiled: set[tuple[tuple[str, float], ...]] = set()
    for cell in cells:
        for key, value in cell.values:
            v = by_key[key]
            if (why := _value_problem(v, value, checked)) is not None:
                which = f"draw {cell.sample} is" if v.sampled else "the value"
                raise TskillError(f"--vary {v.text}: {which} {number_text(value)}; {why}")
        params = tuple((k, x) for k, x in cell.values if k.startswith("params."))
        if params and params not in compiled:
            compiled.add(params)
            try:
                load_skill(path, [*fixed_params, *(override_text(k, x) for k, x in params)])
            except TskillError as exc:
                at = ", ".join(f"{k}={number_text(x)}" for k, x in params)
                raise TskillError(f"--vary: the skill refuses {at}:\n{exc}") from None
