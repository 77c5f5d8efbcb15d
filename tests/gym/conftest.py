"""Fixtures of the Gymnasium environment tests."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from heyrobot import scenarios
from heyrobot.robots.sim import Scene, box
from heyrobot.task import Task

try:  # the "human" render mode must never open a window during the tests
    import matplotlib

    matplotlib.use("Agg")
except ImportError:  # pragma: no cover - matplotlib is part of the test extra
    pass

HALL = "gym_test_hall"


def _build_hall(_options: object) -> Scene:
    """An empty 12 m x 6 m hall: no people, a goal 8 m ahead of the robot."""
    return Scene(
        name=HALL,
        walls=box((4.0, 0.0), (12.0, 6.0)),
        start=(0.0, 0.0, 0.0),
        task=Task(goal=(8.0, 0.0)),
        success="goal",
    )


@pytest.fixture
def hall_scenario() -> Iterator[str]:
    """A scenario registered after ``import heyrobot.gym``; removed again afterwards."""
    gymnasium = pytest.importorskip("gymnasium", reason="the gym tests need heyrobot[gym]")
    from heyrobot.gym import env_id

    scenarios.register(HALL, _build_hall, description="an empty hall (gym tests)")
    try:
        yield HALL
    finally:
        scenarios._registry._REGISTRY.pop(HALL, None)
        gymnasium.registry.pop(env_id(HALL), None)
