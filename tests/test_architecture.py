"""The package's shape, checked on its source: imports form no cycle, no private name crosses a
module, modules stay small, and only the backends (and the bench) step MuJoCo's physics."""

from __future__ import annotations

import ast
import tomllib
from pathlib import Path

from .conftest import ROOT

PACKAGE = ROOT / "tactile_dsl"
CLI = ROOT / "cli"
MAX_LINES = 500
# declarative pydantic models of the skill file: long by nature, one field after another
LONG_ALLOWED = {"tactile_dsl/language/schema/skill.py"}
STEPPERS = ("tactile_dsl/backends/", "tactile_dsl/bench.py")


def _modules() -> dict[str, Path]:
    """Dotted module name -> file, for the package and the command line (installed as
    tactile_dsl.cli)."""
    out = {}
    for base, prefix in ((PACKAGE, "tactile_dsl"), (CLI, "tactile_dsl.cli")):
        for path in sorted(base.rglob("*.py")):
            parts = list(path.relative_to(base).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join([prefix, *parts])] = path
    return out


def _is_package(path: Path) -> bool:
    return path.name == "__init__.py"


def _runtime_imports(name: str, path: Path) -> list[tuple[str, list[str], int]]:
    """(imported module, imported names, line) for every import run at some time (module level
    or inside a function), leaving out ``if TYPE_CHECKING:`` blocks."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if _is_package(path) else name.rpartition(".")[0]
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip |= {id(n) for stmt in node.body for n in ast.walk(stmt)}
    found = []
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                module = ".".join([*base, *([node.module] if node.module else [])])
            else:
                module = node.module or ""
            found.append((module, [a.name for a in node.names], node.lineno))
        elif isinstance(node, ast.Import):
            found.extend((a.name, [], node.lineno) for a in node.names)
    return found


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for name, path in modules.items():
        for module, names, _ in _runtime_imports(name, path):
            targets = [module] + [f"{module}.{n}" for n in names]
            for t in targets:
                if t in modules and t != name:
                    graph[name].add(t)
    return graph


def test_the_modules_import_each_other_without_a_cycle() -> None:
    graph = _graph()
    # a package's __init__ importing its own submodules is how re-exports work: not a cycle
    # unless a submodule's import leads back through other modules
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if node.startswith(nxt + "."):  # a submodule importing its own package
                continue
            if state.get(nxt) == 1:
                cycles.append([*stack[stack.index(nxt) :], nxt])
            elif nxt not in state:
                visit(nxt, stack)
        stack.pop()
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [])
    assert not cycles, "\n".join(" -> ".join(c) for c in cycles)


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def test_no_private_name_is_imported_from_another_module() -> None:
    modules = _modules()
    found = []
    for name, path in modules.items():
        for module, names, line in _runtime_imports(name, path):
            if module.startswith("tactile_dsl"):
                found += [
                    f"{path.relative_to(ROOT)}:{line}: {module}.{n}" for n in names if _private(n)
                ]
    assert not found, "\n".join(found)


def test_every_package_is_installed() -> None:
    """The wheel copies the two source trees whole (scikit-build-core's ``wheel.packages``):
    tactile_dsl/ as tactile_dsl and cli/ as tactile_dsl.cli, so every package under them is
    installed, and a directory of modules without an ``__init__.py`` would be a namespace
    package that mypy and the architecture's checks do not see."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["scikit-build"]
    assert config["wheel"]["packages"] == {"tactile_dsl": "tactile_dsl", "tactile_dsl/cli": "cli"}
    for base in (PACKAGE, CLI):
        folders = {p.parent for p in base.rglob("*.py") if "__pycache__" not in p.parts}
        missing = sorted(str(f) for f in folders if not (f / "__init__.py").exists())
        assert not missing, f"no __init__.py: {missing}"
    # the compiled step is built into the package it belongs to
    assert "DESTINATION tactile_dsl/control" in (ROOT / "CMakeLists.txt").read_text()


def test_modules_stay_small() -> None:
    long = []
    for path in [*PACKAGE.rglob("*.py"), *CLI.rglob("*.py")]:
        rel = str(path.relative_to(ROOT))
        n = len(path.read_text(encoding="utf-8").splitlines())
        if n > MAX_LINES and rel not in LONG_ALLOWED:
            long.append(f"{rel}: {n} lines")
    assert not long, "\n".join(long)


def test_only_the_backends_and_the_bench_step_the_physics() -> None:
    stepping = []
    for path in [*PACKAGE.rglob("*.py"), *CLI.rglob("*.py")]:
        rel = str(path.relative_to(ROOT))
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            stepped = isinstance(node, ast.Attribute) and node.attr == "mj_step"
            if stepped and not rel.startswith(STEPPERS):
                stepping.append(f"{rel}:{node.lineno}")
    assert not stepping, "\n".join(stepping)
