"""The pydantic models: validation, JSON round trip, rendering and structure keys."""

from __future__ import annotations

import json

import numpy as np
import pydantic
import pytest

import heyrobot.costs as costs
from heyrobot.costs import (
    CostSpec,
    ParamSpec,
    TermSpec,
    compile_cost,
    parse_source,
    reference_specs,
)
from heyrobot.errors import CostSpecError


def _custom_spec() -> CostSpec:
    return CostSpec(
        terms=(
            TermSpec(name="goal", template="goal", expr=None, description="Reach the goal."),
            TermSpec(
                name="keep_away",
                template=None,
                expr="if_else(closest_human_dist < d_keep,\n (d_keep - closest_human_dist)**2, 0)",
                description="Stay at least d_keep from people.",
            ),
            TermSpec(
                name="slow_near_goal",
                template=None,
                expr="v**2 / (goal_dist_sq + 1)  # comment is dropped",
                description="Slow down near the goal.",
            ),
        ),
        params=(
            ParamSpec(
                name="d_keep", value=1.2, min=0.5, max=2.0, unit="m", description="Keep-away."
            ),
        ),
    )


def test_the_exported_surface_is_a_subset_of_what_the_package_offers() -> None:
    # Sorting, documentation and size of __all__: tests/test_exported_members.py. Names left
    # out of __all__ (compiler limits, internals) live in the private modules only.
    from heyrobot.costs import _expr

    public = {name for name in dir(costs) if not name.startswith("_")}
    assert set(costs.__all__) <= public
    assert {"compile_expression", "normalize_spec"} <= set(costs.__all__)
    assert "MAX_NODES" not in public and _expr.MAX_NODES > 0


def test_term_needs_exactly_one_of_template_and_expr() -> None:
    with pytest.raises(pydantic.ValidationError, match="exactly one of 'template' and 'expr'"):
        TermSpec(name="t", template="goal", expr="x**2", description="")
    with pytest.raises(pydantic.ValidationError, match="exactly one"):
        TermSpec(name="t", template=None, expr=None, description="")
    with pytest.raises(pydantic.ValidationError):
        TermSpec(name="t", template="dance", expr=None, description="")  # type: ignore[arg-type]
    with pytest.raises(pydantic.ValidationError, match="snake_case"):
        TermSpec(name="Bad Name", template="goal", expr=None, description="")


def test_param_validation() -> None:
    with pytest.raises(pydantic.ValidationError, match="min 2.0 > max 1.0"):
        ParamSpec(name="k", value=1, min=2, max=1, unit="-", description="")
    with pytest.raises(pydantic.ValidationError):
        ParamSpec(name="k", value=float("nan"), min=0, max=1, unit="-", description="")
    with pytest.raises(pydantic.ValidationError, match="reserved for term weights"):
        ParamSpec(name="w_goal", value=1, min=0, max=1, unit="-", description="")


def test_every_field_is_required_in_the_json_schema() -> None:
    schema = CostSpec.model_json_schema()
    for name, definition in schema["$defs"].items():
        assert set(definition["required"]) == set(definition["properties"]), name
        assert definition["additionalProperties"] is False
        for prop in definition["properties"].values():
            assert prop.get("description"), name
    assert set(schema["required"]) == {"terms", "params"}


def test_json_round_trip() -> None:
    for spec in [*reference_specs().values(), _custom_spec()]:
        text = spec.model_dump_json()
        assert CostSpec.model_validate_json(text) == spec
        assert CostSpec.from_json(text) == spec
    with pytest.raises(CostSpecError, match="invalid cost specification"):
        CostSpec.from_json(json.dumps({"terms": [], "params": [], "extra": 1}))


def test_models_are_frozen() -> None:
    spec = _custom_spec()
    with pytest.raises(pydantic.ValidationError):
        spec.terms = ()


def test_to_source_renders_one_line_per_param_and_term() -> None:
    source = _custom_spec().to_source()
    lines = [line for line in source.splitlines() if not line.startswith("#")]
    assert lines[0] == 'param d_keep = 1.2  # bounds [0.5, 2.0], unit "m": Keep-away.'
    assert lines[1] == (
        "term w_goal * ((goal_x - x)**2 + (goal_y - y)**2)  # template goal: Reach the goal."
    )
    assert lines[2].startswith(
        "term w_keep_away * (if_else(closest_human_dist < d_keep, (d_keep - closest_human_dist)"
    )
    assert "comment" not in lines[3]
    assert len(lines) == 4


def test_to_source_round_trip_gives_the_same_values() -> None:
    for spec in [*reference_specs().values(), _custom_spec()]:
        source = spec.to_source()
        assert parse_source(source) == spec.model_copy(update={"terms": parse_source(source).terms})
        back = parse_source(source, keep_templates=False)
        assert all(term.expr is not None for term in back.terms)
        assert back.to_source() != ""
        original = compile_cost(spec)
        rendered = compile_cost(back)
        assert rendered.term_names == original.term_names
        rng = np.random.default_rng(0)
        for _ in range(10):
            x = rng.uniform(-5, 5, 4)
            u = rng.uniform(-1, 1, 2)
            ctx = original.layout.pack(
                path_point=tuple(rng.uniform(-5, 5, 3)),
                goal=tuple(rng.uniform(-5, 5, 2)),
                humans=rng.uniform(-5, 5, (3, 2)),
            )
            a = original.term_breakdown(x, u, ctx)
            b = rendered.term_breakdown(x, u, ctx)
            assert a == pytest.approx(b, rel=1e-12, abs=1e-12)


def test_parse_source_rejects_other_lines() -> None:
    with pytest.raises(CostSpecError, match="line 1"):
        parse_source("import os\n")
    with pytest.raises(CostSpecError, match="not a valid 'term' line"):
        parse_source("term goal\n")


def test_structure_key_ignores_values_and_descriptions() -> None:
    spec = _custom_spec()
    retuned = spec.model_copy(
        update={"params": (spec.params[0].model_copy(update={"value": 1.9, "max": 3.0}),)}
    )
    reworded = spec.model_copy(
        update={"terms": (spec.terms[0].model_copy(update={"description": "Go!"}), *spec.terms[1:])}
    )
    assert spec.structure_key() == retuned.structure_key() == reworded.structure_key()
    respaced = spec.model_copy(
        update={
            "terms": (
                *spec.terms[:2],
                spec.terms[2].model_copy(update={"expr": "v ** 2/(goal_dist_sq+1)"}),
            )
        }
    )
    assert respaced.structure_key() == spec.structure_key()
    changed = spec.model_copy(
        update={"terms": (*spec.terms[:2], spec.terms[2].model_copy(update={"expr": "v**2"}))}
    )
    assert changed.structure_key() != spec.structure_key()
    renamed = spec.model_copy(
        update={"params": (spec.params[0].model_copy(update={"name": "d_other"}),)}
    )
    assert renamed.structure_key() != spec.structure_key()
