"""Assistants and pipeline against scripted answers: valid, repaired, exhausted, hostile."""

from __future__ import annotations

import json

import pytest

from heyrobot.assistants import (
    CameraAnswer,
    CapabilityAnswer,
    CostGenerationAnswer,
    CostGenerationAssistant,
    ParamValue,
    Pipeline,
    Rating,
    WeightAnswer,
    WeightRetrievalAssistant,
)
from heyrobot.costs import Behavior, ParamSpec, TermSpec
from heyrobot.errors import (
    AssistantError,
    ConfigError,
    LLMConnectionError,
    ReconfigurationError,
)
from heyrobot.llm import ScriptedClient, strict_json_schema

PNG_1x1 = (
    b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\x00\x00\x00\x01\x00\x00\x00\x01\x08\x02\x00\x00"
    b"\x00\x90wS\xde\x00\x00\x00\x0cIDATx\x9cc\xf8\xcf\xc0\x00\x00\x03\x01\x01\x00\xc9\xfe"
    b"\x92\xef\x00\x00\x00\x00IEND\xaeB`\x82"
)


def ratings(**z: int) -> tuple[Rating, ...]:
    return tuple(Rating(term=k, rating=v) for k, v in z.items())


def path_weights(v_ref: float = 1.2, a: int = 8) -> WeightAnswer:
    return WeightAnswer(
        reason="Slower and smoother.",
        ratings=ratings(contour=5, lag=5, velocity=5, acceleration=a, angular_velocity=5),
        params=(ParamValue(name="v_ref", value=v_ref),),
    )


UPDATE = CapabilityAnswer(reason="Weights suffice.", route="update")
NEW = CapabilityAnswer(reason="Needs a goal term.", route="new_cost")
PERCEIVE = CapabilityAnswer(reason="Look around.", route="perceive")

GOAL_COST = CostGenerationAnswer(
    reason="Goal plus safe distance.",
    terms=(
        TermSpec(name="goal", template="goal", expr=None, description="Reach the goal."),
        TermSpec(
            name="keep_away",
            template=None,
            expr="if_else(closest_human_dist < d_safe, (d_safe - closest_human_dist)**2, 0)",
            description="Keep d_safe from humans.",
        ),
    ),
    params=(ParamSpec(name="d_safe", value=1.0, min=0.0, max=3.0, unit="m", description="Safe."),),
)


def hostile_cost(expr: str) -> str:
    return json.dumps(
        {
            "reason": "x",
            "terms": [{"name": "evil", "template": None, "expr": expr, "description": "x"}],
            "params": [],
        }
    )


def test_response_models_are_strict_schema_compatible() -> None:
    for model in (CapabilityAnswer, CostGenerationAnswer, CameraAnswer, WeightAnswer):
        schema = strict_json_schema(model)
        assert schema["additionalProperties"] is False
        assert list(schema["properties"])[0] == "reason"
        assert set(schema["required"]) == set(schema["properties"])


def test_update_route_applies_weights_and_params() -> None:
    client = ScriptedClient({CapabilityAnswer: [UPDATE], WeightAnswer: [path_weights()]})
    pipeline = Pipeline(client)
    start = Behavior.default()
    result = pipeline.process("Drive carefully.", start)
    assert result.route == "update"
    assert result.behavior.params["v_ref"] == pytest.approx(1.2)
    assert result.behavior.weights["acceleration"] > start.weights["acceleration"]
    assert not result.structure_changed
    assert result.round_trips == 1
    assert "v_ref 2.5 -> 1.2 m/s" in result.summary
    assert "acceleration weight 1 -> 1.43" in result.summary
    assert pipeline.history == ("Drive carefully.",)


def test_out_of_bounds_parameter_is_clamped_not_rejected() -> None:
    client = ScriptedClient({CapabilityAnswer: [UPDATE], WeightAnswer: [path_weights(v_ref=9.0)]})
    result = Pipeline(client).process("Go as fast as you can.", Behavior.default())
    assert result.behavior.params["v_ref"] == pytest.approx(3.0)
    assert result.clamped == ("v_ref",)


