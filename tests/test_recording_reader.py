"""The defensive reader, through the commands that read recordings: one real recording (a short
teleoperated demonstration, recorded once), damaged copies of it, and for each what `tskill
export`, `plot` and `teach` do: the exit code, a message naming the damage and its row, never a
traceback, and the good rows read back equal to the original's."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from tactile_dsl.cli.app import app
from typer.testing import CliRunner

from tactile_dsl.plot import PLOT_COLUMNS
from tactile_dsl.recording import CSV_COLUMNS
from tactile_dsl.recording_reader import RecordingError, read_recording
from tactile_dsl.teach.record import record

from .conftest import ROOT

DEMO = ROOT / "demos" / "lever.operator.yaml"  # about 10 s simulated, 10 000 rows


@dataclass(frozen=True)
class Original:
    path: Path
    line: bytes  # the header line, with its end of line
    header: dict[str, Any]
    data: np.ndarray  # (rows, columns)

    def col(self, name: str) -> int:
        return list(self.header["columns"]).index(name)


@pytest.fixture(scope="module")
def original(tmp_path_factory: pytest.TempPathFactory) -> Original:
    out = tmp_path_factory.mktemp("lever-demo")
    record(DEMO, out)
    path = out / "recording.tsrec"
    rec = read_recording(path)
    assert rec.damage == ()
    # the damaged copies are made in format 1 (float64 rows, byte for byte), whose rows the
    # reader checks as it checks format 2's once decoded (chunk damage: tests/test_recording.py)
    header = {**rec.header, "format": "tskill-recording/1"}
    del header["storage"]
    data = rec.data.copy()
    assert len(header["primitives"]) == 7 and len(data) > 10_000
    return Original(path, _line(header), header, data)


def _line(header: dict[str, Any]) -> bytes:
    return json.dumps(header).encode("utf-8") + b"\n"


@dataclass(frozen=True)
class Case:
    """A damaged copy: its bytes from the original, the exit code of `tskill export`, what its
    message says, and the rows that read back (None: nothing is read)."""

    make: Callable[[Original], bytes]
    exit_code: int
    says: tuple[str, ...]
    rows: Callable[[Original], np.ndarray] | None = None


def _with_rows(o: Original, data: np.ndarray, tail: bytes = b"") -> bytes:
    return o.line + data.astype("<f8").tobytes() + tail


def _set(column: str, rows: slice | int, value: float) -> Callable[[Original], bytes]:
    def make(o: Original) -> bytes:
        d = o.data.copy()
        d[rows, o.col(column)] = value
        return _with_rows(o, d)

    return make


def _header(**fields: object) -> Callable[[Original], bytes]:
    def make(o: Original) -> bytes:
        return _line({**o.header, **fields}) + o.data.tobytes()

    return make


def _without(column: str) -> Callable[[Original], bytes]:
    def make(o: Original) -> bytes:
        cols = [c for c in o.header["columns"] if c != column]
        keep = [o.col(c) for c in cols]
        return _line({**o.header, "columns": cols}) + o.data[:, keep].tobytes()

    return make


def _interleaved(o: Original) -> bytes:
    """Two writers' rows in chunks of 100, the second started at t = 0 over the first's first
    2000 rows (each chunk of the second as the first's chunk before it)."""
    a = o.data
    chunks = []
    for k in range(0, 2000, 100):
        chunks += [a[k : k + 100], a[k : k + 100]]
    return _with_rows(o, np.concatenate([*chunks, a[2000:]]))


def _deleted(rows: slice | int) -> Callable[[Original], np.ndarray]:
    return lambda o: np.delete(o.data, rows, axis=0)


def _all(o: Original) -> np.ndarray:
    return o.data


def _marked(column: str, rows: slice) -> Callable[[Original], np.ndarray]:
    """The original rows with NaN in ``column`` at ``rows``."""

    def rows_(o: Original) -> np.ndarray:
        d = o.data.copy()
        d[rows, o.col(column)] = np.nan
        return d

    return rows_


def _not_utf8(o: Original) -> bytes:
    text = o.line.replace(b'"scene": "lever"', b'"scene": "lev\xe9r"')
    assert text != o.line
    return text + o.data.tobytes()


CASES: dict[str, Case] = {
    "columns a number": Case(
        _header(columns=3), 1, ("header.columns", "a number (3)", "list of column names")
    ),
    "primitives a number": Case(
        _header(primitives=7), 0, ("header.primitives", "a number (7)", "ignored"), _all
    ),
    "dt a string": Case(
        _header(dt="0.001"), 0, ("header.dt", 'a string ("0.001")', "ignored"), _all
    ),
    "no mu column": Case(
        _without("mu"),
        1,
        (
            "header.columns",
            "no column mu",
        ),
    ),
    "no force column": Case(_without("fz"), 1, ("header.columns", "no column fz")),
    "no t column": Case(_without("t"), 1, ("header.columns", "no column t")),
    "header not UTF-8": Case(_not_utf8, 1, ("header", "not UTF-8", "0xe9")),
    "primitive index 7": Case(
        _set("primitive", slice(1234, 1301), 7),
        0,
        ("row 1234: warning: primitive index 7 outside 0..6; rows 1234..1300 skipped",),
        _deleted(slice(1234, 1301)),
    ),
    "primitive index negative": Case(
        _set("primitive", 50, -1),
        0,
        ("row 50: warning: primitive index -1 outside 0..6; row 50 skipped",),
        _deleted(50),
    ),
    "primitive index not an integer": Case(
        _set("primitive", 60, 1.5),
        0,
        ("row 60: warning: primitive index 1.5 is not an integer; row 60 skipped",),
        _deleted(60),
    ),
    "NaN in mu": Case(
        _set("mu", slice(500, 510), np.nan),
        0,
        ("row 500: warning: μ (mu) is nan, not 0 or 1; rows 500..509 kept with μ marked NaN",),
        _marked("mu", slice(500, 510)),
    ),
    "NaN in t": Case(
        _set("t", 70, np.nan),
        0,
        ("row 70: warning: t is nan, not a time; row 70 skipped",),
        _deleted(70),
    ),
    "NaN in the force": Case(
        _set("fz", slice(80, 83), np.nan),
        0,
        ("row 80: warning: fz is nan; rows 80..82 kept as written",),
        _marked("fz", slice(80, 83)),  # as written
    ),
    "one t far ahead": Case(
        _set("t", 300, 1e100),
        0,
        ("row 300: warning: t = 1e+100 s, ahead of the next row's 0.301 s; row 300 skipped",),
        _deleted(300),
    ),
    "partial final row": Case(
        lambda o: _with_rows(o, o.data, o.data[0].tobytes()[:37]),
        0,
        ("warning: the last 37 bytes", "are a partial row", "ignored"),
        _all,
    ),
    "header truncated": Case(
        lambda o: o.line[:200], 1, ("header: truncated: the file ends 200 bytes into",)
    ),
    "header only": Case(lambda o: o.line, 1, ("no rows (only a header): nothing to read",)),
    "time going back (two writers)": Case(
        _interleaved,
        0,
        ("row 100: warning: t = 0 s after 0.099 s: time goes back", "2000 rows from 100 to 3999"),
        _all,
    ),
    "empty file": Case(lambda o: b"", 1, ("an empty file, not a tskill recording",)),
    "not a recording": Case(
        lambda o: (o.path.parent / "plot.png").read_bytes(), 1, ("not a tskill recording",)
    ),
    "header not JSON": Case(
        lambda o: b'{"format": tskill}\n' + o.data.tobytes(), 1, ("header: not valid JSON",)
    ),
    "unknown format": Case(
        _header(format="other/2"),
        1,
        ("header.format", "other/2", "'tskill-recording/1' or 'tskill-recording/2'"),
    ),
    "format 2 without storage types": Case(
        _header(format="tskill-recording/2"),
        1,
        ("header.storage", "missing", "storage types (f8 or f4), one per column"),
    ),
    "every row damaged": Case(
        _set("primitive", slice(None), 9),
        1,
        ("none of its", "rows is usable", "primitive index 9 outside 0..6"),
    ),
}


def _equal_rows(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and bool(np.array_equal(a, b, equal_nan=True))


@pytest.fixture(scope="module")
def damaged(original: Original, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    base = tmp_path_factory.mktemp("damaged")
    out = {}
    for i, (name, case) in enumerate(CASES.items()):
        path = base / f"{i:02d}.tsrec"
        path.write_bytes(case.make(original))
        out[name] = path
    return out


@pytest.mark.parametrize("name", list(CASES))
def test_export_reads_what_is_good_and_names_the_damage(
    name: str, original: Original, damaged: dict[str, Path], tmp_path: Path
) -> None:
    case, path = CASES[name], damaged[name]
    csv = tmp_path / "out.csv"
    result = CliRunner().invoke(app, ["export", str(path), "--csv", str(csv)])
    assert result.exit_code == case.exit_code, result.output
    assert "Traceback" not in result.output
    for fragment in case.says:
        assert fragment in result.stderr, result.stderr
    assert str(path) in result.stderr
    if case.rows is None:
        assert not csv.exists()
        with pytest.raises(RecordingError):
            read_recording(path, needs=CSV_COLUMNS, min_rows=1)
        return
    expected = case.rows(original)
    assert _equal_rows(read_recording(path, needs=CSV_COLUMNS).data, expected)
    lines = csv.read_text(encoding="utf-8").splitlines()
    assert len(lines) == len(expected) + 1
    assert result.stderr.splitlines()[-1] == f"wrote {len(expected)} rows to {csv}"


def test_a_sound_recording_reads_without_a_warning(original: Original, tmp_path: Path) -> None:
    result = CliRunner().invoke(app, ["export", str(original.path), "--csv", str(tmp_path / "c")])
    assert result.exit_code == 0 and result.stderr.count("\n") == 1, result.stderr
    rec = read_recording(original.path, needs=CSV_COLUMNS)
    assert rec.damage == () and _equal_rows(rec.data, original.data)


def test_the_damage_names_its_first_row_and_count(damaged: dict[str, Path]) -> None:
    (d,) = read_recording(damaged["primitive index 7"], needs=("primitive",)).damage
    assert (d.where, d.row, d.rows) == ("row 1234", 1234, 67)
    # a command that does not use the primitive column loses no row to it
    assert read_recording(damaged["primitive index 7"], needs=("t", "x")).damage == ()


def test_a_directory_is_not_a_recording(tmp_path: Path) -> None:
    run = tmp_path / "run"
    (run / "recording.tsrec").mkdir(parents=True)
    for target in (run, run / "recording.tsrec"):
        result = CliRunner().invoke(app, ["export", str(target), "--csv", str(tmp_path / "c")])
        assert result.exit_code == 1 and "Traceback" not in result.output
        assert f"{run / 'recording.tsrec'}: a directory, not a recording file" in result.stderr
    result = CliRunner().invoke(app, ["export", str(tmp_path), "--csv", str(tmp_path / "c")])
    assert result.exit_code == 1 and "no recording there" in result.stderr


PLOTTED = (
    "primitive index 7",
    "NaN in mu",
    "NaN in the force",
    "time going back (two writers)",
    "primitives a number",
    "no mu column",
    "header only",
)


@pytest.mark.parametrize("name", PLOTTED)
def test_plot_reads_what_is_good_and_names_the_damage(
    name: str, original: Original, damaged: dict[str, Path], tmp_path: Path
) -> None:
    case, path = CASES[name], damaged[name]
    out = tmp_path / "plot.svg"
    result = CliRunner().invoke(app, ["plot", str(path), "-o", str(out)])
    assert result.exit_code == case.exit_code, result.output
    assert "Traceback" not in result.output
    for fragment in case.says:
        assert fragment in result.stderr, result.stderr
    assert out.exists() == (case.rows is not None)
    if case.rows is not None:
        rec = read_recording(path, needs=PLOT_COLUMNS)
        assert _equal_rows(rec.data, case.rows(original))


def test_plot_refuses_a_single_row(original: Original, tmp_path: Path) -> None:
    path = tmp_path / "one.tsrec"
    path.write_bytes(_with_rows(original, original.data[:1]))
    result = CliRunner().invoke(app, ["plot", str(path), "-o", str(tmp_path / "p.png")])
    assert result.exit_code == 1 and "Traceback" not in result.output
    assert f"{path}: 1 usable row(s) of 1, fewer than the 2 needed" in result.stderr


# teach reads t, the pose and the wrench: damage in the primitive or μ columns costs it nothing;
# rows it skips leave a gap it refuses to teach across, unless they were a second writer's
TAUGHT = {
    "partial final row": (0, ("the last 37 bytes",)),
    "time going back (two writers)": (0, ("row 100: warning: t = 0 s after 0.099 s",)),
    "primitive index 7": (0, ()),
    "NaN in mu": (0, ()),
    "NaN in t": (0, ("row 70: warning: t is nan",)),  # one 2 ms step: no gap, resampled
    "NaN in the force": (1, ("row 80: warning: fz is nan", "not finite (NaN or inf)")),
    "no force column": (1, ("header.columns", "no column fz")),
    "header not UTF-8": (1, ("not UTF-8",)),
    "header only": (1, ("no rows",)),
}


@pytest.mark.parametrize("name", list(TAUGHT))
def test_teach_reads_what_is_good_and_names_the_damage(
    name: str, damaged: dict[str, Path], tmp_path: Path
) -> None:
    code, says = TAUGHT[name]
    path = damaged[name]
    out = tmp_path / "taught.yaml"
    result = CliRunner().invoke(app, ["teach", str(path), "-o", str(out)])
    assert result.exit_code == code, result.output
    assert "Traceback" not in result.output
    for fragment in says:
        assert fragment in result.stderr, result.stderr
    if not says:
        assert "warning" not in result.stderr, result.stderr
    assert out.exists() == (code == 0)


def test_an_index_beyond_int32_without_the_headers_list_is_skipped_not_wrapped(
    original: Original, tmp_path: Path
) -> None:
    """Without ``primitives`` in the header the index has no list to be checked against; a
    value a float holds but an index cannot (1e19 wraps round when made an int) is skipped."""
    header = {k: v for k, v in original.header.items() if k != "primitives"}
    d = original.data.copy()
    d[500, original.col("primitive")] = 1e19
    path = tmp_path / "r.tsrec"
    path.write_bytes(_line(header) + d.astype("<f8").tobytes())
    result = CliRunner().invoke(app, ["plot", str(path), "-o", str(tmp_path / "p.png")])
    assert result.exit_code == 0, result.output
    assert "row 500: warning: primitive index 1" in result.stderr
    assert "outside 0..2147483647; row 500 skipped" in result.stderr


def test_a_finite_value_too_large_to_draw_is_refused_by_plot_and_teach(
    original: Original, tmp_path: Path
) -> None:
    d = original.data.copy()
    d[300, original.col("x")] = 1e308
    path = tmp_path / "r.tsrec"
    path.write_bytes(_with_rows(original, d))
    result = CliRunner().invoke(app, ["plot", str(path), "-o", str(tmp_path / "p.png")])
    assert result.exit_code == 1 and "Traceback" not in result.output, result.output
    assert "row 300: x = 1e+308 cannot be drawn" in result.output
    taught = CliRunner().invoke(app, ["teach", str(path), "-o", str(tmp_path / "t.yaml")])
    assert taught.exit_code == 1 and "Traceback" not in taught.output, taught.output
    assert not (tmp_path / "t.yaml").exists()
