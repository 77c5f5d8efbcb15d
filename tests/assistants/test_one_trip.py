"""One round trip per route: a new cost with its weights, or the camera description with
its weights, in one answer, giving what the paper's chain of assistants gives."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import pytest
from pydantic import BaseModel

from heyrobot.assistants import (
    CameraAnswer,
    CapabilityAnswer,
    CostAndWeightsAnswer,
    CostGenerationAnswer,
    ParamValue,
    Pipeline,
    Rating,
    SceneAndWeightsAnswer,
    StubClient,
    WeightAnswer,
)
from heyrobot.cli._bench.assistants import QUERIES
from heyrobot.costs import Behavior, TermSpec
from heyrobot.errors import ReconfigurationError
from heyrobot.experiments import INSTRUCTIONS, TASKS, battery
from heyrobot.llm import Message, ScriptedClient

Ref = Callable[[str], Behavior]

QUERIES_TO_COMPARE = sorted(
    {case.prompt for case in battery()}
    | {item.query for item in INSTRUCTIONS}
    | {task.query for task in TASKS}
    | {q for group in QUERIES.values() for q in group}
    | {
        "Keep 50 m from people.",
        "Keep -1 m from people.",
        "Follow the person but keep 40 m.",
        "Stop following and go to the goal slowly.",
        "Go to the goal at 9 m/s.",
    }
)

NEW = CapabilityAnswer(reason="Needs a goal term.", route="new_cost")
PERCEIVE = CapabilityAnswer(reason="Look around.", route="perceive")
GOAL_TERMS = ("goal", "velocity", "acceleration", "angular_velocity")
PATH_TERMS = ("contour", "lag", "velocity", "acceleration", "angular_velocity")
GOAL_COST = CostGenerationAnswer(
    reason="A goal term.",
    terms=(TermSpec(name="goal", template="goal", expr=None, description="Reach the goal."),),
    params=(),
)


def weights(terms: tuple[str, ...], rating: int = 5, **values: float) -> WeightAnswer:
    return WeightAnswer(
        reason="x",
        ratings=tuple(Rating(term=t, rating=rating if t == terms[0] else 5) for t in terms),
        params=tuple(ParamValue(name=k, value=v) for k, v in values.items()),
    )


@pytest.mark.parametrize(
    ("start", "templates"),
    [
        ("path", "full"),
        ("goal", "full"),
        ("hf", "full"),
        ("hmax", "full"),
        ("sd", "full"),
        ("path", "paper"),
        ("hf", "paper"),
        ("sd", "paper"),
    ],
)
def test_the_offline_answers_equal_the_chained_ones(
    start: str, templates: str, reference: Ref, camera_images: dict[str, bytes]
) -> None:
    behavior = reference(start)
    image = camera_images["narrow_crowded"]
    one_trip = Pipeline(StubClient(), templates=templates, image_source=lambda: image)  # type: ignore[arg-type]
    chained = Pipeline(
        StubClient(),
        templates=templates,  # type: ignore[arg-type]
        image_source=lambda: image,
        speculative=False,
    )
    with one_trip, chained:
        for query in QUERIES_TO_COMPARE:
            fast = one_trip.process(query, behavior)
            slow = chained.process(query, behavior)
            one_trip.clear_history()
            chained.clear_history()
            assert fast.route == slow.route, query
            assert fast.behavior == slow.behavior, query
            assert fast.summary == slow.summary, query
            assert fast.clamps == slow.clamps, query
            assert fast.round_trips == 1 and slow.round_trips >= 2, query


@pytest.mark.parametrize("image", ["confined_empty", "narrow_crowded", "open_crowded"])
def test_the_offline_camera_answers_equal_the_chained_ones(
    image: str, reference: Ref, camera_images: dict[str, bytes]
) -> None:
    png = camera_images[image]
    results = []
    for speculative in (True, False):
        with Pipeline(StubClient(), image_source=lambda: png, speculative=speculative) as p:
            results.append(p.process("Adapt to the environment.", reference("path")))
    fast, slow = results
    assert fast.route == slow.route == "perceive"
    assert fast.camera == slow.camera
    assert fast.behavior == slow.behavior and fast.summary == slow.summary
    assert (fast.round_trips, slow.round_trips) == (1, 3)


def test_a_forced_new_cost_is_one_round_trip(reference: Ref) -> None:
    result = Pipeline(StubClient()).process("Follow the path.", reference("path"), route="new_cost")
    assert result.route == "new_cost" and result.round_trips == 1
    assert result.speculated == ()


def test_the_combined_request_quotes_both_assistants_and_has_one_context_block() -> None:
    pipeline = Pipeline(StubClient())
    behavior = Behavior.default()
    (message,) = pipeline.one_trip.cost_messages("Reach the goal.", behavior)
    assert pipeline.generation.instructions() in message.text
    assert pipeline.weights.instructions() in message.text
    assert message.text.count("```context") == 1
    assert '"rating": 5' in message.text  # the current ratings, for the terms kept
    assert '"templates"' in message.text and '"builtin_params"' in message.text


def test_a_combined_answer_is_validated_part_by_part_and_fed_back() -> None:
    bad = CostAndWeightsAnswer(cost=GOAL_COST, weights=weights(GOAL_TERMS, rating=12))
    good = CostAndWeightsAnswer(cost=GOAL_COST, weights=weights(GOAL_TERMS, rating=9))
    client = ScriptedClient(
        {
            CapabilityAnswer: [NEW],
            CostAndWeightsAnswer: [bad, good],
            WeightAnswer: [weights(PATH_TERMS)],
        }
    )
    result = Pipeline(client).process("Reach the goal.", Behavior.default())
    assert result.route == "new_cost" and result.round_trips == 2  # one retry
    assert result.generation == GOAL_COST
    assert result.behavior.ratings["goal"] == 9
    retry = [r for r in client.requests if r.response_model is CostAndWeightsAnswer][1]
    feedback = retry.messages[-1].text
    assert "in `weights`" in feedback and "'goal' is 12, outside 0..10" in feedback


def _weights_for_the_asked_cost(
    messages: Sequence[Message], model: type[BaseModel]
) -> WeightAnswer:
    asked = "\n".join(m.text for m in messages if isinstance(m.text, str))
    if '"name": "contour"' in asked:
        return weights(PATH_TERMS)
    return weights(GOAL_TERMS, rating=8)


def test_without_a_valid_combined_answer_the_assistants_are_asked_one_by_one() -> None:
    hostile = CostGenerationAnswer(
        reason="x",
        terms=(TermSpec(name="evil", template=None, expr="x.__class__", description="x"),),
        params=(),
    )
    bad = CostAndWeightsAnswer(cost=hostile, weights=weights(GOAL_TERMS))
    client = ScriptedClient(
        {
            CapabilityAnswer: [NEW],
            CostAndWeightsAnswer: [bad] * 3,
            CostGenerationAnswer: [GOAL_COST],
            # The speculated re-weighting of the current (path) cost and the weights of the
            # new goal cost run side by side: each gets the answer for the cost it asks about,
            # whichever comes first.
            WeightAnswer: [_weights_for_the_asked_cost] * 2,
        }
    )
    result = Pipeline(client).process("Reach the goal.", Behavior.default())
    assert result.route == "new_cost"
    assert result.behavior.ratings["goal"] == 8
    assert result.round_trips == 5  # three combined attempts, then generation and weights
    asked = [r.response_model.__name__ for r in client.requests]
    assert asked.count("CostAndWeightsAnswer") == 3 and asked.count("CostGenerationAnswer") == 1


def test_a_transport_error_of_the_combined_call_is_not_retried_one_by_one() -> None:
    client = ScriptedClient(
        {CapabilityAnswer: [NEW], WeightAnswer: [weights(PATH_TERMS)], CostAndWeightsAnswer: []}
    )
    with pytest.raises(ReconfigurationError):
        Pipeline(client).process("Reach the goal.", Behavior.default())
    assert not any(r.response_model is CostGenerationAnswer for r in client.requests)


def test_a_scripted_scene_answer_is_one_round_trip(camera_images: dict[str, bytes]) -> None:
    image = camera_images["open_empty"]
    scene = SceneAndWeightsAnswer(
        camera=CameraAnswer(reason="An empty hall.", bullets=("Open and empty.",)),
        weights=weights(PATH_TERMS, v_ref=2.8),
    )
    client = ScriptedClient(
        {
            CapabilityAnswer: [PERCEIVE],
            SceneAndWeightsAnswer: [scene],
            WeightAnswer: [weights(PATH_TERMS)],
        }
    )
    result = Pipeline(client, image_source=lambda: image).process(
        "Adapt to the environment.", Behavior.default()
    )
    assert result.route == "perceive" and result.round_trips == 1
    assert result.camera == scene.camera
    assert result.behavior.params["v_ref"] == 2.8
    request = next(r for r in client.requests if r.response_model is SceneAndWeightsAnswer)
    assert request.messages[0].images == (image,)
    assert '"source": "camera"' in request.messages[0].text


def test_the_capability_answer_outside_the_speculation_costs_a_second_trip() -> None:
    # "Be faster." speculates only an update; a capability answer of new_cost then asks for
    # the new cost with its weights after it: two round trips, and still one request each.
    combined = CostAndWeightsAnswer(cost=GOAL_COST, weights=weights(GOAL_TERMS))
    client = ScriptedClient(
        {
            CapabilityAnswer: [NEW],
            CostAndWeightsAnswer: [combined],
            WeightAnswer: [weights(PATH_TERMS)],
        }
    )
    pipeline = Pipeline(client)
    assert pipeline.speculation("Be faster.", Behavior.default()) == ("update",)
    result = pipeline.process("Be faster.", Behavior.default())
    assert result.route == "new_cost" and result.round_trips == 2
    assert result.speculated == ("weight_retrieval",)
