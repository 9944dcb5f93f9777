"""The problems found while compiling one skill file, each with its position in the file."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import Problem
from .source import SourceDocument

__all__ = ["Loc", "Report"]

Loc = tuple[str | int, ...]  # a path into the skill file: keys and list indices


@dataclass
class Report:
    """Collects problems in the order they are found; :meth:`sorted` gives the order shown."""

    doc: SourceDocument
    problems: list[Problem] = field(default_factory=list)

    def error(self, loc: Loc, message: str, *, key: bool = False) -> None:
        """An error at ``loc`` (at its key rather than its value when ``key``)."""
        self.problems.append(self.doc.problem(loc, message, key=key))

    def warn(self, loc: Loc, message: str) -> None:
        self.problems.append(self.doc.problem(loc, message, warning=True))

    def add(self, problem: Problem) -> None:
        """A problem with a position of its own (e.g. a command-line override's)."""
        self.problems.append(problem)

    @property
    def failed(self) -> bool:
        return any(p.severity == "error" for p in self.problems)

    def sorted(self) -> list[Problem]:
        """Command-line problems first, then the file's by position (stable: problems at one
        position keep the order they were found in); each reported once (a skill-level value
        used by every primitive is checked once per primitive)."""
        unique = list(dict.fromkeys(self.problems))
        cli = [p for p in unique if p.line == 0]
        infile = sorted((p for p in unique if p.line > 0), key=lambda p: (p.line, p.column))
        return cli + infile
