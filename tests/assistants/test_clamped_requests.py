"""A value asked for outside its bounds is clamped and the outcome says so, for every
backend: the offline model turned "keep 50 m" into 3 m and "keep -1 m" into 1 m silently."""

from __future__ import annotations

import pytest

from heyrobot.assistants import (
    CapabilityAnswer,
    ClampedParam,
    CostAndWeightsAnswer,
    CostGenerationAnswer,
    ParamValue,
    Pipeline,
    Rating,
    StubClient,
    WeightAnswer,
    summarize_change,
)
from heyrobot.costs import Behavior, ParamSpec, TermSpec
from heyrobot.llm import ScriptedClient

UPDATE = CapabilityAnswer(reason="Weights suffice.", route="update")
NEW = CapabilityAnswer(reason="Needs a safe distance.", route="new_cost")
PATH_TERMS = ("contour", "lag", "velocity", "acceleration", "angular_velocity")
SAFE_TERMS = ("contour", "lag", "keep_away", "velocity", "acceleration", "angular_velocity")


def weights(terms: tuple[str, ...], **values: float) -> WeightAnswer:
    return WeightAnswer(
        reason="x",
        ratings=tuple(Rating(term=t, rating=5) for t in terms),
        params=tuple(ParamValue(name=k, value=v) for k, v in values.items()),
    )


def safe_cost(d_safe: float) -> CostGenerationAnswer:
    return CostGenerationAnswer(
        reason="Path plus a safe distance.",
        terms=(
            TermSpec(name="contour", template="contour", expr=None, description="Path."),
            TermSpec(name="lag", template="lag", expr=None, description="Progress."),
            TermSpec(name="keep_away", template="safe_distance", expr=None, description="Safe."),
        ),
        params=(
            ParamSpec(name="d_safe", value=d_safe, min=0.0, max=3.0, unit="m", description="S."),
        ),
    )


@pytest.mark.parametrize("speculative", [True, False])
@pytest.mark.parametrize(
    ("query", "asked", "used", "side"),
    [
        ("Keep 50 m from people.", 50.0, 3.0, "above"),
        ("Keep -1 m from people.", -1.0, 0.0, "below"),
        ("Keep minus one metre from the pedestrians.", -1.0, 0.0, "below"),
    ],
)
def test_the_offline_model_reports_a_clamped_distance(
    query: str, asked: float, used: float, side: str, speculative: bool
) -> None:
    result = Pipeline(StubClient(), speculative=speculative).process(query, Behavior.default())
    assert result.route == "new_cost"
    assert result.behavior.params["d_safe"] == used
    assert result.clamped == ("d_safe",)
    (clamp,) = result.clamps
    assert (clamp.name, clamp.asked, clamp.value) == ("d_safe", asked, used)
    assert f"Not as asked: d_safe {asked:.3g} m is {side} its bound {used:.3g} m" in result.summary


@pytest.mark.parametrize("speculative", [True, False])
def test_the_offline_model_reports_a_clamped_speed_and_following_distance(
    speculative: bool,
) -> None:
    pipeline = Pipeline(StubClient(), speculative=speculative)
    fast = pipeline.process("Drive at 10 m/s.", Behavior.default())
    assert fast.route == "update" and fast.behavior.params["v_ref"] == 3.0
    assert "v_ref 10 m/s is above its bound 3 m/s: set to 3 m/s" in fast.summary
    far = pipeline.process("Follow the closest human at 50 m.", Behavior.default())
    assert far.route == "new_cost" and far.behavior.params["d_follow"] == 5.0
    assert "d_follow 50 m is above its bound 5 m" in far.summary


def test_a_request_within_the_bounds_reports_nothing() -> None:
    result = Pipeline(StubClient()).process("Keep 1.5 m from people.", Behavior.default())
    assert result.behavior.params["d_safe"] == 1.5
    assert result.clamps == () and "Not as asked" not in result.summary


def test_a_scripted_update_out_of_bounds_is_reported() -> None:
    client = ScriptedClient(
        {CapabilityAnswer: [UPDATE], WeightAnswer: [weights(PATH_TERMS, v_ref=9.0)]}
    )
    result = Pipeline(client).process("Go as fast as you can.", Behavior.default())
    assert result.clamps == (
        ClampedParam(name="v_ref", asked=9.0, value=3.0, low=0.0, high=3.0, unit="m/s"),
    )
    assert result.summary.endswith(
        "Not as asked: v_ref 9 m/s is above its bound 3 m/s: set to 3 m/s."
    )


def test_a_value_clamped_in_the_generated_cost_is_reported() -> None:
    # The cost asks for 50 m; the weight answer leaves d_safe as it is, so 3 m is what counts.
    client = ScriptedClient(
        {
            CapabilityAnswer: [NEW],
            CostGenerationAnswer: [safe_cost(50.0)],
            WeightAnswer: [weights(SAFE_TERMS)],
        }
    )
    result = Pipeline(client, speculative=False).process("Keep 50 m.", Behavior.default())
    assert result.behavior.params["d_safe"] == 3.0
    assert [(c.name, c.asked, c.value) for c in result.clamps] == [("d_safe", 50.0, 3.0)]
    assert "d_safe 50 m is above its bound 3 m" in result.summary


def test_a_generated_value_the_weights_then_set_is_not_reported() -> None:
    client = ScriptedClient(
        {
            CapabilityAnswer: [NEW],
            CostGenerationAnswer: [safe_cost(50.0)],
            WeightAnswer: [weights(SAFE_TERMS, d_safe=2.0)],
        }
    )
    result = Pipeline(client, speculative=False).process("Keep 2 m.", Behavior.default())
    assert result.behavior.params["d_safe"] == 2.0
    assert result.clamps == ()


def test_a_combined_answer_out_of_bounds_is_reported() -> None:
    combined = CostAndWeightsAnswer(cost=safe_cost(1.0), weights=weights(SAFE_TERMS, d_safe=-4.0))
    client = ScriptedClient(
        {
            CapabilityAnswer: [NEW],
            CostAndWeightsAnswer: [combined],
            WeightAnswer: [weights(PATH_TERMS)],
        }
    )
    result = Pipeline(client).process("Keep your distance.", Behavior.default())
    assert result.round_trips == 1
    assert result.behavior.params["d_safe"] == 0.0
    assert "d_safe -4 m is below its bound 0 m: set to 0 m" in result.summary


def test_the_summary_names_every_clamped_value() -> None:
    old = Behavior.default()
    clamps = (
        ClampedParam(name="v_ref", asked=7.0, value=3.0, low=0.0, high=3.0, unit="m/s"),
        ClampedParam(name="gain", asked=-2.0, value=0.0, low=0.0, high=1.0, unit="-"),
    )
    text = summarize_change(old, old, route="update", clamps=clamps)
    assert text.endswith(
        "Not as asked: v_ref 7 m/s is above its bound 3 m/s: set to 3 m/s; "
        "gain -2 is below its bound 0: set to 0."
    )
