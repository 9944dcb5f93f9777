"""The chunks of a recording in format 2 (:data:`~tactile_dsl.recording.FORMAT`): rows stored
losslessly where ``tskill export`` reads them and in float32 where it does not, delta-coded,
byte-shuffled and deflated, each chunk checksummed so that a torn or damaged one is found.

A chunk is a 24-byte head, then its payload::

    magic b"tsrc" | first row: uint64 | rows: uint32 | payload bytes: uint32 | CRC-32: uint32

(little-endian). The first row is the chunk's first row's number among all the rows written
(from 0), so that rows lost to damage are counted and the rows after it keep their numbers.
The CRC-32 covers the three fields before it and the payload. The payload is the zlib
stream of the chunk's columns, column by column in the header's order within two groups, the
float64 columns first, then the float32 ones. Each column is the integer view of its values
(int64 for float64, int32 for float32) differenced along the rows (the first row against zero,
so that each chunk decodes alone; the arithmetic wraps, so the coding is exact for every bit
pattern, NaN and infinities too), and each group's bytes are shuffled (all first bytes, then
all second bytes, ...): slowly varying signals leave long runs of equal high bytes, which
deflate well.

A float32 column keeps 24 bits of its values (a relative error ≤ 2⁻²⁴ ≈ 6e-8; values beyond
float32's range become infinities).
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = [
    "CHUNK_HEAD",
    "DTYPES",
    "MAGIC",
    "MAX_CHUNK_ROWS",
    "ChunkCodec",
    "ChunkDamage",
    "DecodedChunks",
    "decode_chunks",
]

MAGIC = b"tsrc"
CHUNK_HEAD = struct.Struct("<4sQIII")  # magic, first row, rows, payload bytes, CRC-32
_COUNTS = struct.Struct("<QII")  # the fields the CRC covers, with the payload
RESCAN_BUDGET = 4  # a damaged body's search for chunks checks at most this many times its bytes
MAX_CHUNK_ROWS = 1 << 16  # a writer's chunks are far smaller; a larger count is damage
DTYPES = ("f8", "f4")  # the storage types a column may have
ZLIB_LEVEL = 1  # the fastest level: most of the gain is the shuffle's, not deflate's effort

FloatArray = npt.NDArray[np.float64]


class ChunkCodec:
    """Encodes rows of ``len(dtypes)`` float64 columns into chunks and decodes them back.

    ``dtypes``: each column's storage type, ``"f8"`` (exact) or ``"f4"``."""

    def __init__(self, dtypes: Sequence[str]) -> None:
        bad = [d for d in dtypes if d not in DTYPES]
        if bad or not dtypes:
            raise ValueError(f"column storage types must be {' or '.join(DTYPES)}, got {bad}")
        self.dtypes = tuple(dtypes)
        self.f8 = np.array([i for i, d in enumerate(dtypes) if d == "f8"], dtype=np.intp)
        self.f4 = np.array([i for i, d in enumerate(dtypes) if d == "f4"], dtype=np.intp)
        self.row_bytes = 8 * len(self.f8) + 4 * len(self.f4)  # of the payload, once inflated

    def encode(self, rows: FloatArray, first_row: int) -> bytes:
        """The chunk (head and payload) of ``rows`` (n, columns), 1 ≤ n ≤ MAX_CHUNK_ROWS, the
        first of them row number ``first_row``."""
        n = len(rows)
        if not 1 <= n <= MAX_CHUNK_ROWS:
            raise ValueError(f"a chunk holds 1..{MAX_CHUNK_ROWS} rows, not {n}")
        parts = []
        if len(self.f8):
            parts.append(_delta_shuffle(rows[:, self.f8].view(np.int64), 8))
        if len(self.f4):
            with np.errstate(all="ignore"):  # beyond float32's range: an infinity, as stated
                narrow = rows[:, self.f4].astype("<f4")
            parts.append(_delta_shuffle(narrow.view(np.int32), 4))
        payload = zlib.compress(b"".join(parts), ZLIB_LEVEL)
        counts = _COUNTS.pack(first_row, n, len(payload))
        crc = zlib.crc32(payload, zlib.crc32(counts))
        return MAGIC + counts + struct.pack("<I", crc) + payload

    def decode(self, rows: int, payload: bytes) -> FloatArray | None:
        """The (rows, columns) float64 rows of a verified payload, None when it does not inflate
        to their size."""
        try:
            raw = zlib.decompress(payload)
        except zlib.error:
            return None
        if len(raw) != rows * self.row_bytes:
            return None
        out = np.empty((rows, len(self.dtypes)))
        cut = 8 * rows * len(self.f8)
        if len(self.f8):
            out[:, self.f8] = _unshuffle_sum(raw[:cut], rows, len(self.f8), np.int64).view("<f8")
        if len(self.f4):
            out[:, self.f4] = _unshuffle_sum(raw[cut:], rows, len(self.f4), np.int32).view("<f4")
        return out


def _delta_shuffle(values: npt.NDArray[np.signedinteger], width: int) -> bytes:
    """(n, k) integers of ``width`` bytes: differenced along n, column-major, bytes shuffled."""
    d = np.diff(values, axis=0, prepend=np.zeros((1, values.shape[1]), values.dtype))
    by_column = np.ascontiguousarray(d.T).astype(d.dtype.newbyteorder("<"), copy=False)
    return by_column.view(np.uint8).reshape(-1, width).T.tobytes()


