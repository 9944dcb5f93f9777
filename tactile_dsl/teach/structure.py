"""The structure of a taught skill: which demonstrated contact episodes are one primitive block,
fitted together, and which block repeats.

Consecutive episodes of a demonstration are **similar** when their P2s are (what the episode
does to the workpiece; P1 starts from wherever the last episode left the tool, which its DMP
generalises): durations within a factor of :data:`SIMILAR_RATIO`, the held force along the same
normal within that factor, and the turn and travel within it, or each too small to count
(:data:`SMALL_TURN_RAD`, :data:`SMALL_TRAVEL_M`). Runs of similar episodes are groups; the
longest group of a demonstration (the first of equals) is its repeated block, the groups before
and after it are primitives run once, in order. Several demonstrations must show the same
sequence of groups (each group doing what its counterpart does: the same direction of press,
the same turn and travel; the force and the pace are each demonstration's own), and each group
is fitted from all of them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import TskillError
from ..geometry import quat_conj, quat_log, quat_mul
from .demonstration import Demonstration
from .press import held_force, normal_of
from .segment import Episode, Segmentation
from .smoothing import Smoothed

__all__ = [
    "SIMILAR_RATIO",
    "SMALL_TRAVEL_M",
    "SMALL_TURN_RAD",
    "Group",
    "Structure",
    "Taught",
    "describe_group",
    "episode_summary",
    "group_structure",
]

SIMILAR_RATIO = 1.35
SMALL_TURN_RAD = 0.1
SMALL_TRAVEL_M = 0.005


@dataclass(frozen=True)
class Taught:
    """One demonstration as teaching uses it."""

    demo: Demonstration
    smoothed: Smoothed
    segmentation: Segmentation


@dataclass(frozen=True)
class EpisodeSummary:
    """What an episode's P2 did: for the similarity test and the report."""

    duration_s: float
    held_n: float  # along the normal [N]
    normal: tuple[float, float, float]
    turn_rad: float
    travel_m: float


@dataclass(frozen=True)
class Group:
    """Consecutive similar episodes: (demonstration index, episode index) pairs, fitted as one
    block of P1–P3; ``repeated``: the skill's repeat block; ``counts``: how many episodes
    each demonstration has in it."""

    members: tuple[tuple[int, int], ...]
    repeated: bool
    counts: tuple[int, ...]


@dataclass(frozen=True)
class Structure:
    groups: tuple[Group, ...]

    @property
    def block(self) -> int | None:
        """The index of the repeated group, if any."""
        for i, g in enumerate(self.groups):
            if g.repeated:
                return i
        return None


def episode_summary(t: Taught, ep: Episode) -> EpisodeSummary:
    a, b = ep.p2
    held = held_force(t.demo, ep.p2)
    n = normal_of(held)
    q = t.smoothed.quaternion
    turn = 2.0 * float(np.linalg.norm(quat_log(quat_mul(q[b - 1], quat_conj(q[a])))))
    travel = float(np.linalg.norm(t.smoothed.position[b - 1] - t.smoothed.position[a]))
    return EpisodeSummary(
        duration_s=float(t.demo.t[b - 1] - t.demo.t[a]),
        held_n=float(held @ n),
        normal=(float(n[0]), float(n[1]), float(n[2])),
        turn_rad=turn,
        travel_m=travel,
    )


def _close(a: float, b: float, small: float) -> bool:
    if abs(a) < small and abs(b) < small:
        return True
    lo, hi = sorted((abs(a), abs(b)))
    return lo > 0 and hi / lo <= SIMILAR_RATIO


def similar(a: EpisodeSummary, b: EpisodeSummary, across: bool = False) -> bool:
    """Whether two episodes' P2s do the same (see the module docstring); ``across``: of two
    demonstrations, which may press and move at their own force and pace, so only the
    direction of the press and the turn and travel count."""
    pace = across or (_close(a.duration_s, b.duration_s, 0.0) and _close(a.held_n, b.held_n, 0.0))
    return (
        a.normal == b.normal
        and pace
        and _close(a.turn_rad, b.turn_rad, SMALL_TURN_RAD)
        and _close(a.travel_m, b.travel_m, SMALL_TRAVEL_M)
    )


def _runs(summaries: list[EpisodeSummary]) -> list[list[int]]:
    """Runs of consecutive similar episodes (each compared with its run's first)."""
    runs: list[list[int]] = []
    for i, s in enumerate(summaries):
        if runs and similar(summaries[runs[-1][0]], s):
            runs[-1].append(i)
        else:
            runs.append([i])
    return runs


def _describe(runs: list[list[int]], source: str) -> str:
    parts = [
        f"episodes {r[0] + 1}–{r[-1] + 1}" if len(r) > 1 else f"episode {r[0] + 1}" for r in runs
    ]
    return f"{source}: {', '.join(parts)}"


def group_structure(taught: list[Taught]) -> tuple[Structure, list[list[EpisodeSummary]]]:
    """The skill's structure from the demonstrations (see the module docstring), and each
    demonstration's episode summaries; a :class:`TskillError` when they disagree."""
    summaries = [[episode_summary(t, e) for e in t.segmentation.episodes] for t in taught]
    runs = [_runs(s) for s in summaries]
    layouts = []
    for r in runs:
        longest = max(range(len(r)), key=lambda i: (len(r[i]), -i))
        repeated = longest if len(r[longest]) > 1 else None
        layouts.append((len(r), repeated))
    if len(set(layouts)) > 1 or not all(
        similar(summaries[0][runs[0][g][0]], summaries[d][runs[d][g][0]], across=True)
        for d in range(1, len(taught))
        for g in range(len(runs[0]))
    ):
        shown = "; ".join(_describe(r, t.demo.source) for r, t in zip(runs, taught, strict=True))
        raise TskillError(
            "the demonstrations do not show the same sequence of contact episodes (grouped by "
            f"what their P2 does: {shown}); teach them separately, or record them alike"
        )
    n_groups, repeated = layouts[0]
    groups = []
    for g in range(n_groups):
        members = tuple((d, e) for d in range(len(taught)) for e in runs[d][g])
        counts = tuple(len(runs[d][g]) for d in range(len(taught)))
        groups.append(Group(members, g == repeated, counts))
    return Structure(tuple(groups)), summaries


def describe_group(group: Group, taught: list[Taught]) -> str:
    """ "episodes 1–10 of A, 1–8 of B" for the report."""
    parts = []
    for d, t in enumerate(taught):
        eps = [e for dd, e in group.members if dd == d]
        span = f"{eps[0] + 1}–{eps[-1] + 1}" if len(eps) > 1 else f"{eps[0] + 1}"
        parts.append(f"{span} of {t.demo.source}" if len(taught) > 1 else span)
    word = "episodes" if len(group.members) > 1 else "episode"
    return f"{word} {', '.join(parts)}" + (" (repeated)" if group.repeated else "")
