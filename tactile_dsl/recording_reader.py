"""Reading a recording (:mod:`tactile_dsl.recording`) defensively: its header and every row are
checked, what is good is read and what is damaged is reported, one :class:`Damage` per kind,
naming its first row (rows counted from 0, the first after the header).

The rule per kind of damage:

- **Refused** (:class:`RecordingError`, nothing is read), as nothing after it can be trusted:
  not a regular file (a directory, a FIFO), unreadable, empty, not beginning with a JSON header
  line; the header line truncated (no end of line), not UTF-8, not JSON, not an object;
  ``format`` not one of :data:`~tactile_dsl.recording.FORMATS`; ``columns`` not a non-empty list
  of distinct names (the rows cannot be cut without it); in format 2, ``storage`` not a storage
  type per column (the chunks cannot be decoded without it); a column the caller needs missing;
  fewer usable rows than the caller needs (``min_rows``; zero rows is nothing to read).
- **A descriptive header field of the wrong type** (``primitives``, ``kinds``, ``dt``,
  ``units``, ``skill``, ``scene``, ``tool``, ... in :data:`HEADER_FIELDS`): dropped from the
  header, warned; the rows do not depend on it.
- **A partial last row** (format 1: fewer bytes than a row, as from a write cut short), **a
  torn last chunk** (format 2): ignored, warned with its byte offset.
- **A damaged chunk** (format 2: its checksum wrong, or not inflating to its rows): its rows
  skipped to the next chunk that verifies, warned with the bytes' offset and the rows lost
  (each chunk's head numbers its first row, so rows keep their numbers as written).
- **A row skipped** (it cannot be placed or attributed): t not finite; the primitive index not
  an integer in 0..n−1 (n the number of the header's primitives; 2³¹ when it names none;
  checked when the caller needs the column);
  a lone row whose t is ahead of the next row's while the rows either side of it are in order
  (one t gone wrong); then, t not greater than that of every row kept before it (time going
  back, as from a second writer interleaving its rows: the rows that carry the time line read
  so far on are kept).
- **A row kept, the field marked**: μ not 0 or 1 (checked when the caller needs it) is set to
  NaN; any other needed column not finite is kept as written (the CSV has it, the plot a gap;
  teaching refuses a demonstration with holes itself).

Only the columns a caller names in ``needs`` are checked (t always, when present): a damage
in a column a command does not use does not cost it rows.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .errors import TskillError
from .recording import FORMAT, FORMATS, RECORDING_NAME, Damage, Recording
from .recording_codec import DTYPES, ChunkCodec, decode_chunks

__all__ = [
    "HEADER_FIELDS",
    "MAX_HEADER_BYTES",
    "RecordingError",
    "read_recording",
    "resolve_recording_path",
]

MAX_PRIMITIVE_INDEX = 2**31 - 1  # the index bound when the header names no primitives
MAX_HEADER_BYTES = 1 << 20  # a header is a few kB; a line longer than this is no header


class RecordingError(TskillError):
    """A recording from which nothing usable can be read, and why."""


def _is_str(v: object) -> bool:
    return isinstance(v, str)


def _is_dict(v: object) -> bool:
    return isinstance(v, dict)


def _is_str_list(v: object) -> bool:
    return isinstance(v, list) and all(isinstance(x, str) for x in v)


def _is_str_dict(v: object) -> bool:
    return isinstance(v, dict) and all(isinstance(x, str) for x in v.values())


def _is_period(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) and v > 0


HEADER_FIELDS: dict[str, tuple[Callable[[object], bool], str]] = {
    "primitives": (_is_str_list, "a list of primitive ids"),
    "kinds": (_is_str_list, "a list of primitive kinds"),
    "dt": (_is_period, "a positive number of seconds (the control period)"),
    "units": (_is_str_dict, "an object of unit names"),
    "skill": (_is_str, "a string"),
    "skill_file": (_is_str, "a string"),
    "scene": (_is_str, "a string"),
    "backend": (_is_str, "a string"),
    "operator": (_is_str, "a string"),
    "frame_of_data": (_is_str, "a string"),
    "control": (_is_str, "a string"),
    "success_metric": (_is_str, "a string"),
    "settings": (_is_dict, "an object"),
    "task_frame": (_is_dict, "an object"),
    "tool": (_is_dict, "an object"),
    "gains": (_is_dict, "an object"),
}
"""The descriptive header fields, each with its check and what it should be: one of the wrong
type is dropped with a warning."""


def resolve_recording_path(run: str | Path) -> Path:
    """The recording file of ``run``: a run directory's :data:`RECORDING_NAME`, or ``run``
    (a directory named like a recording is kept, to be refused as one)."""
    p = Path(run)
    if p.is_dir() and ((p / RECORDING_NAME).exists() or p.suffix != Path(RECORDING_NAME).suffix):
        p = p / RECORDING_NAME
    if not p.exists():
        raise RecordingError(
            f"{run}: no recording there (expected {RECORDING_NAME} in a run directory)"
        )
    return p


def read_recording(run: str | Path, *, needs: Sequence[str] = (), min_rows: int = 0) -> Recording:
    """Read a recording (a run directory or the file): the rows that are good, the damage in
    ``Recording.damage`` (the rules: the module docstring).

    ``needs``: the columns the caller uses (missing ones refuse the file; their values are
    checked); ``min_rows``: fewer usable rows than this refuse it. Raises
    :class:`RecordingError` for a file from which nothing usable can be read."""
    path = resolve_recording_path(run)
    line, body = _read_file(path)
    header, damage = _check_header(path, line, needs)
    if header["format"] == FORMAT:
        data, numbers, body_damage = _decode_chunked(path, header, body, len(line))
    else:
        data, body_damage = _decode_rows(path, header, body, len(line))
        numbers = np.arange(len(data), dtype=np.int64)
    data, keep, row_damage = _check_rows(path, header, data, numbers, needs)
    row_damage = sorted(
        [*row_damage, *body_damage], key=lambda d: d.row if d.row is not None else -1
    )
    damage += row_damage
    good = data[keep]
    if len(good) < min_rows:
        raise RecordingError(_nothing_usable(path, len(data), len(good), min_rows, damage))
    return Recording(path, header, good, tuple(damage))


def _read_file(path: Path) -> tuple[bytes, bytes]:
    """The header line (with its end of line, when it has one) and the bytes after it."""
    if path.is_dir():
        raise RecordingError(f"{path}: a directory, not a recording file")
    if not path.is_file():
        raise RecordingError(f"{path}: not a regular file (a FIFO or a device?), not read")
    try:
        with open(path, "rb") as f:
            line = f.readline(MAX_HEADER_BYTES + 1)
            body = f.read()
    except OSError as exc:
        raise RecordingError(f"{path}: cannot read: {exc.strerror or exc}") from None
    return line, body


def _describe(v: object) -> str:
    """A header value as a message names it: its JSON type and, when short, the value."""
    kind = {
        bool: "a boolean",
        int: "a number",
        float: "a number",
        str: "a string",
        list: "a list",
        dict: "an object",
    }.get(type(v), "null")
    shown = json.dumps(v)
    return f"{kind} ({shown})" if len(shown) <= 40 else kind


def _check_header(
    path: Path, line: bytes, needs: Sequence[str]
) -> tuple[dict[str, Any], list[Damage]]:
    """The header, less its unusable descriptive fields (each a :class:`Damage`); raises for
    a header without which the rows cannot be read."""

    def refuse(where: str, message: str) -> RecordingError:
        return RecordingError(f"{path}: {where}: {message}")

    if not line:
        raise RecordingError(f"{path}: an empty file, not a tskill recording")
    if not line.startswith(b"{"):
        raise RecordingError(
            f"{path}: not a tskill recording (it does not begin with a JSON header line)"
        )
    if not line.endswith(b"\n"):
        if len(line) > MAX_HEADER_BYTES:
            raise refuse(
                "header", f"no end of line in its first {MAX_HEADER_BYTES} bytes: not a header"
            )
        raise refuse("header", f"truncated: the file ends {len(line)} bytes into the header line")
    try:
        text = line.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise refuse(
            "header", f"not UTF-8 text (byte {exc.start} is {line[exc.start]:#04x})"
        ) from None
    try:
        head = json.loads(text)
    except json.JSONDecodeError as exc:
        raise refuse("header", f"not valid JSON (column {exc.colno}: {exc.msg})") from None
    except RecursionError:
        raise refuse("header", "not a header (JSON nested too deeply)") from None
    if not isinstance(head, dict):
        raise refuse("header", f"{_describe(head)}, not a JSON object")
    fmt = head.get("format")
    if fmt not in FORMATS:
        what = "missing" if "format" not in head else f"{_describe(fmt)}"
        known = " or ".join(f"'{f}'" for f in FORMATS)
        raise refuse("header.format", f"{what}: not a tskill recording's format ({known})")
    cols = head.get("columns")
    if not isinstance(cols, list) or not cols:
        what = "missing" if "columns" not in head else _describe(cols)
        raise refuse("header.columns", f"{what}, expected a non-empty list of column names")
    for i, c in enumerate(cols):
        if not isinstance(c, str) or not c:
            raise refuse(f"header.columns.{i}", f"{_describe(c)}, expected a column name")
    seen: set[str] = set()
    for c in cols:
        if c in seen:
            raise refuse("header.columns", f"'{c}' appears twice")
        seen.add(c)
    if fmt == FORMAT:
        storage = head.get("storage")
        if (
            not isinstance(storage, list)
            or len(storage) != len(cols)
            or any(d not in DTYPES for d in storage)
        ):
            what = "missing" if "storage" not in head else _describe(storage)
            raise refuse(
                "header.storage",
                f"{what}, expected a list of {len(cols)} storage types "
                f"({' or '.join(DTYPES)}), one per column",
            )
    missing = [c for c in needs if c not in seen]
    if missing:
        raise refuse(
            "header.columns",
            f"no column{'s' if len(missing) > 1 else ''} {', '.join(missing)} (this command "
            f"needs {', '.join(needs)})",
        )
    damage = []
    for name, (ok, expected) in HEADER_FIELDS.items():
        if name in head and not ok(head[name]):
            damage.append(
                Damage(
                    str(path),
                    f"header.{name}",
                    f"{_describe(head[name])}, expected {expected}; ignored",
                )
            )
            del head[name]
    return head, damage


BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.intp]


def _num(v: float) -> str:
    """A value of a row as a message shows it (six significant digits; nan, inf as such)."""
    return f"{float(v):.6g}"


def _span(rows: npt.NDArray[np.integer]) -> str:
    """Rows by number: ``row 5``, ``rows 5..9``, ``12 rows from 5 to 40 (3 runs)``."""
    first, last, n = int(rows[0]), int(rows[-1]), len(rows)
    if n == 1:
        return f"row {first}"
    if last - first + 1 == n:
        return f"rows {first}..{last}"
    runs = 1 + int(np.count_nonzero(np.diff(rows) > 1))
    return f"{n} rows from {first} to {last} ({runs} runs)"


def _decode_rows(
    path: Path, header: dict[str, Any], body: bytes, offset: int
) -> tuple[npt.NDArray[np.float64], list[Damage]]:
    """Format 1: the float64 rows of ``body`` (which begins at byte ``offset`` of the file),
    and a partial last row as damage."""
    ncol = len(header["columns"])
    width = 8 * ncol  # bytes per row: little-endian float64
    n = len(body) // width
    data = np.frombuffer(body, dtype="<f8", count=n * ncol).reshape(n, ncol).astype(np.float64)
    found = []
    tail = len(body) - n * width
    if tail:
        found.append(
            Damage(
                str(path),
                f"row {n}",
                f"the last {tail} bytes (from byte {offset + n * width}) are a partial row "
                f"(a row is {width} bytes), ignored",
                n,
                1,
            )
        )
    return data, found


def _decode_chunked(
    path: Path, header: dict[str, Any], body: bytes, offset: int
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64], list[Damage]]:
    """Format 2: the rows of the chunks of ``body`` (which begins at byte ``offset`` of the
    file) that verify, their numbers as written, and each span that does not as damage."""
    got = decode_chunks(ChunkCodec(header["storage"]), body)
    found = []
    for s in got.damage:
        held = "the rows in it" if s.rows is None else f"its {s.rows} row{'s' * (s.rows != 1)}"
        if s.torn:
            what = (
                f"the last {s.length} bytes (from byte {offset + s.start}) are an incomplete "
                f"chunk ({s.why}), as a write cut short leaves; {held} ignored"
            )
        else:
            what = (
                f"{s.length} bytes from byte {offset + s.start} are not a chunk that reads "
                f"({s.why}); {held} skipped"
            )
        found.append(Damage(str(path), f"row {s.at_row}", what, s.at_row, s.rows or 0))
    return got.rows, got.numbers, found


def _check_rows(
    path: Path,
    header: dict[str, Any],
    data: npt.NDArray[np.float64],
    numbers: npt.NDArray[np.int64],
    needs: Sequence[str],
) -> tuple[npt.NDArray[np.float64], BoolArray, list[Damage]]:
    """A mask of the rows of ``data`` to keep and the damage found, rows named by ``numbers``
    (each row's number as written); marked fields are marked in ``data`` (its own copy)."""
    cols: list[str] = header["columns"]
    n = len(data)
    keep = np.ones(n, dtype=bool)
    found: list[Damage] = []

    def report(bad: BoolArray, what: Callable[[int], str], done: str) -> None:
        rows = np.flatnonzero(bad)
        if len(rows):
            i = int(rows[0])
            named = numbers[rows]
            first = int(named[0])
            found.append(
                Damage(
                    str(path), f"row {first}", f"{what(i)}; {_span(named)} {done}", first, len(rows)
                )
            )

    if "t" in cols:
        t = data[:, cols.index("t")]
        bad = ~np.isfinite(t)
        report(bad, lambda i: f"t is {_num(t[i])}, not a time", "skipped")
        keep &= ~bad
    if "primitive" in needs:
        p = data[:, cols.index("primitive")]
        ids = header.get("primitives")
        # without the header's list, no index beyond the int32 range (a value a float holds but
        # an index cannot be: 1e19 would wrap round when made an int)
        count = len(ids) if isinstance(ids, list) else MAX_PRIMITIVE_INDEX + 1
        with np.errstate(invalid="ignore"):
            integral = np.isfinite(p) & (p == np.round(p))
            bad = keep & ~(integral & (p >= 0) & (p < (count or np.inf)))

        def prim_message(i: int) -> str:
            v = float(p[i])
            shown = str(int(v)) if v.is_integer() else _num(v)
            if not v.is_integer():
                return f"primitive index {shown} is not an integer"
            return f"primitive index {shown} outside 0..{count - 1}"

        report(bad, prim_message, "skipped")
        keep &= ~bad
    if "t" in cols and n:
        t = data[:, cols.index("t")]
        # a lone row ahead of its successor while its neighbours are in order (one t gone
        # wrong): that row is skipped, not all the rows that follow it
        idx = np.flatnonzero(keep)
        tk = t[idx]
        lone = np.zeros(len(idx), dtype=bool)
        if len(idx) >= 3:
            lone[1:-1] = (tk[1:-1] > tk[2:]) & (tk[:-2] < tk[2:])
            lone[0] = tk[0] > tk[1] and tk[1] < tk[2]
        bad = np.zeros(n, dtype=bool)
        bad[idx[lone]] = True
        following = np.full(n, np.nan)  # the t of the next row still kept
        following[idx[:-1]] = tk[1:]
        report(
            bad,
            lambda i: f"t = {_num(t[i])} s, ahead of the next row's {_num(following[i])} s",
            "skipped",
        )
        keep &= ~bad
        kept_t = np.where(keep, t, -np.inf)
        before = np.concatenate(([-np.inf], np.maximum.accumulate(kept_t)[:-1]))
        bad = keep & (t <= before)
        report(
            bad,
            lambda i: (
                f"t = {_num(t[i])} s after {_num(before[i])} s: time goes back (a second "
                "writer's rows?)"
            ),
            "skipped",
        )
        keep &= ~bad
    if "mu" in needs:
        j = cols.index("mu")
        mu = data[:, j]
        bad = keep & ~((mu == 0.0) | (mu == 1.0))
        report(bad, lambda i: f"μ (mu) is {_num(mu[i])}, not 0 or 1", "kept with μ marked NaN")
        data[bad, j] = np.nan
    checked = [c for c in dict.fromkeys(needs) if c not in ("t", "primitive", "mu")]
    if checked and n:
        at = [cols.index(c) for c in checked]
        nonfinite = ~np.isfinite(data[:, at]) & keep[:, None]
        holes: BoolArray = np.asarray(nonfinite.any(axis=1))

        def value_message(i: int) -> str:
            named = [checked[k] for k in np.flatnonzero(nonfinite.any(axis=0))]
            k = int(np.argmax(nonfinite[i]))
            value = f"{checked[k]} is {_num(data[i, at[k]])}"
            return value if len(named) == 1 else f"{value} (non-finite: {', '.join(named)})"

        report(holes, value_message, "kept as written")
    found.sort(key=lambda d: d.row if d.row is not None else -1)
    return data, keep, found


def _nothing_usable(path: Path, rows: int, usable: int, min_rows: int, damage: list[Damage]) -> str:
    """The refusal of a file with too few usable rows, with what was found damaged."""
    if rows == 0:
        what = "no complete row after the header" if damage else "no rows (only a header)"
        head = f"{path}: {what}: nothing to read"
    elif usable == 0:
        head = f"{path}: none of its {rows} rows is usable"
    else:
        head = f"{path}: {usable} usable row(s) of {rows}, fewer than the {min_rows} needed"
    return "\n".join([head, *(d.format() for d in damage)])