def _unshuffle_sum(
    raw: bytes, rows: int, cols: int, kind: type[np.int64] | type[np.int32]
) -> npt.NDArray[np.signedinteger]:
    """The inverse of :func:`_delta_shuffle`: (rows, cols) integers (little-endian)."""
    width = np.dtype(kind).itemsize
    planes = np.frombuffer(raw, dtype=np.uint8).reshape(width, rows * cols)
    ints = np.ascontiguousarray(planes.T).view(np.dtype(kind).newbyteorder("<"))
    summed: npt.NDArray[np.signedinteger] = np.cumsum(ints.reshape(cols, rows), axis=1, dtype=kind)
    return summed.T


@dataclass(frozen=True, slots=True)
class ChunkDamage:
    """Bytes of a chunked body that did not decode: from byte ``start`` (of the body) for
    ``length`` bytes, ``why`` what was wrong with the first of them; ``at_row`` the number of
    the first row they held; ``rows`` how many (from the chunks either side of them), None
    when not known (damage to the end of a body whose last head cannot be trusted); ``torn``
    when they are a last chunk cut short (a write that did not finish)."""

    start: int
    length: int
    at_row: int
    rows: int | None
    why: str
    torn: bool


@dataclass(frozen=True, slots=True)
class DecodedChunks:
    """The rows of a body's verified chunks in file order, each row's number (as written),
    and the spans that did not decode."""

    rows: FloatArray
    numbers: npt.NDArray[np.int64]
    damage: tuple[ChunkDamage, ...]


@dataclass(frozen=True, slots=True)
class _Good:
    first: int
    rows: FloatArray
    size: int


@dataclass(frozen=True, slots=True)
class _Bad:
    why: str
    declared: int | None  # the rows its head declares, when the head is whole; else None
    cut_short: bool  # a head or payload running past the body's end


def decode_chunks(codec: ChunkCodec, body: bytes) -> DecodedChunks:
    """The rows of every chunk of ``body`` that verifies (in file order) and the spans that do
    not. A chunk that fails its check is skipped to the next chunk head that verifies; the
    search checks at most :data:`RESCAN_BUDGET` times the body's bytes (a body made to hold
    chunk heads everywhere stays linear), after which the rest is one damaged span."""
    pieces: list[FloatArray] = []
    numbers: list[npt.NDArray[np.int64]] = []
    damage: list[ChunkDamage] = []
    budget = [RESCAN_BUDGET * len(body) + (1 << 20)]
    pos, expected, end = 0, 0, len(body)
    bad_at: tuple[int, _Bad] | None = None  # the open damaged span: its start, its first fault

    def close_span(stop: int, next_first: int | None) -> None:
        assert bad_at is not None
        start, first_bad = bad_at
        if next_first is not None:
            rows: int | None = max(next_first - expected, 0)
        else:
            rows = first_bad.declared
        torn = next_first is None and first_bad.cut_short
        damage.append(ChunkDamage(start, stop - start, expected, rows, first_bad.why, torn))

    while pos < end:
        got = _chunk_at(codec, body, pos, None)
        if isinstance(got, _Good):
            if bad_at is not None:
                close_span(pos, got.first)
                bad_at = None
            pieces.append(got.rows)
            numbers.append(np.arange(got.first, got.first + len(got.rows), dtype=np.int64))
            expected = got.first + len(got.rows)
            pos += got.size
            continue
        if bad_at is None:
            bad_at = (pos, got)
        pos = _next_chunk(codec, body, pos + 1, budget)
    if bad_at is not None:
        close_span(end, None)
    width = len(codec.dtypes)
    return DecodedChunks(
        np.concatenate(pieces) if pieces else np.empty((0, width)),
        np.concatenate(numbers) if numbers else np.empty(0, dtype=np.int64),
        tuple(damage),
    )


def _chunk_at(codec: ChunkCodec, body: bytes, pos: int, budget: list[int] | None) -> _Good | _Bad:
    """The chunk at ``pos`` or what is wrong with it; ``budget``: bytes a checksum may still
    cost (None: no limit), decreased by what this one costs."""
    left = len(body) - pos
    if left < CHUNK_HEAD.size:
        cut = body[pos : pos + 4] == MAGIC[: min(left, 4)]
        return _Bad(f"less than its {CHUNK_HEAD.size}-byte head", None, cut)
    magic, first, rows, size, crc = CHUNK_HEAD.unpack_from(body, pos)
    if magic != MAGIC:
        return _Bad("no chunk head", None, False)
    if not 1 <= rows <= MAX_CHUNK_ROWS or size > max(rows * codec.row_bytes * 2, 1024):
        return _Bad(f"a head of {rows} rows in {size} bytes, not a chunk's", None, False)
    start = pos + CHUNK_HEAD.size
    if start + size > len(body):
        return _Bad(f"{len(body) - start} of its {size} bytes", rows, True)
    if budget is not None:
        if budget[0] < size:
            return _Bad("not searched further", None, False)
        budget[0] -= size
    payload = body[start : start + size]
    if zlib.crc32(payload, zlib.crc32(body[pos + 4 : pos + 20])) != crc:
        return _Bad("its checksum does not match", rows, False)
    out = codec.decode(rows, payload)
    if out is None:
        return _Bad("it does not inflate to its rows", rows, False)
    return _Good(first, out, CHUNK_HEAD.size + size)


def _next_chunk(codec: ChunkCodec, body: bytes, pos: int, budget: list[int]) -> int:
    """The offset of the next chunk at or after ``pos`` that verifies, or the body's end (also
    once ``budget`` is spent)."""
    while True:
        at = body.find(MAGIC, pos)
        if at < 0 or budget[0] <= 0:
            return len(body)
        if isinstance(_chunk_at(codec, body, at, budget), _Good):
            return at
        pos = at + 1
