"""Reading a skill file: bytes -> text -> YAML data, with the line and column of every node.

PyYAML composes the node graph (which carries marks); we then build plain Python data from it
ourselves, recording for each dotted path the position of its value and of its key. That is what
lets a pydantic error location such as ``primitives.1.force.wrench`` be printed as
``skills/x.yaml:14:9``. Duplicate keys, which PyYAML silently accepts (last one wins), are
reported here, as are the failure modes of reading: missing file, binary or non-UTF-8 content,
an empty file, an oversized file, tabs, and malformed YAML.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import re
import stat
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from yaml.constructor import SafeConstructor
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from ..errors import Problem, SkillFileError

__all__ = [
    "MAX_PRIMITIVES",
    "MAX_SKILL_FILE_BYTES",
    "Position",
    "SourceDocument",
    "load_source",
    "parse_source_text",
]

MAX_SKILL_FILE_BYTES = 1 << 20  # 1 MiB: a skill with learned weights is a few kB
MAX_PRIMITIVES = 256  # a skill is a few P1-P3 blocks; a taught one from many demonstrations, tens
_MAX_NODES = 200_000  # guards against alias expansion ("billion laughs")
_MAX_DEPTH = 64  # a skill file nests about 8 levels deep

Path_ = tuple[str | int, ...]


@dataclass(frozen=True, slots=True)
class Position:
    """Where a value (and, for a mapping entry, its key) starts; 1-based line and column."""

    line: int
    column: int
    key_line: int
    key_column: int


@dataclass(frozen=True, slots=True)
class SourceDocument:
    """The data of a YAML file and the position of every node in it."""

    path: str
    text: str
    data: Any
    positions: dict[Path_, Position]
    sha256: str = ""  # of the file's bytes as read
    warnings: tuple[Problem, ...] = ()  # what the reading found doubtful (YAML 1.1 numbers)

    def position(self, loc: Path_, *, key: bool = False) -> tuple[int, int]:
        """Line and column of the deepest node on ``loc`` that exists in the file.

        Parts of ``loc`` that are not keys or indices of the data (pydantic adds the tag of a
        discriminated union, or a type name, to its locations) are skipped.
        """
        full = self.data_path(loc)
        path = full
        while path and path not in self.positions:
            path = path[:-1]
        pos = self.positions.get(path)
        if pos is None:
            return (1, 1)
        if key and path == full:
            return (pos.key_line, pos.key_column)
        return (pos.line, pos.column)

    def data_path(self, loc: Path_) -> Path_:
        """``loc`` with the parts that do not walk through the data dropped.

        Pydantic puts the tag of a discriminated union, or a type name, into its locations;
        those are skipped. A last part that is not in the data (a missing field) is kept.
        """
        node: Any = self.data
        out: list[str | int] = []
        for i, part in enumerate(loc):
            in_dict = isinstance(node, dict) and part in node
            in_list = isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node)
            if in_dict or in_list:
                node = node[part]
                out.append(part)
            elif i == len(loc) - 1 and isinstance(part, str) and "[" not in part:
                out.append(part)
            elif not isinstance(node, dict | list):
                break
        return tuple(out)

    def problem(
        self, loc: Path_, message: str, *, key: bool = False, warning: bool = False
    ) -> Problem:
        line, col = self.position(loc, key=key)
        return Problem(
            self.path,
            line,
            col,
            self.data_path(loc) if loc else (),
            message,
            "warning" if warning else "error",
        )


def _fail(path: str, message: str, line: int = 0, column: int = 0) -> SkillFileError:
    return SkillFileError([Problem(path, line, column, (), message)])


def load_source(path: str | Path) -> SourceDocument:
    """Read and parse a skill file; raises :class:`SkillFileError` for every reading problem.

    Only a regular file is read (a directory, a FIFO or a device is refused before it is
    opened, so that reading never blocks), and at most :data:`MAX_SKILL_FILE_BYTES` + 1 bytes of
    it (a file that grows while it is read is still refused by its size)."""
    shown = str(path)
    p = Path(path)
    try:
        mode = p.stat().st_mode
        if stat.S_ISDIR(mode):
            raise _fail(shown, "is a directory, not a skill file")
        if not stat.S_ISREG(mode):
            kind = "a named pipe (FIFO)" if stat.S_ISFIFO(mode) else "a device or socket"
            raise _fail(shown, f"is {kind}, not a regular file; give the skill file itself")
        size = p.stat().st_size
        if size <= MAX_SKILL_FILE_BYTES:
            with p.open("rb") as f:
                raw = f.read(MAX_SKILL_FILE_BYTES + 1)
            size = max(size, len(raw))
    except FileNotFoundError:
        raise _fail(shown, "no such file") from None
    except PermissionError:
        raise _fail(shown, "permission denied") from None
    except OSError as exc:
        raise _fail(shown, f"cannot read the file: {exc.strerror or exc}") from None
    if size > MAX_SKILL_FILE_BYTES:
        raise _fail(
            shown,
            f"file is {size / 1e6:.1f} MB; skill files are limited to "
            f"{MAX_SKILL_FILE_BYTES // 1024} KiB (is this really a skill file?)",
        )
    return parse_source_bytes(raw, shown)


def _line_col(raw: bytes, offset: int) -> tuple[int, int]:
    before = raw[:offset]
    line = before.count(b"\n") + 1
    col = offset - (before.rfind(b"\n") + 1) + 1
    return line, col


def parse_source_bytes(raw: bytes, path: str) -> SourceDocument:
    if b"\x00" in raw:
        line, col = _line_col(raw, raw.index(b"\x00"))
        raise _fail(path, "binary file (contains NUL bytes), not a YAML skill file", line, col)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line, col = _line_col(raw, exc.start)
        raise _fail(
            path,
            f"not valid UTF-8 (byte 0x{raw[exc.start]:02x}); save the file as UTF-8",
            line,
            col,
        ) from None
    doc = parse_source_text(text.removeprefix("\ufeff"), path)
    return dataclasses.replace(doc, sha256=hashlib.sha256(raw).hexdigest())


def _yaml_error(path: str, exc: yaml.YAMLError) -> SkillFileError:
    if isinstance(exc, yaml.MarkedYAMLError) and exc.problem_mark is not None:
        mark = exc.problem_mark
        problem = exc.problem or "invalid YAML"
        if "'\\t'" in problem or "\t" in problem:
            problem = "tab character: YAML does not allow tabs for indentation; use spaces"
        elif exc.context:
            problem = f"{problem} ({exc.context}"
            if exc.context_mark is not None:
                problem += f" at line {exc.context_mark.line + 1}"
            problem += ")"
        return _fail(path, f"YAML syntax error: {problem}", mark.line + 1, mark.column + 1)
    return _fail(path, f"YAML syntax error: {exc}")


_INT = "tag:yaml.org,2002:int"
_MAX_INT_DIGITS = 400  # no number of a skill has more (a float ends at 1.8e308)
_FLOAT = "tag:yaml.org,2002:float"
_BOOL = "tag:yaml.org,2002:bool"
# YAML 1.2's core schema: the only plain scalars that are numbers
_INT_12 = re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$")
_FLOAT_12 = re.compile(
    r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
    r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"
)
# numbers only in YAML 1.1: digits grouped with '_', base 60 (1:30), binary (0b101)
_NUMBER_11 = re.compile(
    r"^[-+]?(?:[0-9][0-9_]*(?::[0-5]?[0-9])+(?:\.[0-9_]*)?|0b[01_]+|[0-9][0-9_]*_[0-9_]*"
    r"(?:\.[0-9_]*)?(?:[eE][-+]?[0-9]+)?|[0-9]*\.[0-9_]*_[0-9_]*(?:[eE][-+]?[0-9]+)?)$"
)


def _yaml12_scalars(cls: type[yaml.SafeLoader] | type[yaml.CSafeLoader]) -> None:
    """YAML 1.2's plain scalars (its core schema) where 1.1 surprises: ``1e-3`` is a number
    (1.1 wants ``1.0e-3``); ``017`` is seventeen (1.1: octal fifteen); ``1_000``, ``1:30`` and
    ``0b101`` are text (1.1: numbers); only true/false are booleans (1.1 also takes on, off,
    yes, no, y, n, so that a parameter named ``off`` would become ``False``)."""
    cls.yaml_implicit_resolvers = {
        first: [(tag, rx) for tag, rx in resolvers if tag not in (_BOOL, _INT, _FLOAT)]
        for first, resolvers in copy.deepcopy(yaml.SafeLoader.yaml_implicit_resolvers).items()
    }
    cls.add_implicit_resolver(
        _BOOL, re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF")
    )
    cls.add_implicit_resolver(_INT, _INT_12, list("-+0123456789"))
    cls.add_implicit_resolver(_FLOAT, _FLOAT_12, list("-+0123456789."))


class _Constructor(SafeConstructor):
    """PyYAML's safe constructor with YAML 1.2's integers: decimal digits are decimal (a leading
    0 does not make octal), ``0o`` is octal and ``0x`` hexadecimal."""

    def construct_yaml_int(self, node: Node) -> int:
        text = str(self.construct_scalar(node))  # type: ignore[arg-type]
        if len(text) > _MAX_INT_DIGITS:  # past Python's own limit on int() of a text
            raise yaml.constructor.ConstructorError(
                None, None, f"an integer of {len(text)} digits", node.start_mark
            )
        if text.startswith("0o"):
            return int(text[2:], 8)
        if text.startswith("0x"):
            return int(text[2:], 16)
        return int(text, 10)


_Constructor.add_constructor(_INT, _Constructor.construct_yaml_int)  # type: ignore[type-var]


def scalar_warning(node: ScalarNode, value: Any) -> str | None:
    """A warning for a plain scalar a YAML 1.1 reader (PyYAML's own, many editors') reads as
    another value than YAML 1.2 does, or a number written in another base; None otherwise."""
    if node.style:  # quoted or block: text in both (plain is None, or '' from libyaml)
        return None
    text = node.value
    if node.tag == _INT and isinstance(value, int):
        if text.startswith(("0x", "0o")):
            base = "hexadecimal" if text.startswith("0x") else "octal"
            return f"'{text}' is read as {value} ({base}); write {value} if that is meant"
        digits = text.lstrip("+-")
        octal = set(digits) <= set("01234567")
        if len(digits) > 1 and digits.startswith("0") and not (octal and int(digits, 8) == value):
            old = f"octal {int(digits, 8)}" if octal else "text"
            return (
                f"'{text}' is read as {value} (YAML 1.2, as this file is read); a YAML 1.1 "
                f"reader takes it as {old}: write {value}"
            )
    if node.tag == "tag:yaml.org,2002:str" and _NUMBER_11.match(text):
        plain = text.replace("_", "")
        return (
            f"'{text}' is a number only in YAML 1.1; this file is read as YAML 1.2, where it is "
            f"text: write the number plainly{f' ({plain})' if ':' not in plain else ''}"
        )
    return None


class _Loader(yaml.SafeLoader):
    """PyYAML's pure-Python safe loader with YAML 1.2's plain scalars: its error messages are
    the ones reported."""


_yaml12_scalars(_Loader)

if yaml.__with_libyaml__:

    class _FastLoader(yaml.CSafeLoader):
        """libyaml's composer (several times faster, so that parsing stays well within a second
        for the largest file allowed) with the same resolvers as :class:`_Loader`."""

    _yaml12_scalars(_FastLoader)
    _COMPOSER: type[yaml.SafeLoader] | type[yaml.CSafeLoader] = _FastLoader
else:  # pragma: no cover (PyYAML without libyaml)
    _COMPOSER = _Loader


def _compose(text: str) -> Node | None:
    """The node graph of ``text``; a YAML error is raised as the pure-Python loader words it."""
    try:
        return yaml.compose(text, Loader=_COMPOSER)
    except yaml.YAMLError as fast_error:
        if _COMPOSER is _Loader:
            raise
        yaml.compose(text, Loader=_Loader)  # raises its own wording of the error
        raise fast_error from None


def _check_size(root: Node, path: str) -> None:
    """Refuse a document with more primitives than :data:`MAX_PRIMITIVES` before building it."""
    if not isinstance(root, MappingNode):
        return
    for key, value in root.value:
        named = isinstance(key, ScalarNode) and key.value == "primitives"
        if named and isinstance(value, SequenceNode) and len(value.value) > MAX_PRIMITIVES:
            mark = value.start_mark
            raise _fail(
                path,
                f"primitives: {len(value.value)} primitives; a skill has at most "
                f"{MAX_PRIMITIVES} (a skill is a few blocks of P1-P3; repeat a block with "
                "'repeat' instead of writing it out)",
                mark.line + 1,
                mark.column + 1,
            )


def parse_source_text(text: str, path: str = "<string>") -> SourceDocument:
    """Parse YAML text; raises :class:`SkillFileError` for syntax errors and duplicate keys."""
    try:
        root = _compose(text)
    except yaml.YAMLError as exc:
        raise _yaml_error(path, exc) from None
    except RecursionError:  # PyYAML composes recursively; a skill nests about 8 levels
        raise _fail(
            path, f"YAML nested too deeply (a skill file nests far less than {_MAX_DEPTH} levels)"
        ) from None
    if root is None:
        raise _fail(path, "file is empty; a skill file starts with 'skill: NAME'", 1, 1)
    _check_size(root, path)
    builder = _Builder(path)
    data = builder.build(root, (), None)
    if builder.problems:
        raise SkillFileError(builder.problems)
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()
    return SourceDocument(path, text, data, builder.positions, digest, tuple(builder.warnings))


class _Builder:
    """Builds plain data from a YAML node graph, recording positions and duplicate keys."""

    def __init__(self, path: str) -> None:
        self.path = path
        self.positions: dict[Path_, Position] = {}
        self.problems: list[Problem] = []
        self._scalars = _Constructor()
        self.warnings: list[Problem] = []
        self._count = 0
        self._open: set[int] = set()  # nodes being built: a node met again is a recursive alias
        self._merges = 0  # merges (<<) being built, one inside the other

    def _node_problem(self, node: Node, path: Path_, message: str) -> None:
        mark = node.start_mark
        self.problems.append(Problem(self.path, mark.line + 1, mark.column + 1, path, message))

    def build(self, node: Node, path: Path_, key_node: Node | None) -> Any:
        self._count += 1
        if self._count > _MAX_NODES:
            raise _fail(self.path, f"document has more than {_MAX_NODES} nodes (alias expansion?)")
        if id(node) in self._open:
            self._node_problem(node, path, "recursive alias: this node contains itself")
            return None
        if len(path) > _MAX_DEPTH:
            self._node_problem(node, path, f"nested more than {_MAX_DEPTH} levels deep")
            return None
        km = (key_node or node).start_mark
        self.positions[path] = Position(
            node.start_mark.line + 1, node.start_mark.column + 1, km.line + 1, km.column + 1
        )
        if isinstance(node, MappingNode | SequenceNode):
            self._open.add(id(node))
            try:
                if isinstance(node, MappingNode):
                    return self._mapping(node, path)
                return [self.build(child, (*path, i), None) for i, child in enumerate(node.value)]
            finally:
                self._open.discard(id(node))
        assert isinstance(node, ScalarNode)
        try:
            value = self._scalars.construct_object(node, deep=True)
        except yaml.YAMLError as exc:
            what = (
                exc.problem if isinstance(exc, yaml.MarkedYAMLError) and exc.problem else str(exc)
            )
            self._node_problem(node, path, f"bad value: {what.splitlines()[0]}")
            return None
        warning = scalar_warning(node, value)
        if warning is not None:
            mark = node.start_mark
            self.warnings.append(
                Problem(self.path, mark.line + 1, mark.column + 1, path, warning, "warning")
            )
        return value

    def _mapping(self, node: MappingNode, path: Path_) -> dict[str, Any]:
        out: dict[str, Any] = {}
        seen: dict[str, int] = {}
        # "<<: *anchor" merges the anchored mapping(s) first; explicit keys, built after them,
        # win, positions included
        for key_node, value_node in node.value:
            if key_node.tag != "tag:yaml.org,2002:merge":
                continue
            merged = value_node.value if isinstance(value_node, SequenceNode) else [value_node]
            for m in merged:
                if not isinstance(m, MappingNode):
                    self._node_problem(
                        m, path, "a merge (<<) takes a mapping or a list of mappings"
                    )
                    continue
                if id(m) in self._open:
                    self._node_problem(m, path, "recursive alias: this node contains itself")
                    continue
                if self._merges >= _MAX_DEPTH:
                    self._node_problem(m, path, f"merges (<<) chained more than {_MAX_DEPTH} deep")
                    continue
                self._open.add(id(m))
                self._merges += 1
                try:
                    for k, v in self._mapping(m, path).items():
                        out.setdefault(k, v)
                finally:
                    self._open.discard(id(m))
                    self._merges -= 1
        for key_node, value_node in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            mark = key_node.start_mark
            if not isinstance(key_node, ScalarNode):
                self.problems.append(
                    Problem(
                        self.path,
                        mark.line + 1,
                        mark.column + 1,
                        path,
                        "a mapping key must be a plain name, not a list or mapping",
                    )
                )
                continue
            key = str(self._scalars.construct_object(key_node))
            if key in seen:
                self.problems.append(
                    Problem(
                        self.path,
                        mark.line + 1,
                        mark.column + 1,
                        (*path, key),
                        f"duplicate key '{key}' (first defined at line {seen[key]}); "
                        "YAML would silently keep only the last one",
                    )
                )
                continue
            seen[key] = mark.line + 1
            out[key] = self.build(value_node, (*path, key), key_node)
        return out
