"""The shape of the source tree, read with ``ast`` (nothing is imported).

Every module under ``src/heyrobot`` is parsed and each ``import``/``from ... import`` statement
that names a heyrobot module (absolute or relative) becomes an edge, of one of three kinds:

- ``runtime``: executed when the module is imported (module level, class bodies, ``if`` and
  ``try`` blocks at module level);
- ``deferred``: inside a function or method body (runs only when called);
- ``typing``: inside an ``if TYPE_CHECKING:`` block (never runs).

``from pkg import name`` is an edge to ``pkg`` and, when ``pkg.name`` is a module, to it too.
An import of ``a.b.c`` also initialises ``a`` and ``a.b``; those are edges as well, except to
the importing module's own packages (they are already being imported when it runs, so a
submodule importing a sibling is no cycle). Imports through ``importlib`` are not seen.

Which edges count:

- *Who depends on the offline stub*: every kind. A lazy import of a fake is still a
  dependency of production code on it.
- *Import cycles*: ``runtime`` edges only; a deferred or typing-only import cannot take part
  in a cycle at import time.
"""

from __future__ import annotations

import ast
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
ROOT = SRC / "heyrobot"
MAX_LINES = 800

STUB = "heyrobot.assistants.offline"
STUB_ALLOWED = {
    "src/heyrobot/__init__.py",  # the top-level lazy export of the public name StubClient
    "src/heyrobot/assistants/__init__.py",  # the assistants' own lazy export of StubClient
    # heyrobot.assistants.offline_client(), the default offline model
    "src/heyrobot/assistants/_offline_default.py",
}
"""Production modules allowed to import the stub (besides the stub package itself)."""
STUB_KNOWN_USERS: set[str] = set()
"""Production modules allowed to import the stub: none (a default offline client comes from
``heyrobot.assistants.offline_client()``)."""
KNOWN_LONG_FILES: set[str] = set()
"""Source files over :data:`MAX_LINES` lines: none (split a file before it grows past it)."""
KNOWN_CYCLES: set[frozenset[str]] = set()
"""Import cycles (strongly connected groups of runtime edges) anywhere in ``src/heyrobot``
today: none. ``heyrobot.llm`` and ``heyrobot.assistants`` must never have one."""


@dataclass(frozen=True)
class Edge:
    source: str
    target: str
    kind: str  # "runtime", "deferred" or "typing"
    path: str  # the importing file, relative to the repository
    line: int


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _source_files() -> list[Path]:
    files: list[Path] = []
    for folder, dirs, names in os.walk(ROOT):  # does not follow the prompts symlink
        dirs.sort()
        files.extend(Path(folder) / n for n in sorted(names) if n.endswith(".py"))
    return files


FILES = _source_files()
MODULES = {_module_name(p): p for p in FILES}
PACKAGES = {name for name, p in MODULES.items() if p.name == "__init__.py"}


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(tree: ast.Module) -> Iterator[tuple[ast.Import | ast.ImportFrom, str]]:
    """Every import statement with its kind (imports are statements: only bodies are read)."""

    def walk(body: list[ast.stmt], kind: str) -> Iterator[tuple[ast.Import | ast.ImportFrom, str]]:
        for stmt in body:
            if isinstance(stmt, (ast.Import, ast.ImportFrom)):
                yield stmt, kind
            elif isinstance(stmt, (ast.FunctionDef, ast.AsyncFunctionDef)):
                yield from walk(stmt.body, "deferred")
            elif isinstance(stmt, ast.If) and _is_type_checking(stmt.test):
                yield from walk(stmt.body, "typing")
                yield from walk(stmt.orelse, kind)
            else:
                for field in ("body", "orelse", "finalbody"):
                    yield from walk(getattr(stmt, field, []), kind)
                for handler in getattr(stmt, "handlers", []):
                    yield from walk(handler.body, kind)
                for case in getattr(stmt, "cases", []):
                    yield from walk(case.body, kind)

    yield from walk(tree.body, "runtime")


