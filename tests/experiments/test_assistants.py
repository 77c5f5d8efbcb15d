"""The assistants battery: criteria on known costs, the stub's answers, failures, tables."""

from __future__ import annotations

import json

import pytest

from heyrobot.assistants import CapabilityAnswer
from heyrobot.costs import CostSpec, TermSpec, compile_cost, reference_spec
from heyrobot.errors import ConfigError
from heyrobot.experiments import battery, run_assistants
from heyrobot.experiments._assistants import _generation_verdict, cost_structure
from heyrobot.llm import ScriptedClient


def test_battery_has_the_papers_prompts() -> None:
    cases = battery()
    assert len(cases) == 5 * 3 + 6 + 6 + 3
    keys = [c.key for c in cases]
    assert keys[:3] == ["C1@J_path", "C1@J_goal", "C1@J_hf"]
    expected = {c.key: c.expected for c in cases if c.assistant == "capability"}
    assert expected["C1@J_goal"] == expected["C2@J_path"] == expected["C3@J_hf"] == "update"
    assert expected["C4@J_goal"] == "new_cost" and expected["C5@J_hf"] == "perceive"
    assert [c.start for c in cases if c.code == "W2"] == ["sd"]
    assert [c.code for c in battery(only=["g5", "CAM"])] == [
        "G5",
        "CAM-corridor",
        "CAM-crowded_corridor",
        "CAM-crowded_open",
    ]
    with pytest.raises(ConfigError, match="unknown prompt"):
        battery(only=["X9"])


def test_cost_structure_of_the_reference_costs() -> None:
    path = cost_structure(compile_cost(reference_spec("path")))
    assert path.path_terms == ("contour", "lag") and path.goal_terms == ()
    hf = cost_structure(compile_cost(reference_spec("hf")))
    assert hf.attracting_terms == ("closest_human_distance",) and hf.repelling_terms == ()
    hmax = cost_structure(compile_cost(reference_spec("hmax")))
    assert hmax.repelling_terms == ("inverse_human_distance",) and hmax.vanishing_terms == ()
    sd = cost_structure(compile_cost(reference_spec("sd")))
    assert sd.goal_terms == ("goal",)
    assert sd.vanishing_terms == sd.tunable_human_terms == ("safe_distance",)


def test_criteria_reject_the_wrong_structure() -> None:
    hf = cost_structure(compile_cost(reference_spec("hf")))
    assert _generation_verdict("G6", hf)[0] and not _generation_verdict("G3", hf)[0]
    constant = CostSpec(
        terms=(
            TermSpec(name="goal", template="goal", expr=None, description="Reach the goal."),
            TermSpec(
                name="keep_away",
                template=None,
                expr="if_else(closest_human_dist < 1.0, (1.0 - closest_human_dist)**2, 0)",
                description="Keep 1 m from people.",
            ),
        ),
        params=(),
    )
    ok, detail = _generation_verdict("G5", cost_structure(compile_cost(constant)))
    assert not ok and "tunable parameter" in detail
    assert _generation_verdict("G5", cost_structure(compile_cost(reference_spec("sd"))))[0]


def test_stub_passes_a_few_cases_and_times_are_recorded() -> None:
    result = run_assistants(cases=battery(only=["C4", "G5", "W2", "W5"]), trials=2)
    rates = {c.case.key: c.success_rate for c in result.cases}
    assert rates == {
        "C4@J_path": 1.0,
        "C4@J_goal": 1.0,
        "C4@J_hf": 1.0,
        "G5": 1.0,
        "W2": 1.0,
        "W5": 1.0,
    }
    times = result.times()
    assert set(times) == {"capability", "cost_generation", "weight_retrieval"}
    assert times["capability"][2] == 6 and times["cost_generation"][0] > 0
    text = result.markdown()
    assert "| G5 |" in text and "| 0.9 |" in text and "4.02 (1.63)" in text
    assert json.loads(result.to_json())["cases"][3]["code"] == "G5"


def test_a_wrong_route_and_an_error_count_as_failures() -> None:
    wrong = CapabilityAnswer(reason="scripted", route="update")
    client = ScriptedClient({CapabilityAnswer: [wrong, wrong]})
    result = run_assistants(cases=battery(only=["C4"])[:1], trials=2, llm=client)
    assert result.cases[0].success_rate == 0.0
    assert result.cases[0].answers() == {"update": 2}
    broken = run_assistants(
        cases=battery(only=["C4"])[:1], trials=1, llm=ScriptedClient({CapabilityAnswer: []})
    )
    trial = broken.cases[0].trials[0]
    assert trial.success is False and trial.answer.startswith("error")


def test_camera_cases_report_ratings() -> None:
    result = run_assistants(cases=battery(only=["CAM"])[:1], trials=1)
    trial = result.cases[0].trials[0]
    assert trial.success is None and set(trial.ratings) == {
        "contour",
        "lag",
        "velocity",
        "acceleration",
        "angular_velocity",
    }
    assert "| corridor |" in result.camera_table()
