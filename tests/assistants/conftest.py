"""Fixtures for the assistant tests: reference behaviours and simulated camera images."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from heyrobot.costs import Behavior, reference_spec
from heyrobot.robots.sim import CameraConfig, encode_png, render_view


def _behavior_for(name: str) -> Behavior:
    """The paper's reference cost ``name`` (path, goal, hf, hmax, sd), every rating 5."""
    if name in ("path", "goal"):
        return Behavior.default(name)  # type: ignore[arg-type]
    return Behavior.from_spec(reference_spec(name))


def _camera_png(kind: str, humans: list[tuple[float, float]]) -> bytes:
    """A simulated forward camera image in a 3 m corridor or a 60 m hall."""
    if kind == "narrow":
        walls = [[[-5.0, -1.5], [40.0, -1.5]], [[-5.0, 1.5], [40.0, 1.5]]]
    else:
        walls = [
            [[-30.0, -30.0], [30.0, -30.0]],
            [[30.0, -30.0], [30.0, 30.0]],
            [[30.0, 30.0], [-30.0, 30.0]],
            [[-30.0, 30.0], [-30.0, -30.0]],
        ]
    segments = np.array(walls, dtype=float)
    heights = np.full(len(segments), 2.5)
    colours = np.tile([205.0, 195.0, 175.0], (len(segments), 1))
    people = np.array(humans, dtype=float).reshape(-1, 2)
    image = render_view(
        CameraConfig(),
        (0.0, 0.0, 0.0),
        segments,
        heights,
        colours,
        people,
        np.full(len(people), 0.3),
        np.arange(len(people), dtype=np.int64),
    )
    return encode_png(image)


def _crowd(n: int, spread: float, seed: int) -> list[tuple[float, float]]:
    rng = np.random.default_rng(seed)
    return [(float(rng.uniform(2, 12)), float(rng.uniform(-spread, spread))) for _ in range(n)]


@pytest.fixture(scope="session")
def camera_images() -> dict[str, bytes]:
    """The paper's three camera situations plus an empty hall."""
    return {
        "confined_empty": _camera_png("narrow", []),
        "narrow_crowded": _camera_png("narrow", _crowd(7, 1.1, 7)),
        "open_crowded": _camera_png("open", _crowd(8, 5.0, 8)),
        "open_empty": _camera_png("open", []),
    }


@pytest.fixture(scope="session")
def reference() -> Callable[[str], Behavior]:
    """Build the paper's reference behaviour by name (path, goal, hf, hmax, sd)."""
    return _behavior_for
