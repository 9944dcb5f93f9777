"""``displacement``: the tool tip moved at least d [m] along a task-frame axis (signed) from a
reference (its position at the skill's first contact, at its start, or the task origin),
optionally counted only while in contact, and optionally over a whole span along another axis
(every bin of the span must see it: a cut's depth at every point of its line), and optionally
only while the contact force is at least a bound (``min_force``: under a biased wrench estimate
eq. 9's switch can report contact in the air).

The displacement at a cycle is s = a·(x − x_ref) (a the axis, x the measured tip, world frame;
x_ref the reference). ``value`` is the largest s seen (with ``over``: the least, over the
span's bins, of the largest s seen while the tip was in the bin; −inf while a bin is unseen).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np

from ...compiled import CheckContext, CriterionState, FloatArray
from ..report import Loc
from ..resolve import Resolver
from ..schema import skill as lang
from ..schema.bounds import BIN_M, DISPLACEMENT_M, FORCE_N, POSITION_M
from .base import CompilableCriterion, TaskAxis, compile_axis

__all__ = ["CRITERION", "DisplacementCriterion", "DisplacementState", "SpanBins"]

MAX_BINS = 100_000  # a span's bins, preallocated: 8 bytes each


@dataclass(frozen=True, slots=True)
class SpanBins:
    """``over``: the span [start, end) [m] along a task-frame unit ``axis`` in ``n`` bins."""

    axis: FloatArray  # (3,) unit, task frame
    start: float  # [m]
    end: float  # [m]
    n: int

    @property
    def width(self) -> float:
        return (self.end - self.start) / self.n


class DisplacementState(CriterionState):
    """The axis (``along``) and the span's axis (``across``) in the world, the reference's
    coordinate along the axis [m] (NaN: not yet taken), and per bin the largest displacement
    seen in it [m] (``best``, (n,), −inf: unseen) with the number of bins that reached d."""

    __slots__ = ("across", "along", "best", "reached", "ref")

    def __init__(self, n_bins: int) -> None:
        super().__init__()
        self.along = TaskAxis()
        self.across = TaskAxis()
        self.ref = math.nan
        self.best = np.full(n_bins, -math.inf)  # (n_bins,) [m]
        self.reached = 0


@dataclass(frozen=True, slots=True)
class DisplacementCriterion(CompilableCriterion):
    kind: ClassVar[str] = "displacement"
    unit: ClassVar[str] = "m"

    axis: FloatArray  # (3,) unit, task frame
    at_least: float  # d [m]
    reference: Literal["first_contact", "start", "origin"]
    in_contact: bool
    over: SpanBins | None
    min_force: float = 0.0  # [N]: positions count (and the first contact) only at |f| ≥ it

    @classmethod
    def compile(
        cls, spec: lang.Displacement, loc: Loc, resolver: Resolver
    ) -> DisplacementCriterion:
        r = resolver
        axis = compile_axis(r, spec.axis, (*loc, "axis"))
        at_least = r.scalar(spec.at_least, (*loc, "at_least"), DISPLACEMENT_M)
        over = None
        if spec.over is not None:
            o, where = spec.over, (*loc, "over")
            start = r.scalar(o.start, (*where, "from"), POSITION_M)
            end = r.scalar(o.to, (*where, "to"), POSITION_M)
            width = r.scalar(o.bin, (*where, "bin"), BIN_M)
            span_axis = compile_axis(r, o.axis, (*where, "axis"))
            n = 1
            if not end > start:
                if not (math.isnan(start) or math.isnan(end)):
                    r.error((*where, "to"), f"the span must end beyond its start ({start:g} m)")
            elif width > 0:
                n = max(1, round((end - start) / width))
                if n > MAX_BINS:
                    r.error(
                        (*where, "bin"),
                        f"{n} bins of {width:g} m; at most {MAX_BINS}: take wider bins",
                    )
                    n = 1
            if abs(float(span_axis @ axis)) > 1.0 - 1e-6:
                r.error(
                    (*where, "axis"),
                    "the span runs along the displacement's own axis: it must run across it",
                )
            over = SpanBins(span_axis, start, end, n)
        min_force = (
            0.0
            if spec.min_force is None
            else r.scalar(spec.min_force, (*loc, "min_force"), FORCE_N)
        )
        return cls(axis, at_least, spec.reference, spec.in_contact, over, min_force)

    @property
    def target(self) -> float:
        return self.at_least

    def new_state(self) -> DisplacementState:
        return DisplacementState(1 if self.over is None else self.over.n)

    def reset(self, state: DisplacementState, ctx: CheckContext) -> None:
        state.holds, state.value, state.reached = False, -math.inf, 0
        state.best.fill(-math.inf)
        state.along.set(self.axis, ctx)
        if self.over is not None:
            state.across.set(self.over.axis, ctx)
        if self.reference == "start":
            state.ref = state.along.coordinate(ctx.x)
        elif self.reference == "origin":
            state.ref = 0.0
        else:
            state.ref = math.nan  # taken at the first cycle in contact

    def update(self, state: DisplacementState, ctx: CheckContext) -> bool:
        if state.holds:
            return True
        pressed = ctx.force >= self.min_force
        if math.isnan(state.ref):
            if not (ctx.in_contact and pressed):
                return False
            state.ref = state.along.coordinate(ctx.x)
        if not pressed or (self.in_contact and not ctx.in_contact):
            return False
        s = state.along.coordinate(ctx.x) - state.ref
        over = self.over
        if over is None:
            if s > state.value:
                state.value = s
                state.holds = s >= self.at_least
            return state.holds
        u = state.across.coordinate(ctx.x)
        if not over.start <= u < over.end:
            return False
        i = min(int((u - over.start) / over.width), over.n - 1)
        best = state.best
        before = float(best[i])
        if s <= before:
            return False
        best[i] = s
        if before < self.at_least <= s:
            state.reached += 1
            state.holds = state.reached == over.n
        if before == state.value or state.value == -math.inf:
            state.value = float(best.min())  # the least bin rose: at most once per bin and rise
        return state.holds

    def describe(self) -> str:
        along = "[" + ", ".join(f"{round(a, 3):g}" for a in self.axis) + "]"
        ref = {"first_contact": "the first contact", "start": "the start", "origin": "the origin"}
        text = f"moved {self.at_least * 1000:g} mm along {along} from {ref[self.reference]}"
        if self.in_contact:
            text += ", in contact"
        if self.min_force > 0.0:
            text += f" at {self.min_force:g} N or more"
        if self.over is not None:
            o = self.over
            text += f", over {o.start:g} to {o.end:g} m ({o.n} bins)"
        return text


CRITERION = DisplacementCriterion
