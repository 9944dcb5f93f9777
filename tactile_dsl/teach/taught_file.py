"""A taught skill written to its file: named, checked against the language, then written.

What was learned must compile as written (with the template's sections, or the defaults); a
file that does not is not written, so that ``tskill teach`` never leaves a skill that
``tskill validate`` refuses. The output's directory is checked before the teaching (a read-only
directory fails at once, not after the fit), and the file is written whole or not at all (a full
disk leaves neither a torn skill nor a half-replaced one with ``--force``).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

from ..errors import TskillError
from ..language.compiler import check_document
from ..language.source import parse_source_text
from ..writing import check_directory, write_whole
from .smoothing import DEFAULT_WINDOW_S
from .sources import ReadOptions
from .teach import TeachResult, teach

__all__ = ["skill_name_for", "teach_to_file"]


def skill_name_for(output: Path) -> str:
    """A skill name from the output file's name: its stem before the first dot, with what is
    not a letter, digit or underscore replaced, starting with a letter or underscore."""
    name = re.sub(r"[^A-Za-z0-9_]", "_", output.stem.split(".")[0]) or "taught"
    return name if re.match(r"[A-Za-z_]", name) else f"taught_{name}"


def teach_to_file(
    recording: Path | Sequence[Path],
    output: Path,
    *,
    name: str | None = None,
    template: Path | None = None,
    tool: Path | None = None,
    episode: int | None = None,
    smooth_s: float = DEFAULT_WINDOW_S,
    read: ReadOptions | None = None,
    force: bool = False,
) -> TeachResult:
    """Teach from ``recording`` (one or several; ``episode`` counted from 0, None: all; ``read``:
    how they are read, see :func:`~tactile_dsl.teach.teach.teach`) and write the skill to
    ``output`` (refused if it exists, unless ``force``)."""
    if output.is_dir():
        raise TskillError(f"{output}: is a directory; give the skill file to write")
    if output.exists() and not force:
        raise TskillError(f"{output}: exists; give --force to overwrite it")
    check_directory(output.parent)
    result = teach(
        recording,
        name=name or skill_name_for(output),
        template=template,
        tool=tool,
        episode=episode,
        smooth_s=smooth_s,
        read=read,
    )
    check = check_document(parse_source_text(result.text, str(output)))
    if not check.ok:
        # what was learned does not fit the template's sections (its force thresholds, limits)
        source = f"the template {template}" if template is not None else "the defaults"
        raise TskillError(
            f"{result.demo.source}: what was taught does not fit {source}; nothing was written:\n"
            + "\n".join(p.format() for p in check.errors)
        )
    write_whole(output, result.text, "skill file")
    return result