def _targets(module: str, node: ast.Import | ast.ImportFrom) -> set[str]:
    """The heyrobot modules an import statement loads."""
    named: set[str] = set()
    if isinstance(node, ast.Import):
        named = {alias.name for alias in node.names}
    else:
        if node.level:
            package = module if module in PACKAGES else module.rpartition(".")[0]
            for _ in range(node.level - 1):
                package = package.rpartition(".")[0]
            base = f"{package}.{node.module}" if node.module else package
        else:
            base = node.module or ""
        named = {base}
        named |= {f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in MODULES}
    own_packages = {module.rsplit(".", n)[0] for n in range(1, module.count(".") + 1)}
    out = set()
    for name in named:
        parts = name.split(".")
        for i in range(1, len(parts) + 1):
            prefix = ".".join(parts[:i])
            if prefix in MODULES and prefix not in own_packages and prefix != module:
                out.add(prefix)
    return out


def _read() -> tuple[list[Edge], list[Edge]]:
    """The import edges, and the imports of the name ``StubClient`` from
    ``heyrobot.assistants`` (as edges to the stub, since that name loads it)."""
    edges: list[Edge] = []
    stub_names: list[Edge] = []
    for module, path in MODULES.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        rel = path.relative_to(SRC.parent).as_posix()
        for node, kind in _imports(tree):
            for target in sorted(_targets(module, node)):
                edges.append(Edge(module, target, kind, rel, node.lineno))
            if (
                isinstance(node, ast.ImportFrom)
                and node.module in ("heyrobot", "heyrobot.assistants")
                and any(a.name == "StubClient" for a in node.names)
            ):
                stub_names.append(Edge(module, STUB, kind, rel, node.lineno))
    return edges, stub_names


EDGES, STUB_NAME_IMPORTS = _read()