@pytest.mark.parametrize(
    ("bad", "complaint"),
    [
        (
            WeightAnswer(
                reason="x",
                ratings=ratings(contour=5, lag=5, velocity=5, acceleration=12, angular_velocity=5),
                params=(),
            ),
            "outside 0..10",
        ),
        (
            WeightAnswer(
                reason="x",
                ratings=ratings(contour=5, lag=5, speed=5, acceleration=5, angular_velocity=5),
                params=(),
            ),
            "unknown term 'speed'",
        ),
        (
            WeightAnswer(
                reason="x", ratings=ratings(contour=5, lag=5, velocity=5, acceleration=5), params=()
            ),
            "no rating for angular_velocity",
        ),
        (
            WeightAnswer(
                reason="x",
                ratings=ratings(contour=5, lag=5, velocity=5, acceleration=5, angular_velocity=5),
                params=(ParamValue(name="vref", value=1.0),),
            ),
            "unknown parameter 'vref'",
        ),
        ('{"reason": "x", "ratings": "lots"}', "ratings"),
    ],
)
def test_invalid_weight_answer_is_repaired(bad: object, complaint: str) -> None:
    client = ScriptedClient({WeightAnswer: [bad, path_weights()]})  # type: ignore[list-item]
    assistant = WeightRetrievalAssistant(client)
    asked = assistant.ask("Be smoother.", Behavior.default())
    assert asked.attempts == 2
    assert asked.value.behavior.ratings["acceleration"] == 8
    feedback = client.requests[1].messages
    assert feedback[-2].role == "assistant"
    assert feedback[-1].role == "user"
    assert complaint in feedback[-1].text


def test_exhausted_retries_leave_behaviour_and_history_unchanged() -> None:
    bad = WeightAnswer(reason="x", ratings=ratings(contour=11), params=())
    client = ScriptedClient({CapabilityAnswer: [UPDATE], WeightAnswer: [bad, bad, bad]})
    pipeline = Pipeline(client, max_retries=2)
    start = Behavior.default()
    with pytest.raises(ReconfigurationError, match="unchanged") as info:
        pipeline.process("Be faster.", start)
    cause = info.value.__cause__
    assert isinstance(cause, AssistantError)
    assert "3 attempt(s)" in str(cause) and "outside 0..10" in str(cause)
    assert pipeline.history == ()
    assert start == Behavior.default()


@pytest.mark.parametrize(
    "expr",
    [
        "__import__('os').system('x')",
        "x.__class__",
        "open('/etc/passwd')",
        "eval('1')",
        "[v for v in (1, 2)]",
        "lambda: v",
        "v ** v",
        "undefined_symbol * v",
        "-(v ** 2)",
    ],
)
def test_hostile_cost_answers_are_rejected(expr: str) -> None:
    client = ScriptedClient([hostile_cost(expr)] * 3)
    assistant = CostGenerationAssistant(client, max_retries=2)
    with pytest.raises(AssistantError, match="cost generation") as info:
        assistant.generate("Do something.", Behavior.default())
    assert len(client.calls) == 3
    assert info.value.__cause__ is not None


def test_hostile_cost_answer_is_repaired_with_the_compiler_message() -> None:
    client = ScriptedClient([hostile_cost("__import__('os').system('x')"), GOAL_COST])
    generated = CostGenerationAssistant(client).generate("Reach the goal.", Behavior.default())
    names = [t.name for t in generated.spec.terms]
    assert names[:2] == ["goal", "keep_away"]
    assert {"velocity", "acceleration", "angular_velocity"} <= set(names)
    feedback = client.requests[1].messages[-1].text
    assert "rejected" in feedback and "evil" in feedback


