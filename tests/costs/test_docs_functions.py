"""docs/costs.md lists exactly the functions (with their arity) and templates the compiler
accepts, and its hand-written spec example compiles."""

from __future__ import annotations

import json
import re
from pathlib import Path

from heyrobot.costs import FUNCTIONS, TEMPLATE_NAMES, CostSpec, compile_cost, custom_term

DOCS = Path(__file__).resolve().parents[2] / "docs" / "costs.md"
_ROW = re.compile(r"^\| `([a-z_0-9]+)\(([^)]*)\)` \| (\d) \|", re.MULTILINE)


def _text() -> str:
    return DOCS.read_text(encoding="utf-8")


def test_every_allowlisted_function_is_documented_with_its_arity() -> None:
    rows = {name: (args, int(arity)) for name, args, arity in _ROW.findall(_text())}
    assert {name: arity for name, (_, arity) in rows.items()} == dict(FUNCTIONS)
    for name, (args, arity) in rows.items():
        assert len(args.split(",")) == arity, name


def test_every_documented_function_compiles() -> None:
    # The documented names are the allowlist, so each one is accepted in a term.
    for name, arity in FUNCTIONS.items():
        call = "if_else(v > 1, v - 1, 0)" if name == "if_else" else None
        if call is None:
            args = ", ".join(["v**2 + 1"] * arity)
            call = f"{name}({args})"
        expr = f"({call})**2"
        compile_cost(CostSpec(terms=(custom_term("t", expr, "t"),), params=()), n_humans=1)


def test_every_template_is_documented() -> None:
    text = _text()
    for name in TEMPLATE_NAMES:
        assert f"| `{name}` |" in text, name


def test_the_hand_written_spec_example_compiles() -> None:
    text = _text()
    section = text.split("## Driving a cost by hand", 1)[1]
    example = section.split("```json\n", 1)[1].split("```", 1)[0]
    spec = CostSpec.model_validate(json.loads(example))
    compiled = compile_cost(spec)
    assert "keep_away" in compiled.term_names
