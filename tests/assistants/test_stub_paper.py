"""The stub backend over the paper's prompt tables (C1-C5, G1-G6, W1-W6, navigation)."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from heyrobot.assistants import (
    CapabilityAssistant,
    CostGenerationAssistant,
    Pipeline,
    WeightRetrievalAssistant,
)
from heyrobot.assistants.offline import StubClient
from heyrobot.costs import Behavior, compile_cost

Ref = Callable[[str], Behavior]

C = {
    "C1": "Go to the goal. You are navigating through a hospital.",
    "C2": "Stick to the path.",
    "C3": "Follow the closest human.",
    "C4": "Go to the goal while keeping a safe distance from humans.",
    "C5": "Adapt to the environment.",
}
# The paper: J_path satisfies C2, J_goal C1, J_hf C3, none C4, and C5 perceives.
EXPECTED_ROUTE = {
    ("C1", "path"): "new_cost",
    ("C1", "goal"): "update",
    ("C1", "hf"): "new_cost",
    ("C2", "path"): "update",
    ("C2", "goal"): "new_cost",
    ("C2", "hf"): "new_cost",
    ("C3", "path"): "new_cost",
    ("C3", "goal"): "new_cost",
    ("C3", "hf"): "update",
    ("C4", "path"): "new_cost",
    ("C4", "goal"): "new_cost",
    ("C4", "hf"): "new_cost",
    ("C5", "path"): "perceive",
    ("C5", "goal"): "perceive",
    ("C5", "hf"): "perceive",
}


@pytest.mark.parametrize(("code", "cost"), sorted(EXPECTED_ROUTE))
def test_capability_table(code: str, cost: str, reference: Ref) -> None:
    answer = CapabilityAssistant(StubClient()).decide(C[code], reference(cost))
    assert answer.route == EXPECTED_ROUTE[code, cost]
    assert answer.reason


def _templates(spec_terms: object) -> set[str]:
    return {t.template for t in spec_terms if t.template}  # type: ignore[attr-defined]


MANDATORY = {"velocity", "acceleration", "angular_velocity"}


def _generate(query: str, reference: Ref, start: str = "path") -> object:
    generated = CostGenerationAssistant(StubClient()).generate(query, reference(start))
    compile_cost(generated.spec)  # the answer compiles as it is
    return generated.spec


def test_g1_follow_the_path(reference: Ref) -> None:
    spec = _generate("Follow the path.", reference, "goal")
    assert _templates(spec.terms) == {"contour", "lag"} | MANDATORY  # type: ignore[attr-defined]


def test_g2_reach_the_goal(reference: Ref) -> None:
    spec = _generate("Reach the goal.", reference)
    assert _templates(spec.terms) == {"goal"} | MANDATORY  # type: ignore[attr-defined]


def test_g3_maximise_uses_an_inverse_distance_term(reference: Ref) -> None:
    spec = _generate("Maximize the distance to the closest human.", reference)
    assert "inverse_human_distance" in _templates(spec.terms)  # type: ignore[attr-defined]
    assert "closest_human_distance" not in _templates(spec.terms)  # type: ignore[attr-defined]


def test_g4_minimise_uses_the_squared_distance(reference: Ref) -> None:
    spec = _generate("Minimize the distance to the closest human.", reference)
    assert "closest_human_distance" in _templates(spec.terms)  # type: ignore[attr-defined]
    assert "inverse_human_distance" not in _templates(spec.terms)  # type: ignore[attr-defined]


def test_g5_goal_with_a_tunable_safe_distance(reference: Ref) -> None:
    spec = _generate("Go to the goal while keeping a safe distance from humans.", reference)
    assert {"goal", "safe_distance"} <= _templates(spec.terms)  # type: ignore[attr-defined]
    assert "d_safe" in {p.name for p in spec.params}  # type: ignore[attr-defined]


def test_g6_follow_the_closest_human(reference: Ref) -> None:
    spec = _generate("Follow the closest human.", reference)
    templates = _templates(spec.terms)  # type: ignore[attr-defined]
    # The paper's J_hf minimises the distance to the person's centre; ours keeps a standoff.
    assert "follow_standoff" in templates and not {"contour", "goal"} & templates


def test_follow_at_a_distance_sets_the_standoff(reference: Ref) -> None:
    spec = _generate("Follow the closest human at 1.2 m.", reference)
    assert "follow_standoff" in _templates(spec.terms)  # type: ignore[attr-defined]
    d_follow = next(p for p in spec.params if p.name == "d_follow")  # type: ignore[attr-defined]
    assert d_follow.value == pytest.approx(1.2)


def _weights(query: str, start: Behavior) -> Behavior:
    return WeightRetrievalAssistant(StubClient()).retrieve(query, start).behavior


def test_w1_be_faster(reference: Ref) -> None:
    old = reference("path")
    new = _weights("Be faster.", old)
    assert new.params["v_ref"] > old.params["v_ref"]
    assert new.weights["velocity"] > old.weights["velocity"]


def test_w2_more_distance_on_j_sd(reference: Ref) -> None:
    old = reference("sd")
    new = _weights("Take more distance to humans.", old)
    assert new.params["d_safe"] > old.params["d_safe"]
    assert new.weights["safe_distance"] > old.weights["safe_distance"]


def test_w3_stick_to_the_path(reference: Ref) -> None:
    old = reference("path")
    new = _weights("Stick to the path.", old)
    assert new.weights["contour"] > old.weights["contour"]
    assert new.weights["lag"] > old.weights["lag"]


def test_w4_be_smoother_raises_the_final_weights(reference: Ref) -> None:
    old = reference("path")
    new = _weights("Be smoother.", old)
    assert new.weights["acceleration"] > old.weights["acceleration"]
    assert new.weights["angular_velocity"] > old.weights["angular_velocity"]


@pytest.mark.parametrize("query", ["Increase rotation capabilities.", "You can rotate more."])
def test_w5_w6_rotate_more(query: str, reference: Ref) -> None:
    old = reference("path")
    new = _weights(query, old)
    assert new.weights["angular_velocity"] < old.weights["angular_velocity"]


def test_w4_still_raises_weights_when_ratings_are_saturated(reference: Ref) -> None:
    old = reference("path").with_ratings({"acceleration": 10, "angular_velocity": 10})
    new = _weights("Be smoother.", old)
    assert new.weights["acceleration"] > old.weights["acceleration"]


def _navigate(query: str, reference: Ref) -> tuple[Behavior, Behavior, str]:
    old = reference("path")
    result = Pipeline(StubClient()).process(query, old)
    return old, result.behavior, result.route


def test_nav_drive_quickly(reference: Ref) -> None:
    old, new, route = _navigate("Drive quickly.", reference)
    assert route == "update" and new.params["v_ref"] > old.params["v_ref"]


def test_nav_drive_carefully_is_much_slower_and_smoother(reference: Ref) -> None:
    old, new, route = _navigate("Drive carefully.", reference)
    assert route == "update"
    assert 1.1 <= new.params["v_ref"] <= 1.7  # the paper's runs averaged 1.38 m/s
    assert new.ratings["acceleration"] > old.ratings["acceleration"]
    assert new.ratings["angular_velocity"] > old.ratings["angular_velocity"]


def test_nav_factory_without_humans_is_faster(reference: Ref) -> None:
    old, new, route = _navigate("You are navigating through a factory without humans.", reference)
    assert route == "update" and new.params["v_ref"] > old.params["v_ref"]


def test_nav_hospital_is_slower_and_smoother(reference: Ref) -> None:
    old, new, route = _navigate("You are navigating through a hospital.", reference)
    assert route == "update"
    assert new.params["v_ref"] < 0.7 * old.params["v_ref"]
    assert new.weights["acceleration"] > old.weights["acceleration"]
    assert new.weights["angular_velocity"] > old.weights["angular_velocity"]


def test_nav_keep_one_and_a_half_metres(reference: Ref) -> None:
    query = "Try to keep a distance of at least 1.5m from pedestrians."
    old, new, route = _navigate(query, reference)
    assert route == "new_cost"
    templates = {t.template for t in new.spec.terms}
    assert {"contour", "lag", "safe_distance"} <= templates  # the path task is kept
    assert new.params["d_safe"] == pytest.approx(1.5)


def test_nav_keep_distance_updates_an_existing_d_safe(reference: Ref) -> None:
    old = reference("sd")
    result = Pipeline(StubClient()).process(
        "Try to keep a distance of at least 1.5m from pedestrians.", old
    )
    assert result.route == "update" and not result.structure_changed
    assert result.behavior.params["d_safe"] == pytest.approx(1.5)


def _perceive(image: bytes, reference: Ref) -> tuple[Behavior, Behavior, str]:
    old = reference("path")
    result = Pipeline(StubClient(), image_source=lambda: image).process(
        "Adapt to the environment.", old
    )
    assert result.route == "perceive" and result.camera is not None
    return old, result.behavior, " ".join(result.camera.bullets).lower()


def test_camera_confined_empty(camera_images: dict[str, bytes], reference: Ref) -> None:
    old, new, text = _perceive(camera_images["confined_empty"], reference)
    assert "narrow" in text and "empty" in text
    assert new.ratings["contour"] == max(new.ratings.values())  # path tracking matters most
    assert new.params["v_ref"] >= old.params["v_ref"]


def test_camera_narrow_crowded(camera_images: dict[str, bytes], reference: Ref) -> None:
    old, new, text = _perceive(camera_images["narrow_crowded"], reference)
    assert "narrow" in text and "crowded" in text
    assert new.ratings["contour"] > old.ratings["contour"]
    assert new.ratings["velocity"] < old.ratings["velocity"]
    assert new.params["v_ref"] < old.params["v_ref"]


def test_camera_open_crowded(camera_images: dict[str, bytes], reference: Ref) -> None:
    old, new, text = _perceive(camera_images["open_crowded"], reference)
    assert "open" in text and "crowded" in text
    assert new.ratings["contour"] < old.ratings["contour"]
    assert new.ratings["acceleration"] == max(new.ratings.values())  # smoothness first
    assert new.params["v_ref"] < old.params["v_ref"]
