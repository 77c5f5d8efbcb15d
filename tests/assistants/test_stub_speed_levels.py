"""Speed words set a speed level, not only a nudge: "drive quickly" after "drive carefully"
is fast again, and "drive slowly" after "drive quickly" is slow."""

from __future__ import annotations

from heyrobot.assistants import Pipeline, StubClient
from heyrobot.costs import Behavior


def _v(behavior: Behavior) -> float:
    return float(behavior.params["v_ref"])


def test_quickly_after_carefully_is_fast_again() -> None:
    pipeline = Pipeline(StubClient())
    careful = pipeline.process("Drive carefully.", Behavior.default()).behavior
    assert _v(careful) < 1.6
    quick = pipeline.process("Now drive quickly.", careful).behavior
    assert _v(quick) >= 2.0


def test_slowly_after_quickly_is_slow_again() -> None:
    pipeline = Pipeline(StubClient())
    quick = pipeline.process("Drive quickly.", Behavior.default()).behavior
    assert _v(quick) > 2.5
    slow = pipeline.process("Drive slowly.", quick).behavior
    assert _v(slow) <= 1.8


def test_a_bit_faster_stays_a_nudge() -> None:
    pipeline = Pipeline(StubClient())
    careful = pipeline.process("Drive carefully.", Behavior.default()).behavior
    nudged = pipeline.process("A bit faster.", careful).behavior
    assert _v(careful) < _v(nudged) < _v(careful) + 0.6


def test_following_a_person_caps_the_speed_at_walking_pace() -> None:
    followed = Pipeline(StubClient()).process("Follow the closest human.", Behavior.default())
    assert followed.route == "new_cost"
    assert _v(followed.behavior) <= 1.3
    fast = Pipeline(StubClient()).process("Follow the closest human quickly.", Behavior.default())
    assert _v(fast.behavior) > 1.3


def test_centimetres_per_second_is_a_speed_not_a_distance() -> None:
    result = Pipeline(StubClient()).process("Go at 50 cm per second.", Behavior.default())
    assert result.route == "update"
    assert _v(result.behavior) == 0.5


def test_accelerate_harder_lowers_the_acceleration_weight() -> None:
    before = Behavior.default()
    after = Pipeline(StubClient()).process("Accelerate harder.", before).behavior
    assert after.weights["acceleration"] < before.weights["acceleration"]
