"""Meta-tests of the public surface: documented arguments, keyword-only options."""

from __future__ import annotations

import inspect

import pydantic
import pytest

import heyrobot.costs as costs
from heyrobot.costs import TermSpec


def _public_callables() -> list[tuple[str, object]]:
    found: list[tuple[str, object]] = []
    for name in costs.__all__:
        obj = getattr(costs, name)
        if inspect.isfunction(obj):
            found.append((name, obj))
        elif inspect.isclass(obj) and obj.__module__.startswith("heyrobot.costs"):
            for attr, member in vars(obj).items():
                if attr.startswith("_"):
                    continue
                function = (
                    member.__func__ if isinstance(member, (classmethod, staticmethod)) else member
                )
                if inspect.isfunction(function):
                    found.append((f"{name}.{attr}", function))
    return found


@pytest.mark.parametrize(("name", "function"), _public_callables())
def test_every_public_argument_is_documented(name: str, function: object) -> None:
    doc = inspect.getdoc(function) or ""
    assert doc, f"{name} has no docstring"
    for parameter in inspect.signature(function).parameters:  # type: ignore[arg-type]
        if parameter in ("self", "cls"):
            continue
        assert f" {parameter}:" in doc or f"*{parameter}:" in doc, (
            f"{name}: argument {parameter!r} is not documented in Args"
        )


def test_options_are_keyword_only() -> None:
    with pytest.raises(TypeError):
        costs.compile_cost(costs.reference_spec("goal"), 6)  # type: ignore[call-arg]
    with pytest.raises(TypeError):
        costs.compile_cost(costs.reference_spec("goal"), n_human=6)  # type: ignore[call-arg]
    with pytest.raises(TypeError):
        costs.CostLimits((0.0, 1.0))  # type: ignore[call-arg]


def test_blank_expr_next_to_a_template_counts_as_null() -> None:
    term = TermSpec.model_validate(
        {"name": "goal", "template": "goal", "expr": " ", "description": "d"}
    )
    assert term.expr is None
    with pytest.raises(pydantic.ValidationError):
        TermSpec.model_validate({"name": "t", "template": None, "expr": "", "description": "d"})
