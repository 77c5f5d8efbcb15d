"""The exported surface: every public module's ``__all__`` is sorted, resolvable and
documented, and its size is what the docs say (docs/architecture.md, "The public API")."""

from __future__ import annotations

import ast
import importlib
import inspect
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "heyrobot"

PUBLIC_MODULES = {
    "heyrobot": 16,
    "heyrobot.assistants": 29,
    "heyrobot.assistants.offline": 8,
    "heyrobot.cli": 3,
    "heyrobot.control": 16,
    "heyrobot.costs": 42,
    "heyrobot.dynamics": 2,
    "heyrobot.episodes": 10,
    "heyrobot.errors": 22,
    "heyrobot.experiments": 37,
    "heyrobot.gym": 8,
    "heyrobot.images": 4,
    "heyrobot.llm": 21,
    "heyrobot.llm_spec": 3,
    "heyrobot.metrics": 26,
    "heyrobot.mpc": 22,
    "heyrobot.mpc.corridor": 4,
    "heyrobot.navigator": 15,
    "heyrobot.perception": 2,
    "heyrobot.plotting": 11,
    "heyrobot.robots": 8,
    "heyrobot.robots.ros2": 16,
    "heyrobot.robots.sim": 23,
    "heyrobot.robots.tracking": 17,
    "heyrobot.robots.turtlebot": 5,
    "heyrobot.scenarios": 24,
    "heyrobot.state": 2,
    "heyrobot.task": 5,
    "heyrobot.testing": 10,
    "heyrobot.viz": 8,
}
"""Public modules and how many names each exports. A change here is an API change: grow a
module's surface only for something a user needs (the rest stays importable from its own
module)."""


def _isort_key(name: str) -> tuple[int, str]:
    """ruff's RUF022 order: CONSTANTS, then Classes, then functions and modules."""
    if name.isupper() or (name.upper() == name and "_" in name):
        return (0, name)
    if name[0].isupper():
        return (1, name)
    return (2, name)


def _documented_assignments() -> set[str]:
    """Names assigned at module level in src/heyrobot and followed by a docstring."""
    documented: set[str] = set()
    for path in SRC.rglob("*.py"):
        body = ast.parse(path.read_text(encoding="utf-8")).body
        for node, after in zip(body, [*body[1:], None], strict=True):
            if isinstance(node, ast.Assign):
                names = [t.id for t in node.targets if isinstance(t, ast.Name)]
            elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
                names = [node.target.id]
            else:
                continue
            if (
                isinstance(after, ast.Expr)
                and isinstance(after.value, ast.Constant)
                and isinstance(after.value.value, str)
            ):
                documented.update(names)
    return documented


@pytest.mark.parametrize("name", sorted(PUBLIC_MODULES))
def test_all_is_sorted_unique_and_resolves(name: str) -> None:
    module = importlib.import_module(name)
    exported = list(module.__all__)
    assert exported == sorted(exported, key=_isort_key), name
    assert len(set(exported)) == len(exported), name
    for member in exported:
        assert hasattr(module, member), f"{name}.{member} is exported but does not resolve"


def test_every_exported_name_is_documented() -> None:
    documented = _documented_assignments()
    missing = []
    for name in PUBLIC_MODULES:
        module = importlib.import_module(name)
        for member in module.__all__:
            obj = getattr(module, member)
            if inspect.isclass(obj) or inspect.isfunction(obj) or inspect.ismodule(obj):
                if not (obj.__doc__ or "").strip():
                    missing.append(f"{name}.{member}")
            elif member not in documented:
                missing.append(f"{name}.{member} (constant without a docstring)")
    assert missing == []


def test_the_surface_has_the_documented_size() -> None:
    sizes = {name: len(importlib.import_module(name).__all__) for name in PUBLIC_MODULES}
    assert sizes == PUBLIC_MODULES
    assert sum(sizes.values()) == 419


def test_subpackages_resolve_as_attributes_after_a_plain_import() -> None:
    import subprocess
    import sys

    code = (
        "import heyrobot\n"
        "print(type(heyrobot.llm_spec.from_spec('stub')).__name__, heyrobot.mpc.MPCConfig.__name__)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["StubClient", "MPCConfig"]


def _public_module_names() -> list[str]:
    """Every module under src/heyrobot none of whose path components is private (``_x``)."""
    names = []
    for path in sorted(SRC.rglob("*.py")):
        parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        if any(p.startswith("_") for p in parts) or "prompts" in parts:
            continue
        names.append(".".join(parts))
    return names


SHARED_HELPERS = ("heyrobot._typing", "heyrobot._validate", "heyrobot._switch")
"""heyrobot's top-level private helpers (type aliases, number checks), used by every part:
a public module importing one of them exposes no feature."""


def _exported_somewhere() -> set[int]:
    """The ids of every object some public module exports."""
    ids: set[int] = set()
    for name in PUBLIC_MODULES:
        module = importlib.import_module(name)
        ids.update(id(getattr(module, member)) for member in module.__all__)
    return ids


def _leaks(module: object, name: str, public: set[int]) -> bool:
    """Whether ``module``'s attribute ``name`` is part of heyrobot that it exposes without
    exporting: a class, function or constant defined in this module, or one imported from a
    private heyrobot module (``heyrobot.mpc._guided``) that no public module exports.
    Standard-library and third-party names (``np``, ``Any``), submodules, the shared helpers
    and names other public modules export (``ConfigError``) do not count."""
    value = getattr(module, name)
    if inspect.ismodule(value) or id(value) in public:
        return False
    source = getattr(module, "__file__", None)
    if source is None:  # pragma: no cover - every heyrobot module has a file
        return False
    tree = ast.parse(Path(source).read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == name for t in node.targets
        ):
            return True
        if isinstance(node, ast.AnnAssign) and getattr(node.target, "id", None) == name:
            return True
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and node.name == name:
            return True
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("heyrobot"):
            if any((alias.asname or alias.name) == name for alias in node.names):
                return node.module not in SHARED_HELPERS
    return False


def test_every_module_is_private_or_pinned() -> None:
    # httpx's rule: a module is private (a path component starting with "_") or public with
    # an __all__ this file pins (its size in PUBLIC_MODULES).
    public = _public_module_names()
    unpinned = sorted(set(public) - set(PUBLIC_MODULES))
    gone = sorted(set(PUBLIC_MODULES) - set(public))
    assert not unpinned, f"public modules without a pinned __all__: {unpinned}"
    assert not gone, f"pinned modules that are not public modules any more: {gone}"


@pytest.mark.parametrize("name", sorted(PUBLIC_MODULES))
def test_a_public_module_leaks_nothing(name: str) -> None:
    # Every public name a module binds to heyrobot's own code is exported; an import it only
    # uses (a class from another module, a helper) is private or absent.
    module = importlib.import_module(name)
    exported = set(module.__all__)
    public = _exported_somewhere()
    leaked = sorted(
        member
        for member in vars(module)
        if not member.startswith("_")
        and member not in exported
        and member not in {"annotations", "TYPE_CHECKING"}
        and _leaks(module, member, public)
    )
    assert not leaked, f"{name} has public names outside __all__: {leaked}"
