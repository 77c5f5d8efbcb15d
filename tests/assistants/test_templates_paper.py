"""The paper's template set and the fixed route of the paper's protocol."""

from __future__ import annotations

import json
import re
from typing import Any

import pytest

from heyrobot.assistants import (
    PAPER_TEMPLATES,
    CostGenerationAnswer,
    CostGenerationAssistant,
    Pipeline,
    StubClient,
)
from heyrobot.assistants._cost_generation import offered_templates
from heyrobot.costs import Behavior, ParamSpec, TermSpec, reference_spec
from heyrobot.errors import AssistantError, ConfigError
from heyrobot.experiments import battery, run_assistants
from heyrobot.llm import ScriptedClient


def _context(assistant: CostGenerationAssistant) -> dict[str, Any]:
    text = assistant.messages("Keep clear of the people.", Behavior.default("path"))[0].text
    block = re.findall(r"```context\n(.*?)\n```", text, re.S)[-1]
    data = json.loads(block)
    assert isinstance(data, dict)
    return data


def test_paper_templates_are_the_papers_base_terms() -> None:
    assert set(PAPER_TEMPLATES) == {
        "contour",
        "lag",
        "goal",
        "velocity",
        "acceleration",
        "angular_velocity",
    }
    assert offered_templates("paper") == PAPER_TEMPLATES
    assert "safe_distance" in offered_templates("full")
    with pytest.raises(ConfigError):
        offered_templates("some")  # type: ignore[arg-type]


def test_the_context_offers_only_the_chosen_templates() -> None:
    stub = StubClient()
    full = _context(CostGenerationAssistant(stub))
    paper = _context(CostGenerationAssistant(stub, templates="paper"))
    names = {t["name"] for t in full["templates"]}
    assert {"closest_human_distance", "inverse_human_distance", "safe_distance"} <= names
    offered = [t["name"] for t in paper["templates"]]
    assert tuple(offered) == PAPER_TEMPLATES
    builtins = [p["name"] for p in paper["builtin_params"]]
    assert builtins == ["v_ref"]  # d_safe belongs to the safe_distance template


def _answer(term: TermSpec) -> CostGenerationAnswer:
    mandatory = tuple(
        TermSpec(name=name, template=name, expr=None, description=name)
        for name in ("velocity", "acceleration", "angular_velocity")
    )
    return CostGenerationAnswer(
        reason="keep a distance",
        terms=(term, *mandatory),
        params=(
            ParamSpec(name="v_ref", value=1.0, min=0.0, max=3.0, unit="m/s", description="v"),
            ParamSpec(name="d_keep", value=1.0, min=0.0, max=3.0, unit="m", description="d"),
        ),
    )


def test_a_template_that_is_not_offered_is_sent_back() -> None:
    template = TermSpec(name="safe", template="safe_distance", expr=None, description="safe")
    expression = TermSpec(
        name="safe",
        template=None,
        expr="if_else(closest_human_gap < d_keep, (d_keep - closest_human_gap)**2, 0)",
        description="Penalty inside the kept distance.",
    )
    llm = ScriptedClient({CostGenerationAnswer: [_answer(template), _answer(expression)]})
    assistant = CostGenerationAssistant(llm, templates="paper")
    generated = assistant.ask("Keep clear of the people.", Behavior.default("path"))
    assert generated.attempts == 2
    assert generated.value.spec.terms[0].expr is not None
    feedback = llm.requests[1].messages[-1].text
    assert "safe_distance" in feedback and "not offered" in feedback
    with pytest.raises(AssistantError):
        CostGenerationAssistant(
            ScriptedClient({CostGenerationAnswer: [_answer(template)] * 3}),
            templates="paper",
            max_retries=1,
        ).generate("Keep clear of the people.", Behavior.default("path"))
    # the full library accepts the template
    full = CostGenerationAssistant(ScriptedClient({CostGenerationAnswer: [_answer(template)]}))
    assert full.generate("x", Behavior.default("path")).spec.terms[0].template == "safe_distance"


def test_a_fixed_route_skips_the_capability_assistant() -> None:
    stub = StubClient()
    with Pipeline(stub, templates="paper", speculative=False) as pipeline:
        start = Behavior.default("path")
        rec = pipeline.process("Follow the reference path.", start, route="new_cost")
        assert rec.route == "new_cost" and rec.generation is not None
        assert {c.response_model for c in stub.calls} == {"CostGenerationAnswer", "WeightAnswer"}
        asked = pipeline.process("Follow the reference path.", start)
        assert asked.route == "update"
        with pytest.raises(ConfigError, match="route"):
            pipeline.process("x", start, route="later")  # type: ignore[arg-type]


def test_the_battery_runs_with_the_paper_templates() -> None:
    cases = battery(only=("G3", "G4", "G5", "G6"))
    result = run_assistants(cases=cases, trials=1, templates="paper")
    assert result.templates == "paper"
    for case in result.cases:
        answer = case.trials[0].answer
        entries = answer.split(", ")
        assert any(e.endswith("=expr") for e in entries), answer  # written as expressions
        assert {e for e in entries if not e.endswith("=expr")} <= set(PAPER_TEMPLATES), answer
        assert not answer.startswith("error"), case.trials[0].detail  # a cost that compiled
    full = run_assistants(cases=cases, trials=1)
    assert "safe_distance" in full.cases[2].trials[0].answer
    with pytest.raises(ConfigError, match="templates"):
        run_assistants(cases=cases, trials=1, templates="none")  # type: ignore[arg-type]


def test_reference_costs_still_compile_with_paper_templates() -> None:
    # A current cost built on a richer template is shown, not offered.
    assistant = CostGenerationAssistant(StubClient(), templates="paper")
    text = assistant.messages("Reach the door.", Behavior.from_spec(reference_spec("sd")))[0].text
    assert "safe_distance" in text  # the current cost is shown as it is
