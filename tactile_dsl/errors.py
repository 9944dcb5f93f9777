"""Errors of the package: one base exception, and the problems found in a skill file.

A *problem* is a user's mistake tied to a place: a file, a line and column (1-based) and the
dotted location of the field (``primitives.1.force.wrench``). A file's problems are collected
and reported together, one line each, as ``path:line:col: location: message``.

Anything that is not a user's mistake (a bug of ours) is left to propagate as an ordinary
exception, so that the command line can report it distinctly, as an internal error.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Literal

__all__ = [
    "Problem",
    "Severity",
    "SkillFileError",
    "TskillError",
    "did_you_mean",
    "format_location",
    "number_text",
]

Severity = Literal["error", "warning"]


class TskillError(Exception):
    """Base of every error this package raises on purpose (a user's mistake, not a bug)."""


def format_location(loc: Sequence[str | int]) -> str:
    """``("primitives", 1, "force")`` -> ``"primitives.1.force"``; the root is ``"<root>"``."""
    return ".".join(str(part) for part in loc) if loc else "<root>"


@dataclass(frozen=True, slots=True)
class Problem:
    """One finding in a skill file (or on the command line that goes with it)."""

    path: str
    line: int  # 1-based; 0 when the problem has no line (a missing file, a --set option)
    column: int  # 1-based; 0 when unknown
    loc: tuple[str | int, ...]
    message: str
    severity: Severity = "error"

    def format(self) -> str:
        """The one-line form ``path:line:col: location: message``."""
        where = self.path if self.line <= 0 else f"{self.path}:{self.line}:{max(self.column, 1)}"
        tag = "warning: " if self.severity == "warning" else ""
        loc = f"{format_location(self.loc)}: " if self.loc else ""
        return f"{where}: {loc}{tag}{self.message}"


class SkillFileError(TskillError):
    """A skill file (or its overrides) has problems; ``problems`` lists every one of them."""

    def __init__(self, problems: Iterable[Problem]) -> None:
        self.problems: tuple[Problem, ...] = tuple(problems)
        super().__init__("\n".join(p.format() for p in self.problems))

    @property
    def errors(self) -> tuple[Problem, ...]:
        return tuple(p for p in self.problems if p.severity == "error")


def did_you_mean(name: str, valid: Iterable[str]) -> str:
    """A hint naming the closest valid names, and all valid names when there are few."""
    options = sorted(set(valid))
    close = difflib.get_close_matches(name, options, n=2, cutoff=0.6)
    parts: list[str] = []
    if close:
        parts.append("did you mean " + " or ".join(f"'{c}'" for c in close) + "?")
    if not options:
        parts.append("(none are defined)")
    elif len(options) <= 24:
        parts.append("(valid: " + ", ".join(options) + ")")
    elif not close:
        parts.append("(`tskill schema` lists the valid names)")
    return " ".join(parts)


def number_text(x: float) -> str:
    """A number as the file wrote it: the shortest text that reads back as the same float
    (45.0000001 stays 45.0000001, 5.0 is 5, 1e308 is 1e+308)."""
    if isinstance(x, int) and not isinstance(x, bool):
        return str(x)
    x = float(x)
    if math.isfinite(x) and x == int(x) and abs(x) < 1e16:
        return str(int(x))
    return repr(x)
