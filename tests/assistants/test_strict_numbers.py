"""Every number in every response model is a JSON number: ratings integers 0-10, values
finite numbers; never a boolean or a string (``"7"`` was accepted as the rating 7)."""

from __future__ import annotations

import json
from typing import Any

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
    WeightAnswer,
)
from heyrobot.assistants._base import AnswerRejected
from heyrobot.assistants._weight_retrieval import apply_weights
from heyrobot.costs import Behavior
from heyrobot.errors import LLMInvalidResponse, ReconfigurationError
from heyrobot.llm import ScriptedClient, parse_answer

TERMS = ("contour", "lag", "velocity", "acceleration", "angular_velocity")
NOT_AN_INTEGER = ["7", True, False, 7.0, "seven", None, [7]]
NOT_A_NUMBER = ["1.5", True, "fast", None, [1.5]]


def weights(rating: object = 5, value: object = 1.2) -> dict[str, Any]:
    return {
        "reason": "x",
        "ratings": [{"term": t, "rating": rating if t == "velocity" else 5} for t in TERMS],
        "params": [{"name": "v_ref", "value": value}],
    }


def cost(value: object = 1.0, low: object = 0.0, high: object = 3.0) -> dict[str, Any]:
    return {
        "reason": "x",
        "terms": [{"name": "goal", "template": "goal", "expr": None, "description": "Goal."}],
        "params": [
            {
                "name": "d_safe",
                "value": value,
                "min": low,
                "max": high,
                "unit": "m",
                "description": "Safe.",
            }
        ],
    }


def camera() -> dict[str, Any]:
    return {"reason": "x", "bullets": ["Open hall."]}


def rejected(model: type[BaseModel], answer: dict[str, Any]) -> str:
    with pytest.raises(LLMInvalidResponse) as info:
        parse_answer(json.dumps(answer), model)
    return info.value.validation_error or ""


@pytest.mark.parametrize("bad", NOT_AN_INTEGER, ids=repr)
def test_a_rating_must_be_a_json_integer(bad: object) -> None:
    assert "rating" in rejected(WeightAnswer, weights(rating=bad))
    assert "rating" in rejected(
        CostAndWeightsAnswer, {"cost": cost(), "weights": weights(rating=bad)}
    )
    assert "rating" in rejected(
        SceneAndWeightsAnswer, {"camera": camera(), "weights": weights(rating=bad)}
    )


@pytest.mark.parametrize("bad", NOT_A_NUMBER, ids=repr)
def test_a_parameter_value_must_be_a_json_number(bad: object) -> None:
    assert "value" in rejected(WeightAnswer, weights(value=bad))
    assert "params" in rejected(CostGenerationAnswer, cost(value=bad))
    assert "params" in rejected(CostGenerationAnswer, cost(low=bad))
    assert "params" in rejected(CostGenerationAnswer, cost(high=bad))
    assert "params" in rejected(
        CostAndWeightsAnswer, {"cost": cost(value=bad), "weights": weights()}
    )


def test_the_string_seven_is_rejected_in_python_too() -> None:
    with pytest.raises(ValueError, match="string"):
        Rating(term="velocity", rating="7")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="string"):
        ParamValue(name="v_ref", value="1.5")  # type: ignore[arg-type]


def test_json_numbers_are_accepted() -> None:
    answer = parse_answer(json.dumps(weights(rating=7, value=2)), WeightAnswer)
    assert [r.rating for r in answer.ratings if r.term == "velocity"] == [7]
    assert answer.params[0].value == 2.0 and type(answer.params[0].value) is float
    generated = parse_answer(json.dumps(cost(value=1, low=0, high=3)), CostGenerationAnswer)
    assert generated.params[0].value == 1.0


def test_the_schema_asks_for_ratings_from_0_to_10() -> None:
    schema = WeightAnswer.model_json_schema()
    rating = schema["$defs"]["Rating"]["properties"]["rating"]
    assert (rating["type"], rating["minimum"], rating["maximum"]) == ("integer", 0, 10)


@pytest.mark.parametrize("bad", [11, -1, 100])
def test_a_rating_outside_0_to_10_is_rejected_naming_the_term(bad: int) -> None:
    answer = parse_answer(json.dumps(weights(rating=bad)), WeightAnswer)
    with pytest.raises(AnswerRejected, match="'velocity'.*outside 0..10"):
        apply_weights(answer, Behavior.default())


@pytest.mark.parametrize("bad", ["7", True, 7.0])
def test_an_answer_built_without_validation_is_still_checked(bad: object) -> None:
    answer = WeightAnswer.model_construct(
        reason="x",
        ratings=tuple(
            Rating.model_construct(term=t, rating=bad if t == "velocity" else 5) for t in TERMS
        ),
        params=(ParamValue.model_construct(name="v_ref", value=bad),),
    )
    with pytest.raises(AnswerRejected, match="'velocity' must be an integer") as info:
        apply_weights(answer, Behavior.default())
    if not isinstance(bad, float):  # 7.0 is a fine value, not a fine rating
        assert "'v_ref' must be a finite number" in str(info.value)


def test_the_pipeline_feeds_a_string_rating_back_and_gives_up() -> None:
    text = json.dumps(weights(rating="7"))
    client = ScriptedClient(
        {
            CapabilityAnswer: [CapabilityAnswer(reason="x", route="update")],
            WeightAnswer: [text] * 3,
        }
    )
    with pytest.raises(ReconfigurationError, match="string '7'"):
        Pipeline(client, speculative=False).process("Be faster.", Behavior.default())
    assert len(client.calls) == 4  # the capability call, then three weight answers


def test_camera_answers_have_no_numbers_to_check() -> None:
    assert CameraAnswer.model_validate(camera()).bullets == ("Open hall.",)
