"""The smoothness metrics: distance from the reference path and reversals of the turn."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from heyrobot.metrics import (
    SMOOTHNESS_COLUMNS,
    EpisodeMetrics,
    aggregate,
    episode_metrics,
    format_table,
    heading_reversals,
)


def _episode(y: list[float], omega: list[float], path: ArrayLike | None) -> EpisodeMetrics:
    count = len(y)
    times = 0.1 * np.arange(count)
    states = np.zeros((count, 4))
    states[:, 0] = np.arange(count, dtype=float)  # 1 m per sample
    states[:, 1] = y
    commands = np.zeros((count - 1, 2))
    commands[:, 1] = omega
    return episode_metrics(times, states, commands, path=path)


def test_offsets_are_distances_from_the_polyline() -> None:
    straight = _episode([0.0, 0.5, 1.0, -0.5, 0.0], [0.0] * 4, [[0.0, 0.0], [10.0, 0.0]])
    assert math.isclose(straight.max_lateral_offset, 1.0)
    assert math.isclose(straight.rms_lateral_offset, math.sqrt(1.5 / 5))
    # A path bending up at x = 2: the samples at x = 3, 4 lie on its second leg.
    bent = _episode([0.0, 0.5, 0.0, 1.0, 2.0], [0.0] * 4, [[0.0, 0.0], [2.0, 0.0], [4.0, 2.0]])
    assert math.isclose(bent.max_lateral_offset, 0.5)
    assert math.isclose(bent.rms_lateral_offset, math.sqrt(0.25 / 5))


def test_without_a_path_the_offsets_are_undefined() -> None:
    for path in (None, [], [[1.0, 2.0]]):
        m = _episode([0.0, 1.0], [0.0], path)
        assert math.isnan(m.rms_lateral_offset) and math.isnan(m.max_lateral_offset)


def test_reversals_count_sign_changes_of_real_turns_only() -> None:
    # Small corrections (|omega| <= 0.3 rad/s) are not weaving and do not split a turn.
    assert heading_reversals([0.5, 0.1, -0.2, 0.6, 0.0, -0.4, -0.9, 0.31]) == 2
    assert heading_reversals([0.2, -0.2, 0.25, -0.29]) == 0
    assert heading_reversals([]) == 0
    m = _episode([0.0] * 11, [0.5, -0.5] * 5, [[0.0, 0.0], [20.0, 0.0]])
    assert m.heading_reversals == 9
    assert math.isclose(m.reversals_per_10m, 9.0)  # 10 m driven


def test_the_table_shows_the_smoothness_columns() -> None:
    path = [[0.0, 0.0], [20.0, 0.0]]
    episodes = [_episode([0.0, 0.3, 0.0], [0.4, -0.4], path) for _ in range(2)]
    table = format_table({"a": aggregate(episodes)}, SMOOTHNESS_COLUMNS)
    assert "RMS offset [m]" in table and "Reversals /10 m" in table
    # One reversal in 2.09 m driven: 4.8 per 10 m.
    assert "| a | 0.17 (0.00) | 4.8 (0.0) |" in table
