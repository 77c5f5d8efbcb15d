"""The contact classification of heyrobot.metrics: robot at fault or passive."""

from __future__ import annotations

import math

import numpy as np
import pytest

from heyrobot.errors import ConfigError
from heyrobot.metrics import (
    CONTACT_CLOSING_THRESHOLD,
    CONTACT_SPEED_THRESHOLD,
    FAULT_CLOSING_THRESHOLD,
    classify_contact,
    closing_speed,
    contacts_at_fault,
)


@pytest.mark.parametrize(
    ("speed", "closing", "kind"),
    [
        (0.8, 0.8, "at_fault"),  # driving into the person
        (0.8, -0.8, "at_fault"),  # moving fast, even away from them
        (-0.3, 0.0, "at_fault"),  # reversing counts as moving
        (0.05, 0.08, "at_fault"),  # slow, but closing on the person
        (0.05, 0.05, "passive"),  # closing no faster than a robot at rest measures
        (0.05, -0.05, "passive"),  # slow and moving away
        (0.1, 0.0, "passive"),  # exactly at the threshold is not above it
        (0.0, 0.0, "passive"),  # standing still: the person walked into the robot
    ],
)
def test_classify_contact(speed: float, closing: float, kind: str) -> None:
    assert classify_contact(speed, closing) == kind


def test_thresholds_are_the_documented_ones() -> None:
    assert (CONTACT_SPEED_THRESHOLD, FAULT_CLOSING_THRESHOLD) == (0.1, 0.05)
    assert CONTACT_CLOSING_THRESHOLD == 0.0  # the strictest, for callers who want it
    assert classify_contact(0.03, 0.03, closing_threshold=CONTACT_CLOSING_THRESHOLD) == "at_fault"
    assert classify_contact(0.3, 0.0, speed_threshold=0.5) == "passive"
    assert classify_contact(0.05, 0.05, closing_threshold=0.1) == "passive"


def test_the_array_form_agrees_with_the_scalar_form() -> None:
    rng = np.random.default_rng(0)
    speed = rng.uniform(-0.5, 0.5, 200)
    closing = rng.uniform(-0.5, 0.5, 200)
    fault = contacts_at_fault(speed, closing)
    assert fault.dtype == bool and fault.shape == (200,)
    expected = [
        classify_contact(float(s), float(c)) == "at_fault"
        for s, c in zip(speed, closing, strict=True)
    ]
    assert fault.tolist() == expected
    assert contacts_at_fault(0.0, [0.2, -0.2]).tolist() == [True, False]  # broadcast


def test_closing_speed_is_the_robots_own_approach() -> None:
    robot = np.array([0.0, 0.0])
    people = np.array([[2.0, 0.0], [0.0, 3.0], [-1.0, 0.0], [1.0, 1.0], [0.0, 0.0]])
    speeds = closing_speed(robot, [1.0, 0.0], people)
    assert speeds.tolist() == pytest.approx([1.0, 0.0, -1.0, math.sqrt(0.5), 0.0])
    assert closing_speed(robot, [0.0, 0.0], people).tolist() == [0.0] * 5


@pytest.mark.parametrize(
    "call",
    [
        lambda: classify_contact(math.nan, 0.0),
        lambda: classify_contact(0.0, math.inf),
        lambda: classify_contact("fast", 0.0),  # type: ignore[arg-type]
        lambda: classify_contact(True, 0.0),
        lambda: classify_contact(0.5, 0.0, speed_threshold=-0.1),
        lambda: classify_contact(0.5, 0.0, closing_threshold=math.nan),
        lambda: contacts_at_fault([0.1, 0.2], [0.1, 0.2, 0.3]),
        lambda: closing_speed([0.0, 0.0], [1.0, 0.0], [[1.0, math.nan]]),
        lambda: closing_speed([0.0, 0.0, 0.0], [1.0, 0.0], [1.0, 0.0]),
        lambda: closing_speed([[0.0, 0.0]] * 2, [1.0, 0.0], [[1.0, 0.0]] * 3),
    ],
)
def test_bad_inputs_are_one_clear_error(call: object) -> None:
    with pytest.raises(ConfigError):
        call()  # type: ignore[operator]
