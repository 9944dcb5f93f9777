"""The tuned skill file: a copy of the source, byte for byte but for the tuned θ values and a
comment saying how they were tuned.

Each tuned value replaces the plain scalar where the file writes it (``lift_force: 6.0`` or
``press_force: {value: 5.0}`` / ``value: 5.0`` under it), found from the positions the reader
keeps, so that the file's layout and comments stay as the author wrote them. The comment goes on
top (below a first ``# yaml-language-server`` line, which must stay first). The copy is read
back and compiled: its θ must be the tuned values, or nothing is written.
"""

from __future__ import annotations

import re
import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path

from ..errors import TskillError
from ..language.compiler import compile_skill
from ..language.source import parse_source_text
from ..writing import write_whole

__all__ = ["tuned_text", "write_tuned"]

COMMENT_WIDTH = 100  # the comment's lines are wrapped to this many characters
_PLAIN = re.compile(r"[^\s#,\]}]+")


def tuned_text(text: str, path: str, values: Mapping[str, float], comment: Sequence[str]) -> str:
    """``text`` with the θ ``values`` (by name) written in and ``comment`` (lines, without
    ``#``) on top."""
    bom = "\ufeff" if text.startswith("\ufeff") else ""
    text = text.removeprefix(bom)
    doc = parse_source_text(text, path)
    lines = text.splitlines(keepends=True)
    edits: list[tuple[int, int, str]] = []
    for name, v in values.items():
        entry = doc.data.get("params", {}).get(name)
        loc: tuple[str, ...] = ("params", name)
        if isinstance(entry, dict):
            loc, entry = (*loc, "value"), entry.get("value")
        pos = doc.positions.get(loc)
        if pos is None or isinstance(entry, bool) or not isinstance(entry, int | float):
            raise TskillError(f"{path}: params.{name} is not written as one number")
        edits.append((pos.line - 1, pos.column - 1, repr(v)))
    for line, col, new in sorted(edits, reverse=True):
        m = _PLAIN.match(lines[line], col)
        if m is None:
            raise TskillError(f"{path}:{line + 1}: the value is not a plain number")
        rest = lines[line][m.end() :]
        pad = len(rest) - len(rest.lstrip(" "))
        if rest.lstrip(" ").startswith("#") and pad:  # keep a trailing comment where it was
            rest = " " * max(2 if pad >= 2 else 1, pad - (len(new) - len(m.group()))) + rest[pad:]
        lines[line] = lines[line][: m.start()] + new + rest
    head = [
        w + "\n"
        for c in comment
        for w in textwrap.wrap(
            c, COMMENT_WIDTH, initial_indent="# ", subsequent_indent="#     ", drop_whitespace=True
        )
        or ["#"]
    ]
    at = 1 if lines and lines[0].startswith("# yaml-language-server") else 0
    return bom + "".join(lines[:at] + head + lines[at:])


def write_tuned(
    text: str, source: str, out: Path, values: Mapping[str, float], comment: Sequence[str]
) -> Path:
    """Write the tuned copy of the skill file ``source``, whose text is ``text``, to ``out``
    after checking that it compiles to the tuned θ."""
    new = tuned_text(text, source, values, comment)
    skill = compile_skill(new, str(out))
    wrong = {n: skill.params.get(n) for n, v in values.items() if skill.params.get(n) != v}
    if wrong:
        raise TskillError(f"{out}: the tuned copy reads back other θ ({wrong}); nothing written")
    write_whole(out, new, "tuned skill file")
    return out
