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
    "heyrobot.assistants": 26,
    "heyrobot.control": 13,
    "heyrobot.costs": 28,
    "heyrobot.dynamics": 2,
    "heyrobot.episodes": 7,
    "heyrobot.errors": 21,
    "heyrobot.experiments": 26,
    "heyrobot.gym": 8,
    "heyrobot.images": 4,
    "heyrobot.llm": 13,
    "heyrobot.llm_spec": 2,
    "heyrobot.metrics": 18,
    "heyrobot.mpc": 18,
    "heyrobot.navigator": 15,
    "heyrobot.perception": 2,
    "heyrobot.robots": 8,
    "heyrobot.robots.sim": 20,
    "heyrobot.robots.tracking": 14,
    "heyrobot.robots.turtlebot": 5,
    "heyrobot.scenarios": 21,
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
    assert sum(sizes.values()) == 305


def test_subpackages_resolve_as_attributes_after_a_plain_import() -> None:
    import subprocess
    import sys

    code = (
        "import heyrobot\n"
        "print(type(heyrobot.llm_spec.from_spec('stub')).__name__, heyrobot.mpc.MPCConfig.__name__)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["StubClient", "MPCConfig"]
