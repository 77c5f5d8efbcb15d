"""Speed words set a speed level, not only a nudge: "drive quickly" after "drive carefully"
is fast again, and "drive slowly" after "drive quickly" is slow."""

from __future__ import annotations

import pytest

from heyrobot.assistants import Pipeline, StubClient
from heyrobot.costs import Behavior, CostLimits
from heyrobot.dynamics import UnicycleLimits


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


@pytest.mark.parametrize("v_max", [0.7, 1.0, 3.0, 4.0])
def test_speed_words_are_fractions_of_the_speed_limit(v_max: float) -> None:
    # The offline speeds come from a rule on the robot's limits, not from the paper's
    # measured speeds: "slowly" is half the limit, "carefully" the limit / 2.5, "quickly"
    # at least 70 % of it; the same words on another robot scale with its limit.
    limits = CostLimits.from_unicycle(UnicycleLimits(v_max=v_max))
    start = Behavior.default(limits=limits)
    assert _v(start) == min(v_max, limits.v_ref_default)

    def asked(query: str) -> float:
        with Pipeline(StubClient(), limits=limits) as pipeline:
            return _v(pipeline.process(query, start).behavior)

    assert asked("Drive slowly.") == pytest.approx(min(_v(start), v_max / 2))
    assert asked("Drive carefully.") == pytest.approx(min(_v(start), v_max / 2.5))
    assert asked("You are navigating through a hospital.") == pytest.approx(v_max / 2.5)
    assert 0.7 * v_max <= asked("Drive quickly.") <= v_max
    assert asked("Drive quickly.") >= _v(start)