def test_new_cost_route_runs_generation_then_weights_on_the_new_cost() -> None:
    weights = WeightAnswer(
        reason="x",
        ratings=ratings(goal=8, keep_away=7, velocity=5, acceleration=5, angular_velocity=5),
        params=(ParamValue(name="d_safe", value=1.5),),
    )

    def by_cost(messages: object, model: object) -> WeightAnswer:
        text = messages[0].text  # type: ignore[index]
        return weights if "keep_away" in text else path_weights()

    client = ScriptedClient(
        {CapabilityAnswer: [NEW], CostGenerationAnswer: [GOAL_COST], WeightAnswer: [by_cost] * 2}
    )
    start = Behavior.default()
    pipeline = Pipeline(client, speculative=False)  # the paper's chain of assistants
    result = pipeline.process("Go to the goal keeping 1.5 m from people.", start)
    assert result.route == "new_cost"
    assert result.structure_changed
    assert result.behavior.params["d_safe"] == pytest.approx(1.5)
    assert result.behavior.params["v_ref"] == pytest.approx(start.params["v_ref"])
    assert result.round_trips == 3
    assert result.generation == GOAL_COST
    # the weight request for the new cost marks never-rated terms with a null rating
    weight_requests = [r for r in client.requests if r.response_model is WeightAnswer]
    context = weight_requests[-1].messages[0].text
    assert '"rating": null' in context and '"name": "keep_away"' in context


def test_perceive_without_image_source_fails_clearly() -> None:
    client = ScriptedClient({CapabilityAnswer: [PERCEIVE], WeightAnswer: [path_weights()]})
    pipeline = Pipeline(client)
    with pytest.raises(ReconfigurationError) as info:
        pipeline.process("Adapt to the environment.", Behavior.default())
    assert isinstance(info.value.__cause__, AssistantError)
    assert "image_source" in str(info.value.__cause__)


def test_perceive_route_sends_the_image_and_uses_the_description() -> None:
    camera = CameraAnswer(reason="A corridor.", bullets=("Narrow corridor", "Crowded"))

    def by_source(messages: object, model: object) -> WeightAnswer:
        text = messages[0].text  # type: ignore[index]
        return path_weights(v_ref=1.0 if '"source": "camera"' in text else 1.2)

    client = ScriptedClient(
        {CapabilityAnswer: [PERCEIVE], CameraAnswer: [camera], WeightAnswer: [by_source] * 2}
    )
    result = Pipeline(client, image_source=lambda: PNG_1x1, speculative=False).process(
        "Adapt to the environment.", Behavior.default()
    )
    assert result.route == "perceive"
    assert result.camera == camera
    assert result.behavior.params["v_ref"] == pytest.approx(1.0)
    camera_request = next(r for r in client.requests if r.response_model is CameraAnswer)
    assert camera_request.messages[0].images == (PNG_1x1,)
    last_weights = [r for r in client.requests if r.response_model is WeightAnswer][-1]
    assert "- Narrow corridor" in last_weights.messages[0].text
    assert '"source": "camera"' in last_weights.messages[0].text


def test_transport_errors_propagate_as_cause() -> None:
    client = ScriptedClient(
        {CapabilityAnswer: [LLMConnectionError("down")], WeightAnswer: [path_weights()]}
    )
    with pytest.raises(ReconfigurationError) as info:
        Pipeline(client).process("Be faster.", Behavior.default())
    assert isinstance(info.value.__cause__, LLMConnectionError)


@pytest.mark.parametrize("query", ["", "   ", "x" * 2001])
def test_bad_queries_are_rejected_before_any_call(query: str) -> None:
    client = ScriptedClient([])
    with pytest.raises(ConfigError):
        Pipeline(client).process(query, Behavior.default())
    assert client.calls == ()


def test_bad_options_are_rejected() -> None:
    with pytest.raises(ConfigError):
        Pipeline(ScriptedClient([]), max_retries=-1)
    with pytest.raises(ConfigError):
        Pipeline(ScriptedClient([]), max_history=-1)
    with pytest.raises(ConfigError):
        Pipeline(ScriptedClient([]), image_source=b"not callable")  # type: ignore[arg-type]
