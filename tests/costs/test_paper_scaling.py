"""The paper-scaled templates: the authors' normalised cost blocks, as data of the registry."""

from __future__ import annotations

import numpy as np
import pytest

from heyrobot.assistants import CostGenerationAssistant, StubClient
from heyrobot.costs import (
    PAPER_SCALES,
    Behavior,
    CostLimits,
    compile_cost,
    library_term,
    normalize_spec,
    parse_source,
    reference_spec,
    template_formula,
)
from heyrobot.dynamics import UnicycleLimits
from heyrobot.errors import CostSpecError

LIMITS = CostLimits.from_unicycle(UnicycleLimits())


def test_the_paper_scales_are_the_authors_blocks() -> None:
    # contour and lag: w / 5 * (e / 4)**2; goal: (d / 20)**2; velocity: ((v - v_ref) / 3)**2;
    # the inputs by their range: (a / 4)**2, (omega / 1.6)**2.
    assert PAPER_SCALES == {
        "contour": 1 / 80,
        "lag": 1 / 80,
        "goal": 1 / 400,
        "velocity": 1 / 9,
        "acceleration": 1 / 16,
        "angular_velocity": 1 / 2.56,
    }
    for name in ("contour", "lag", "goal", "velocity", "acceleration", "angular_velocity"):
        formula = library_term(name).formula
        assert template_formula(name) == formula
        scaled = template_formula(name, "paper")
        if name in PAPER_SCALES:
            assert scaled == f"{PAPER_SCALES[name]!r} * ({formula})"
        else:
            assert scaled == formula
    with pytest.raises(CostSpecError, match="unknown template"):
        template_formula("moon", "paper")


def test_a_paper_scaled_cost_compiles_to_the_scaled_terms() -> None:
    library = reference_spec("path", limits=LIMITS)
    paper = library.model_copy(update={"scaling": "paper"})
    assert library.structure_key() != paper.structure_key()
    a = compile_cost(library, n_humans=1, limits=LIMITS)
    b = compile_cost(paper, n_humans=1, limits=LIMITS)
    assert b.spec.scaling == "paper"
    rng = np.random.default_rng(1)
    names = a.spec.terms
    for _ in range(5):
        x = rng.normal(size=4) + np.array([3.0, 1.0, 0.0, 1.0])
        u = rng.normal(size=2)
        ctx = np.zeros(a.layout.size)
        ctx[:3] = (0.0, 0.0, 0.1)  # path point and heading
        w = np.ones(len(names))
        p = np.array([param.value for param in a.spec.params])
        va = np.asarray(a.term_values(x, u, ctx, w, p)).reshape(-1)
        vb = np.asarray(b.term_values(x, u, ctx, w, p)).reshape(-1)
        for term, one, other in zip(names, va, vb, strict=True):
            scale = PAPER_SCALES.get(term.template or "", 1.0)
            assert other == pytest.approx(scale * one, rel=1e-12, abs=1e-12)


def test_the_scaling_survives_normalising_and_the_source_round_trip() -> None:
    paper = reference_spec("goal", limits=LIMITS).model_copy(update={"scaling": "paper"})
    normalized = normalize_spec(paper, limits=LIMITS)
    assert normalized.scaling == "paper"
    source = normalized.to_source()
    assert "scaling paper" in source and "0.0025 * (" in source
    again = parse_source(source)
    assert again.scaling == "paper" and again.structure_key() == normalized.structure_key()
    # As expressions the formulas carry their scale already.
    plain = parse_source(source, keep_templates=False)
    assert plain.scaling == "library"
    assert all(term.template is None for term in plain.terms)
    with pytest.raises(CostSpecError, match="unknown scaling"):
        parse_source("scaling huge\n" + source)


def test_the_paper_template_set_generates_paper_scaled_costs() -> None:
    stub = StubClient()
    paper = CostGenerationAssistant(stub, templates="paper")
    full = CostGenerationAssistant(stub)
    behavior = Behavior.default("path")
    assert paper.generate("Drive quickly.", behavior).spec.scaling == "paper"
    assert full.generate("Drive quickly.", behavior).spec.scaling == "library"
    text = paper.messages("Drive quickly.", behavior)[0].text
    assert template_formula("contour", "paper") in text
