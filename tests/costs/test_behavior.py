"""Behavior and weights_from_ratings."""

from __future__ import annotations

import copy

import pytest

from heyrobot.costs import (
    Behavior,
    CostLimits,
    parse_source,
    reference_spec,
    weights_from_ratings,
)
from heyrobot.errors import CostSpecError


def test_default_path_is_j_path() -> None:
    behavior = Behavior.default()
    assert [t.name for t in behavior.spec.terms] == [
        "contour",
        "lag",
        "velocity",
        "acceleration",
        "angular_velocity",
    ]
    assert dict(behavior.ratings) == dict.fromkeys(behavior.ratings, 5)
    assert behavior.params == {"v_ref": 2.5}
    assert behavior.weights == dict.fromkeys(behavior.ratings, 1.0)


def test_default_goal_is_j_goal() -> None:
    behavior = Behavior.default("goal")
    assert list(behavior.ratings) == ["goal", "velocity", "acceleration", "angular_velocity"]
    with pytest.raises(CostSpecError, match="task must be"):
        Behavior.default("dance")  # type: ignore[arg-type]


def test_default_v_ref_respects_limits() -> None:
    assert Behavior.default(limits=CostLimits(v_ref=(0.0, 1.0))).params["v_ref"] == 1.0


def test_weights_are_ratings_over_their_mean() -> None:
    assert weights_from_ratings({"a": 10, "b": 5, "c": 0}) == {"a": 2.0, "b": 1.0, "c": 0.0}
    for bad in ({}, {"a": 0, "b": 0}, {"a": 11}, {"a": -1}, {"a": 2.5}, {"a": True}):
        with pytest.raises(CostSpecError):
            weights_from_ratings(bad)  # type: ignore[arg-type]


def test_with_ratings_and_params_are_validated_copies() -> None:
    behavior = Behavior.default()
    faster = behavior.with_params({"v_ref": 2.9}).with_ratings({"velocity": 9})
    assert faster.params["v_ref"] == 2.9
    assert faster.ratings["velocity"] == 9
    assert behavior.params["v_ref"] == 2.5  # unchanged
    assert faster.spec.param("v_ref").value == 2.9  # the spec shows the current value
    assert "param v_ref = 2.9" in faster.spec.to_source()
    assert behavior.with_params({"v_ref": 99.0}).params["v_ref"] == 3.0  # clamped
    with pytest.raises(CostSpecError, match="unknown term"):
        behavior.with_ratings({"speed": 3})
    with pytest.raises(CostSpecError, match="unknown parameter"):
        behavior.with_params({"d_safe": 1.0})
    with pytest.raises(CostSpecError, match="between 0 and 10"):
        behavior.with_ratings({"velocity": 12})
    with pytest.raises(CostSpecError, match="finite"):
        behavior.with_params({"v_ref": float("nan")})


def test_constructor_requires_a_rating_per_term() -> None:
    spec = reference_spec("sd")
    with pytest.raises(CostSpecError, match="missing: goal"):
        Behavior(spec=spec, ratings={"safe_distance": 5})
    behavior = Behavior.from_spec(spec, ratings={"safe_distance": 8}, params={"d_safe": 2.0})
    assert behavior.ratings["safe_distance"] == 8
    assert behavior.ratings["goal"] == 5
    assert behavior.params == {"v_ref": 2.5, "d_safe": 2.0}


def test_from_spec_adds_mandatory_terms() -> None:
    spec = reference_spec("goal")
    spec = spec.model_copy(update={"terms": spec.terms[:1], "params": ()})
    behavior = Behavior.from_spec(spec)
    assert list(behavior.ratings) == ["goal", "velocity", "acceleration", "angular_velocity"]
    assert "rating 5" in behavior.to_source()


def test_behavior_source_reads_back_as_its_spec() -> None:
    behavior = Behavior.from_spec(reference_spec("sd"), params={"d_safe": 1.7})
    assert parse_source(behavior.to_source()) == behavior.spec
    assert "param d_safe = 1.7" in behavior.to_source()


def test_behavior_can_be_copied_for_worker_processes() -> None:
    behavior = Behavior.from_spec(reference_spec("sd"), ratings={"goal": 9})
    clone = copy.deepcopy(behavior)
    assert clone == behavior
    assert clone.ratings["goal"] == 9
    with pytest.raises(TypeError):
        clone.ratings["goal"] = 1  # type: ignore[index]
