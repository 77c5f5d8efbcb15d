"""Navigation metrics against hand-computed trajectories, and the paper-style table."""

from __future__ import annotations

import math

import numpy as np
import pytest

from heyrobot.errors import ConfigError
from heyrobot.metrics import (
    ALL_COLUMNS,
    EpisodeMetrics,
    aggregate,
    episode_metrics,
    format_table,
    reached_target,
)


def _straight_pass() -> EpisodeMetrics:
    # The robot drives along the x axis at 1 m/s from x = 0 to x = 10 (samples every 1 s)
    # past a person standing at (5, 1).
    t = np.arange(11.0)
    states = np.stack([t, np.zeros(11), np.zeros(11), np.ones(11)], axis=1)
    commands = np.zeros((10, 2))
    humans = np.tile([[[5.0, 1.0]]], (11, 1, 1))
    return episode_metrics(t, states, commands, humans, target=(10.0, 0.0))


def test_straight_pass_known_answers() -> None:
    m = _straight_pass()
    assert m.collisions == 0 and not m.collided
    assert m.success
    assert m.duration == 10.0
    assert m.path_length == pytest.approx(10.0)
    # Closest at x = 5: centre distance 1.0 minus two radii of 0.3.
    assert m.min_distance == pytest.approx(0.4)
    assert m.mean_speed == 1.0
    assert m.mean_abs_acceleration == 0.0 and m.mean_abs_angular_velocity == 0.0
    assert m.mean_abs_jerk == 0.0
    # Intimate (< 0.45 m): only the sample at x = 5. Personal (< 1.2 m, i.e. centre < 1.8 m):
    # x = 4, 5, 6 (at x = 4: sqrt(2) - 0.6 = 0.81 m; at x = 3: sqrt(5) - 0.6 = 1.64 m).
    assert m.time_intimate == pytest.approx(1.0)
    assert m.time_personal == pytest.approx(3.0)


def test_commands_speed_and_jerk_known_answers() -> None:
    t = np.arange(0.0, 2.5, 0.5)  # 5 samples, dt = 0.5 s
    v = np.array([0.0, 1.0, 2.0, 1.0, 0.0])
    states = np.stack([np.zeros(5), np.zeros(5), np.zeros(5), v], axis=1)
    commands = np.array([[1.0, 0.5], [-1.0, -0.5], [1.0, 0.5], [-1.0, 0.0]])
    m = episode_metrics(t, states, commands)
    assert m.mean_speed == pytest.approx(0.8)
    assert m.mean_abs_acceleration == pytest.approx(1.0)
    assert m.mean_abs_angular_velocity == pytest.approx(0.375)
    assert m.mean_abs_jerk == pytest.approx(2.0 / 0.5)
    assert math.isinf(m.min_distance) and m.time_personal == 0.0
    assert not m.success  # no target and no success given


def test_collisions_count_contact_events() -> None:
    t = np.arange(6.0)
    states = np.zeros((6, 4))
    commands = np.zeros((5, 2))
    # The person touches the robot (surface < 0) at samples 1-2 and again at 4.
    xs = np.array([2.0, 0.5, 0.4, 2.0, 0.55, 3.0])
    humans = np.stack([xs, np.zeros(6)], axis=1)[:, None, :]
    m = episode_metrics(t, states, commands, humans)
    assert m.collisions == 2
    assert m.min_distance == pytest.approx(-0.2)
    # Flags of the same contacts add nothing: they never hide one, nor count it twice.
    flags = [False, True, True, True, True, False]
    assert episode_metrics(t, states, commands, humans, collisions=flags).collisions == 2


def test_absent_humans_and_per_human_radii() -> None:
    t = np.arange(3.0)
    states = np.zeros((3, 4))
    humans = np.array(
        [[[1.0, 0.0], [np.nan, np.nan]], [[2.0, 0.0], [0.0, 3.0]], [[3.0, 0.0], [np.nan, 0.0]]]
    )
    m = episode_metrics(t, states, np.zeros((2, 2)), humans, human_radii=[0.2, 0.5])
    assert m.min_distance == pytest.approx(1.0 - 0.3 - 0.2)


def test_reached_target_and_success_override() -> None:
    states = np.array([[0.0, 0.0, 0.0, 0.0], [4.5, 0.0, 0.0, 1.0]])
    assert reached_target(states, (5.0, 0.0), tolerance=1.0)
    assert not reached_target(states, (5.0, 0.0), tolerance=0.4)
    m = episode_metrics([0.0, 1.0], states, [[0.0, 0.0]], target=(5.0, 0.0), success=False)
    assert not m.success


def test_aggregate_and_table_match_the_paper_format() -> None:
    a = _straight_pass()
    slower = EpisodeMetrics(
        collisions=1,
        success=False,
        duration=12.0,
        path_length=9.0,
        min_distance=0.2,
        mean_speed=0.8,
        mean_abs_acceleration=0.2,
        mean_abs_angular_velocity=0.1,
        mean_abs_jerk=1.0,
        time_intimate=2.0,
        time_personal=4.0,
    )
    s = aggregate([a, slower])
    assert s.episodes == 2 and s.collision_rate == 0.5 and s.success_rate == 0.5
    assert s.duration.mean == 11.0
    assert s.duration.std == pytest.approx(math.sqrt(2.0))  # sample std of 10 and 12
    table = format_table({"a) (Default)": s, "b) Drive quickly.": aggregate([a])})
    lines = table.splitlines()
    assert lines[0] == (
        "| Instructions | Col. rate | Dur. [s] | Path len [m] | Min Dist. [m] | v [m/s] "
        "| a [m/s^2] | omega [rad/s] |"
    )
    assert lines[2] == (
        "| a) (Default) | 0.50 | 11.0 (1.4) | 9.50 (0.71) | 0.30 (0.14) | 0.90 (0.14) "
        "| 0.10 (0.14) | 0.05 (0.07) |"
    )
    assert lines[3].startswith("| b) Drive quickly. | 0.00 | 10.0 (0.0) | 10.00 (0.00)")
    assert len(format_table([("x", s)], ALL_COLUMNS).splitlines()[0].split("|")) == 18


def test_episodes_without_humans_show_a_dash() -> None:
    m = episode_metrics([0.0, 1.0], np.zeros((2, 4)), np.zeros((1, 2)))
    assert "| - |" in format_table({"empty": aggregate([m])})


def test_invalid_inputs_raise_config_error() -> None:
    with pytest.raises(ConfigError, match="states"):
        episode_metrics([0.0, 1.0], np.zeros((3, 4)), np.zeros((1, 2)))
    with pytest.raises(ConfigError, match="increasing"):
        episode_metrics([1.0, 0.0], np.zeros((2, 4)), np.zeros((1, 2)))
    with pytest.raises(ConfigError, match="commands"):
        episode_metrics([0.0, 1.0], np.zeros((2, 4)), np.zeros((5, 2)))
    with pytest.raises(ConfigError, match="at least one"):
        aggregate([])
    with pytest.raises(ConfigError, match="unknown column"):
        format_table({}, ["speed"])  # type: ignore[list-item]
