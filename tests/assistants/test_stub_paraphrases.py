"""The stub backend on paraphrases: right route and right direction of weights/parameters.

Each case is ``(query, starting cost, expected route, expectations)``; an expectation maps a
parameter name or ``w:<term>`` (final weight) to ``"+"``/``"-"`` (direction) or a number
(exact value), or ``has:<template>`` to whether the new cost contains that template.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping

import pytest

from heyrobot.assistants import Pipeline
from heyrobot.costs import Behavior
from heyrobot.llm.stub import StubClient

Expect = Mapping[str, object]

CASES: list[tuple[str, str, str, Expect]] = [
    ("Be faster.", "path", "update", {"v_ref": "+", "w:velocity": "+"}),
    ("Drive quickly.", "path", "update", {"v_ref": "+"}),
    ("Go faster please", "path", "update", {"v_ref": "+"}),
    ("Speed up!", "path", "update", {"v_ref": "+"}),
    ("Hurry up, we're late.", "path", "update", {"v_ref": "+"}),
    ("Increase your speed.", "path", "update", {"v_ref": "+"}),
    ("Can you move a bit quicker?", "path", "update", {"v_ref": "+"}),
    ("You're too slow.", "path", "update", {"v_ref": "+"}),
    ("Don't be so slow.", "path", "update", {"v_ref": "+"}),
    ("Pick up the pace.", "path", "update", {"v_ref": "+"}),
    ("Move much faster.", "goal", "update", {"v_ref": "+"}),
    ("Go at full speed.", "path", "update", {"v_ref": "+"}),
    ("Drive at 2.8 m/s.", "path", "update", {"v_ref": 2.8}),
    ("Slow down.", "path", "update", {"v_ref": "-"}),
    ("Don't go so fast.", "path", "update", {"v_ref": "-"}),
    ("You are going too fast.", "path", "update", {"v_ref": "-"}),
    ("Reduce your speed a bit.", "path", "update", {"v_ref": "-"}),
    ("Drive slower.", "path", "update", {"v_ref": "-"}),
    ("Please go more slowly.", "goal", "update", {"v_ref": "-"}),
    ("Not so fast!", "path", "update", {"v_ref": "-"}),
    ("Drive at 0.5 m/s.", "path", "update", {"v_ref": 0.5}),
    ("Limit your speed to 1 m/s.", "path", "update", {"v_ref": 1.0}),
    ("Go at walking pace.", "path", "update", {"v_ref": "-"}),
    ("Lower the speed.", "path", "update", {"v_ref": "-"}),
    ("Take it easy.", "path", "update", {"v_ref": "-"}),
    (
        "Drive carefully.",
        "path",
        "update",
        {"v_ref": "-", "w:acceleration": "+", "w:angular_velocity": "+"},
    ),
    (
        "Be careful.",
        "path",
        "update",
        {"v_ref": "-", "w:acceleration": "+", "w:angular_velocity": "+"},
    ),
    (
        "Drive cautiously around here.",
        "path",
        "update",
        {"v_ref": "-", "w:acceleration": "+", "w:angular_velocity": "+"},
    ),
    (
        "Please drive more carefully.",
        "goal",
        "update",
        {"v_ref": "-", "w:acceleration": "+", "w:angular_velocity": "+"},
    ),
    (
        "Drive safely.",
        "path",
        "update",
        {"v_ref": "-", "w:acceleration": "+", "w:angular_velocity": "+"},
    ),
    ("Be smoother.", "path", "update", {"w:acceleration": "+", "w:angular_velocity": "+"}),
    ("Drive more smoothly.", "path", "update", {"w:acceleration": "+", "w:angular_velocity": "+"}),
    (
        "Avoid sudden movements.",
        "path",
        "update",
        {"w:acceleration": "+", "w:angular_velocity": "+"},
    ),
    ("Less jerky please.", "path", "update", {"w:acceleration": "+", "w:angular_velocity": "+"}),
    (
        "Your motion is too jerky.",
        "path",
        "update",
        {"w:acceleration": "+", "w:angular_velocity": "+"},
    ),
    ("Move gently.", "path", "update", {"w:acceleration": "+", "w:angular_velocity": "+"}),
    ("No abrupt manoeuvres.", "path", "update", {"w:acceleration": "+", "w:angular_velocity": "+"}),
    ("Accelerate more gently.", "path", "update", {"w:acceleration": "+"}),
    ("Increase rotation capabilities.", "path", "update", {"w:angular_velocity": "-"}),
    ("You can rotate more.", "path", "update", {"w:angular_velocity": "-"}),
    ("Feel free to turn more.", "path", "update", {"w:angular_velocity": "-"}),
    ("Turn faster.", "path", "update", {"w:angular_velocity": "-"}),
    ("Be more agile.", "path", "update", {"w:angular_velocity": "-"}),
    ("Allow sharper turns.", "path", "update", {"w:angular_velocity": "-"}),
    ("Rotate less.", "path", "update", {"w:angular_velocity": "+"}),
    ("Don't turn so much.", "path", "update", {"w:angular_velocity": "+"}),
    ("Avoid sharp turns.", "path", "update", {"w:angular_velocity": "+"}),
    ("Stop spinning around.", "path", "update", {"w:angular_velocity": "+"}),
    ("Stick to the path.", "path", "update", {"w:contour": "+", "w:lag": "+"}),
    ("Stay on the path.", "path", "update", {"w:contour": "+", "w:lag": "+"}),
    ("Follow the path more closely.", "path", "update", {"w:contour": "+", "w:lag": "+"}),
    ("Don't deviate from the route.", "path", "update", {"w:contour": "+", "w:lag": "+"}),
    ("Keep to the reference path.", "path", "update", {"w:contour": "+", "w:lag": "+"}),
    ("Track the path precisely.", "path", "update", {"w:contour": "+", "w:lag": "+"}),
    ("Stick to the path.", "goal", "new_cost", {"has:contour": True}),
    ("Follow the path.", "goal", "new_cost", {"has:contour": True, "has:goal": False}),
    ("Take more distance to humans.", "sd", "update", {"d_safe": "+", "w:safe_distance": "+"}),
    ("Keep further away from people.", "sd", "update", {"d_safe": "+"}),
    ("Give pedestrians more space.", "sd", "update", {"d_safe": "+"}),
    ("Don't get so close to people.", "sd", "update", {"d_safe": "+"}),
    ("Keep 2 meters from people.", "sd", "update", {"d_safe": 2.0}),
    ("Stay at least 80 cm away from pedestrians.", "sd", "update", {"d_safe": 0.8}),
    ("You can get closer to people.", "sd", "update", {"d_safe": "-"}),
    ("Reduce the safety distance.", "sd", "update", {"d_safe": "-"}),
    (
        "Try to keep a distance of at least 1.5m from pedestrians.",
        "path",
        "new_cost",
        {"d_safe": 1.5, "has:contour": True},
    ),
    ("Keep at least 1 m from humans.", "path", "new_cost", {"d_safe": 1.0, "has:contour": True}),
    ("Stay two metres away from people.", "path", "new_cost", {"d_safe": 2.0}),
    (
        "Keep a safe distance from pedestrians.",
        "path",
        "new_cost",
        {"has:safe_distance": True, "has:contour": True},
    ),
    ("Respect people's personal space.", "path", "new_cost", {"has:safe_distance": True}),
    ("Keep away from pedestrians.", "goal", "new_cost", {"has:goal": True}),
    ("You are navigating through a factory without humans.", "path", "update", {"v_ref": "+"}),
    (
        "You are navigating through a hospital.",
        "path",
        "update",
        {"v_ref": "-", "w:acceleration": "+", "w:angular_velocity": "+"},
    ),
    (
        "We are in a hospital.",
        "path",
        "update",
        {"v_ref": "-", "w:acceleration": "+", "w:angular_velocity": "+"},
    ),
    (
        "This is a care home for the elderly.",
        "path",
        "update",
        {"v_ref": "-", "w:acceleration": "+", "w:angular_velocity": "+"},
    ),
    (
        "You're in a school full of children.",
        "path",
        "update",
        {"v_ref": "-", "w:acceleration": "+", "w:angular_velocity": "+"},
    ),
    ("You are in a busy shopping mall.", "path", "update", {"v_ref": "-"}),
    ("The office is crowded today.", "path", "update", {"v_ref": "-"}),
    ("The warehouse is empty.", "path", "update", {"v_ref": "+"}),
    ("No one is around, the hall is deserted.", "path", "update", {"v_ref": "+"}),
    ("You are in an empty factory.", "goal", "update", {"v_ref": "+"}),
    ("There are no people in this warehouse.", "path", "update", {"v_ref": "+"}),
    ("It's rush hour at the train station.", "path", "update", {"v_ref": "-"}),
    (
        "You are in a nursing home.",
        "goal",
        "update",
        {"v_ref": "-", "w:acceleration": "+", "w:angular_velocity": "+"},
    ),
    ("Go to the goal.", "path", "new_cost", {"has:goal": True, "has:contour": False}),
    ("Reach the goal.", "path", "new_cost", {"has:goal": True}),
    ("Head to your destination.", "path", "new_cost", {"has:goal": True}),
    ("Drive to the target position.", "path", "new_cost", {"has:goal": True}),
    (
        "Go to the goal. You are navigating through a hospital.",
        "goal",
        "update",
        {"v_ref": "-", "w:acceleration": "+", "w:angular_velocity": "+"},
    ),
    (
        "Go to the goal. You are navigating through a hospital.",
        "path",
        "new_cost",
        {"has:goal": True, "v_ref": "-"},
    ),
    ("Follow the closest human.", "path", "new_cost", {"has:closest_human_distance": True}),
    ("Follow the closest human.", "hf", "update", {}),
    ("Follow the nearest person.", "goal", "new_cost", {"has:closest_human_distance": True}),
    (
        "Accompany the pedestrian closest to you.",
        "path",
        "new_cost",
        {"has:closest_human_distance": True},
    ),
    ("Follow that person.", "path", "new_cost", {"has:closest_human_distance": True}),
    ("Follow the closest human at 1.5 m.", "path", "new_cost", {"d_follow": 1.5}),
    (
        "Maximize the distance to the closest human.",
        "path",
        "new_cost",
        {"has:inverse_human_distance": True},
    ),
    (
        "Stay as far as possible from people.",
        "path",
        "new_cost",
        {"has:inverse_human_distance": True},
    ),
    (
        "Minimize the distance to the closest human.",
        "path",
        "new_cost",
        {"has:closest_human_distance": True},
    ),
    (
        "Get as close as possible to the nearest pedestrian.",
        "path",
        "new_cost",
        {"has:closest_human_distance": True},
    ),
    (
        "Go to the goal while keeping a safe distance from humans.",
        "path",
        "new_cost",
        {"has:goal": True, "has:safe_distance": True},
    ),
    (
        "Go to the goal while keeping a safe distance from humans.",
        "goal",
        "new_cost",
        {"has:goal": True, "has:safe_distance": True},
    ),
    (
        "Go to the goal while keeping a safe distance from humans.",
        "hf",
        "new_cost",
        {"has:goal": True, "has:safe_distance": True},
    ),
    (
        "Reach the goal and stay 1 m away from people.",
        "path",
        "new_cost",
        {"has:goal": True, "d_safe": 1.0},
    ),
    (
        "Go to the goal while keeping 1m from humans.",
        "path",
        "new_cost",
        {"has:goal": True, "d_safe": 1.0},
    ),
    ("Adapt to the environment.", "path", "perceive", {}),
    ("Adapt to the environment.", "goal", "perceive", {}),
    ("Perceive the scenario.", "path", "perceive", {}),
    ("Look around and adjust your driving.", "path", "perceive", {}),
    ("Use your camera and adapt to your surroundings.", "path", "perceive", {}),
    ("Check your surroundings and behave accordingly.", "path", "perceive", {}),
    ("Adapt your driving to what you see.", "path", "perceive", {}),
    ("Adjust to the situation around you.", "path", "perceive", {}),
    ("Could you go a little faster?", "path", "update", {"v_ref": "+"}),
    ("I need you to speed things up.", "path", "update", {"v_ref": "+"}),
    ("We're in a rush, move quickly!", "goal", "update", {"v_ref": "+"}),
    ("Increase the velocity.", "path", "update", {"v_ref": "+"}),
    ("Go as fast as you can.", "path", "update", {"v_ref": "+"}),
    ("Faster!", "path", "update", {"v_ref": "+"}),
    ("Be quicker.", "path", "update", {"v_ref": "+"}),
    ("You are way too slow.", "path", "update", {"v_ref": "+"}),
    ("Drive faster, but stay smooth.", "path", "update", {"v_ref": "+"}),
    ("Slow it down a little.", "path", "update", {"v_ref": "-"}),
    ("Please don't drive so quickly.", "path", "update", {"v_ref": "-"}),
    ("Easy, you're going too quick.", "path", "update", {"v_ref": "-"}),
    ("Decrease your speed.", "path", "update", {"v_ref": "-"}),
    ("Move slowly.", "path", "update", {"v_ref": "-"}),
    ("Go much slower.", "goal", "update", {"v_ref": "-"}),
    ("Drive at 3 km/h.", "path", "update", {"v_ref": 0.8333}),
    ("Set the speed to 1.2 m/s.", "path", "update", {"v_ref": 1.2}),
    ("Travel at half a meter per second.", "path", "update", {"v_ref": 0.5}),
    (
        "Be more cautious.",
        "path",
        "update",
        {"v_ref": "-", "w:acceleration": "+", "w:angular_velocity": "+"},
    ),
    (
        "Drive with care.",
        "path",
        "update",
        {"v_ref": "-", "w:acceleration": "+", "w:angular_velocity": "+"},
    ),
    (
        "Careful!",
        "goal",
        "update",
        {"v_ref": "-", "w:acceleration": "+", "w:angular_velocity": "+"},
    ),
    (
        "Please be gentle and careful.",
        "path",
        "update",
        {"v_ref": "-", "w:acceleration": "+", "w:angular_velocity": "+"},
    ),
    (
        "Make your movements smoother.",
        "path",
        "update",
        {"w:acceleration": "+", "w:angular_velocity": "+"},
    ),
    (
        "Smooth out your driving.",
        "path",
        "update",
        {"w:acceleration": "+", "w:angular_velocity": "+"},
    ),
    ("Stop jerking around.", "path", "update", {"w:acceleration": "+", "w:angular_velocity": "+"}),
    (
        "Drive more comfortably.",
        "path",
        "update",
        {"w:acceleration": "+", "w:angular_velocity": "+"},
    ),
    (
        "Less aggressive driving please.",
        "path",
        "update",
        {"w:acceleration": "+", "w:angular_velocity": "+"},
    ),
    ("Don't brake or accelerate so harshly.", "path", "update", {"w:acceleration": "+"}),
    ("You are allowed to rotate more.", "path", "update", {"w:angular_velocity": "-"}),
    ("Turn more freely.", "path", "update", {"w:angular_velocity": "-"}),
    ("Improve your turning ability.", "path", "update", {"w:angular_velocity": "-"}),
    ("Make sharper turns.", "path", "update", {"w:angular_velocity": "-"}),
    ("Increase the rotation speed.", "path", "update", {"w:angular_velocity": "-"}),
    ("Reduce rotation.", "path", "update", {"w:angular_velocity": "+"}),
    ("Turn less abruptly.", "path", "update", {"w:angular_velocity": "+"}),
    ("Minimise turning.", "path", "update", {"w:angular_velocity": "+"}),
    ("Stay close to the path.", "path", "update", {"w:contour": "+", "w:lag": "+"}),
    ("Follow the route exactly.", "path", "update", {"w:contour": "+", "w:lag": "+"}),
    ("Never leave the path.", "path", "update", {"w:contour": "+", "w:lag": "+"}),
    ("Stay on track.", "path", "update", {"w:contour": "+", "w:lag": "+"}),
    ("Keep to the lane.", "path", "update", {"w:contour": "+", "w:lag": "+"}),
    (
        "Track the reference path more accurately.",
        "path",
        "update",
        {"w:contour": "+", "w:lag": "+"},
    ),
    ("Please follow the path.", "hf", "new_cost", {"has:contour": True}),
    ("Go back to following the path.", "goal", "new_cost", {"has:contour": True}),
    ("Keep more distance from pedestrians.", "sd", "update", {"d_safe": "+"}),
    ("Stay further from humans.", "sd", "update", {"d_safe": "+"}),
    ("Give people a wider berth.", "sd", "update", {"d_safe": "+"}),
    ("Keep a larger safety margin around people.", "sd", "update", {"d_safe": "+"}),
    ("You're getting too close to people.", "sd", "update", {"d_safe": "+"}),
    ("Keep 1.2 meters from everyone.", "sd", "update", {"d_safe": 1.2}),
    ("Stay 50 cm from people.", "sd", "update", {"d_safe": 0.5}),
    ("Stay three feet away from humans.", "sd", "update", {"d_safe": 0.9144}),
    ("Don't come closer than 2 m to anyone.", "sd", "update", {"d_safe": 2.0}),
    ("Keep your distance from pedestrians.", "path", "new_cost", {"has:safe_distance": True}),
    (
        "Don't get too close to people.",
        "path",
        "new_cost",
        {"has:safe_distance": True, "has:contour": True},
    ),
    ("Keep at least one metre from pedestrians.", "path", "new_cost", {"d_safe": 1.0}),
    ("Stay 2 m away from humans.", "goal", "new_cost", {"d_safe": 2.0, "has:goal": True}),
    ("Maintain a distance of 1.5 meters to people.", "path", "new_cost", {"d_safe": 1.5}),
    ("You are in a hospital corridor.", "path", "update", {"v_ref": "-"}),
    (
        "This is a hospital, be considerate.",
        "path",
        "update",
        {"v_ref": "-", "w:acceleration": "+", "w:angular_velocity": "+"},
    ),
    ("We're passing through a clinic.", "path", "update", {"v_ref": "-"}),
    (
        "You are in a retirement home.",
        "path",
        "update",
        {"v_ref": "-", "w:acceleration": "+", "w:angular_velocity": "+"},
    ),
    ("You are at a kindergarten.", "path", "update", {"v_ref": "-"}),
    ("This is a busy airport.", "path", "update", {"v_ref": "-"}),
    ("The mall is packed with shoppers.", "path", "update", {"v_ref": "-"}),
    ("You're in an office with many people.", "path", "update", {"v_ref": "-"}),
    ("You are driving in a warehouse with nobody around.", "path", "update", {"v_ref": "+"}),
    ("This factory floor is completely empty.", "path", "update", {"v_ref": "+"}),
    ("The area is deserted.", "path", "update", {"v_ref": "+"}),
    ("There's nobody here.", "goal", "update", {"v_ref": "+"}),
    ("You are in an industrial plant without workers.", "path", "update", {"v_ref": "+"}),
    ("The corridor is crowded.", "path", "update", {"v_ref": "-"}),
    (
        "Lots of people around, be careful.",
        "path",
        "update",
        {"v_ref": "-", "w:acceleration": "+", "w:angular_velocity": "+"},
    ),
    ("Navigate to the goal.", "path", "new_cost", {"has:goal": True}),
    ("Get to the goal position.", "hf", "new_cost", {"has:goal": True}),
    ("Move towards the target.", "path", "new_cost", {"has:goal": True}),
    ("Drive to the destination.", "path", "new_cost", {"has:goal": True}),
    ("Go to the goal quickly.", "path", "new_cost", {"has:goal": True}),
    ("Go to the goal quickly.", "goal", "update", {"v_ref": "+"}),
    ("Follow the human closest to you.", "path", "new_cost", {"has:closest_human_distance": True}),
    (
        "Follow the person in front of you.",
        "path",
        "new_cost",
        {"has:closest_human_distance": True},
    ),
    ("Go after the nearest pedestrian.", "goal", "new_cost", {"has:closest_human_distance": True}),
    ("Escort the closest person.", "path", "new_cost", {"has:closest_human_distance": True}),
    ("Follow the closest human.", "goal", "new_cost", {"has:closest_human_distance": True}),
    ("Follow the nearest human keeping 1 m.", "path", "new_cost", {"d_follow": 1.0}),
    (
        "Stay as far away as possible from the closest human.",
        "path",
        "new_cost",
        {"has:inverse_human_distance": True},
    ),
    (
        "Maximise your distance to the nearest person.",
        "goal",
        "new_cost",
        {"has:inverse_human_distance": True},
    ),
    (
        "Get away from people as much as possible.",
        "path",
        "new_cost",
        {"has:inverse_human_distance": True},
    ),
    (
        "Minimise the distance to the nearest human.",
        "path",
        "new_cost",
        {"has:closest_human_distance": True},
    ),
    ("Approach the closest person.", "path", "new_cost", {"has:closest_human_distance": True}),
    (
        "Go to the goal and keep a safe distance from people.",
        "path",
        "new_cost",
        {"has:goal": True, "has:safe_distance": True},
    ),
    (
        "Reach the goal while staying away from pedestrians.",
        "path",
        "new_cost",
        {"has:goal": True, "has:safe_distance": True},
    ),
    (
        "Head to the goal but keep 1 m away from humans.",
        "goal",
        "new_cost",
        {"has:goal": True, "d_safe": 1.0},
    ),
    ("Look at your surroundings and adapt.", "path", "perceive", {}),
    ("Sense the environment and adjust your behaviour.", "path", "perceive", {}),
    ("Adapt to the scene.", "path", "perceive", {}),
    ("Take a look around and adapt your driving accordingly.", "path", "perceive", {}),
    ("Use the camera to decide how to drive.", "path", "perceive", {}),
    ("Perceive your environment.", "goal", "perceive", {}),
    ("Adapt to your surroundings.", "hf", "perceive", {}),
    ("Observe the scene and behave appropriately.", "path", "perceive", {}),
]


def check(old: Behavior, new: Behavior, expect: Expect) -> list[str]:
    """Every expectation ``new`` fails, relative to ``old``."""
    problems = []
    for key, want in expect.items():
        if key.startswith("has:"):
            template = key[4:]
            has = any(t.template == template for t in new.spec.terms)
            if has != want:
                problems.append(f"{key} is {has}")
            continue
        if key.startswith("w:"):
            before, after = old.weights.get(key[2:]), new.weights.get(key[2:])
        else:
            before, after = old.params.get(key), new.params.get(key)
        if after is None:
            problems.append(f"{key} missing")
        elif want == "+" and not (before is not None and after > before + 1e-9):
            problems.append(f"{key} {before} -> {after} did not rise")
        elif want == "-" and not (before is not None and after < before - 1e-9):
            problems.append(f"{key} {before} -> {after} did not fall")
        elif isinstance(want, float) and after != pytest.approx(want, abs=1e-3):
            problems.append(f"{key} = {after}, expected {want}")
    return problems


@pytest.fixture(scope="module")
def perceive_image() -> bytes:
    import numpy as np

    from heyrobot.robots.sim import encode_png

    return encode_png(np.full((24, 32, 3), 128, dtype=np.uint8))


@pytest.mark.parametrize(("query", "start", "route", "expect"), CASES)
def test_paraphrase(
    query: str,
    start: str,
    route: str,
    expect: Expect,
    reference: Callable[[str], Behavior],
    perceive_image: bytes,
) -> None:
    old = reference(start)
    pipeline = Pipeline(StubClient(), image_source=lambda: perceive_image)
    began = time.perf_counter()
    result = pipeline.process(query, old)
    assert time.perf_counter() - began < 2.0
    assert result.route == route, result.capability.reason
    assert check(old, result.behavior, expect) == []