def _cycles(nodes: set[str]) -> set[frozenset[str]]:
    """Strongly connected groups (Tarjan) of runtime edges among ``nodes``."""
    graph: dict[str, set[str]] = {n: set() for n in nodes}
    for e in EDGES:
        if e.kind == "runtime" and e.source in nodes and e.target in nodes:
            graph[e.source].add(e.target)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: set[frozenset[str]] = set()

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                group.add(w)
                if w == v:
                    break
            if len(group) > 1 or v in graph[v]:
                found.add(frozenset(group))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def _in(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def test_the_parser_sees_the_tree() -> None:
    # A sanity check on the reader itself, so that an empty graph cannot pass the others.
    assert len(MODULES) > 50
    kinds = {e.kind for e in EDGES}
    assert kinds == {"runtime", "deferred", "typing"}
    assert any(
        e.source == "heyrobot.assistants._pipeline"
        and e.target == "heyrobot.assistants._router"
        and e.kind == "runtime"
        for e in EDGES
    )
    assert any(
        e.source == "heyrobot.assistants.offline._answers"
        and e.target == "heyrobot.assistants._router"
        and e.kind == "runtime"
        for e in EDGES
    )


def test_production_code_does_not_import_the_stub() -> None:
    users: dict[str, list[str]] = {}
    for e in EDGES + STUB_NAME_IMPORTS:
        if _in(e.source, STUB) or e.path in STUB_ALLOWED:
            continue
        if _in(e.target, STUB):
            users.setdefault(e.path, []).append(f"line {e.line} ({e.kind})")
    new = {p: where for p, where in users.items() if p not in STUB_KNOWN_USERS}
    gone = STUB_KNOWN_USERS - set(users)
    assert not new, f"production modules that import the offline stub: {new}; use offline_client()"
    assert not gone, f"these no longer import the stub; remove them from STUB_KNOWN_USERS: {gone}"


def test_the_router_is_part_of_the_assistants_not_the_stub() -> None:
    # The stub builds on the assistants' router; the assistants never import the stub
    # (but for the lazy export and offline_client(), which load it on first use).
    assert not [
        e
        for e in EDGES
        if _in(e.source, "heyrobot.assistants")
        and not _in(e.source, STUB)
        and e.path not in STUB_ALLOWED
        and _in(e.target, STUB)
    ]
    assert any(_in(e.source, STUB) and e.target == "heyrobot.assistants._router" for e in EDGES)


def test_the_llm_package_is_transport_only() -> None:
    # heyrobot.llm knows messages, clients and prompts; nothing above it, not even lazily.
    above = ("heyrobot.assistants", "heyrobot.costs", "heyrobot.mpc", "heyrobot.navigator")
    wrong = [
        f"{e.path}:{e.line} -> {e.target}"
        for e in EDGES
        if _in(e.source, "heyrobot.llm") and any(_in(e.target, p) for p in above)
    ]
    assert not wrong, wrong


def _private_owner(module: str) -> str | None:
    """The package that owns ``module`` when it is private (``heyrobot.mpc._safety`` ->
    ``heyrobot.mpc``), or ``None`` for a public module."""
    parts = module.split(".")
    for i, part in enumerate(parts):
        if part.startswith("_") and not part.startswith("__"):
            return ".".join(parts[:i])
    return None


def test_no_package_imports_another_packages_private_module() -> None:
    # A private module (a name starting with "_") is used only inside the package that owns
    # it; other packages go through that package's public names. heyrobot's own top-level
    # private helpers (heyrobot._validate, heyrobot._typing, ...) are shared by all.
    wrong = sorted(
        f"{e.path}:{e.line} imports {e.target}"
        for e in EDGES
        if (owner := _private_owner(e.target)) is not None and not _in(e.source, owner)
    )
    assert not wrong, "\n".join(wrong)


def test_the_private_module_rule_sees_a_violation() -> None:
    assert _private_owner("heyrobot.mpc._safety") == "heyrobot.mpc"
    assert _private_owner("heyrobot._validate") == "heyrobot"
    assert _private_owner("heyrobot.mpc") is None
    assert not _in("heyrobot.control._faults", "heyrobot.mpc")


def test_no_source_file_is_over_800_lines() -> None:
    long = {
        p.relative_to(SRC.parent).as_posix(): n
        for p in FILES
        if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES
    }
    new = {p: n for p, n in long.items() if p not in KNOWN_LONG_FILES}
    gone = KNOWN_LONG_FILES - set(long)
    assert not new, f"source files over {MAX_LINES} lines: {new}"
    assert not gone, f"no longer over {MAX_LINES} lines; remove from KNOWN_LONG_FILES: {gone}"
    assert not any(p.startswith("src/heyrobot/assistants/offline") for p in long)


@pytest.mark.parametrize("packages", [("heyrobot.llm", "heyrobot.assistants")])
def test_no_import_cycle_in_llm_and_assistants(packages: tuple[str, ...]) -> None:
    nodes = {m for m in MODULES if any(_in(m, p) for p in packages)}
    assert "heyrobot.assistants.offline._client" in nodes and "heyrobot.assistants._router" in nodes
    assert _cycles(nodes) == set()


def test_no_import_cycle_anywhere() -> None:
    cycles = _cycles(set(MODULES))
    new = cycles - KNOWN_CYCLES
    gone = KNOWN_CYCLES - cycles
    assert not new, f"new import cycles: {[sorted(c) for c in new]}"
    assert not gone, f"these cycles are gone; remove them from KNOWN_CYCLES: {gone}"


def test_the_cycle_finder_finds_a_cycle() -> None:
    # The real graph plus one made-up import: ``heyrobot.llm._types`` importing the router
    # would close llm -> _types -> assistants -> _base -> llm.
    statement = ast.parse("from heyrobot.assistants import guess_route").body[0]
    assert isinstance(statement, ast.ImportFrom)
    targets = _targets("heyrobot.llm._types", statement)
    assert targets == {"heyrobot.assistants"}
    extra = [Edge("heyrobot.llm._types", t, "runtime", "-", 0) for t in targets]
    EDGES.extend(extra)
    try:
        found = _cycles(
            {m for m in MODULES if _in(m, "heyrobot.llm") or _in(m, "heyrobot.assistants")}
        )
    finally:
        del EDGES[-len(extra) :]
    assert any(
        {"heyrobot.llm._types", "heyrobot.assistants._base", "heyrobot.llm"} <= c for c in found
    )


def test_relative_imports_and_submodules_resolve() -> None:
    source = "from . import _router\nfrom ..llm import _types"
    statements = [s for s in ast.parse(source).body if isinstance(s, ast.ImportFrom)]
    assert len(statements) == 2
    first, second = (_targets("heyrobot.assistants._pipeline", s) for s in statements)
    assert first == {"heyrobot.assistants._router"}  # its own package is no edge
    assert second == {"heyrobot.llm", "heyrobot.llm._types"}
