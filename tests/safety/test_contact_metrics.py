"""Who caused a contact: the episode metrics split contacts into at-fault and passive."""

from __future__ import annotations

import numpy as np
import pytest

from heyrobot.metrics import (
    CONTACT_CLOSING_THRESHOLD,
    FAULT_CLOSING_THRESHOLD,
    SAFETY_COLUMNS,
    EpisodeMetrics,
    aggregate,
    classify_contact,
    episode_metrics,
    format_table,
)
from heyrobot.navigator import Episode, TickRecord
from heyrobot.robots import Command, RobotState


def _line(robot_x: np.ndarray, robot_v: np.ndarray, person_x: np.ndarray) -> EpisodeMetrics:
    """Robot and one person on the x axis, sampled every 0.1 s."""
    t = 0.1 * np.arange(len(robot_x))
    states = np.stack([robot_x, np.zeros_like(robot_x), np.zeros_like(robot_x), robot_v], 1)
    humans = np.stack([person_x, np.zeros_like(person_x)], 1)[:, None, :]
    return episode_metrics(t, states, np.zeros((len(t) - 1, 2)), humans)


def test_a_robot_driving_into_a_person_is_at_fault() -> None:
    x = np.linspace(0.0, 2.0, 21)  # 1 m/s towards a person standing at x = 2
    m = _line(x, np.ones(21), np.full(21, 2.0))
    assert (m.at_fault_contacts, m.passive_contacts) == (1, 0)


def test_a_person_walking_into_a_standing_robot_is_passive() -> None:
    m = _line(np.zeros(21), np.zeros(21), np.linspace(2.0, 0.0, 21))
    assert (m.at_fault_contacts, m.passive_contacts) == (0, 1)
    assert m.collisions == 1


def test_creeping_below_the_closing_threshold_is_passive_and_above_it_is_not() -> None:
    person = np.linspace(2.0, 0.2, 21)
    slow = 0.5 * FAULT_CLOSING_THRESHOLD  # standing, but for sensor noise
    creep = _line(slow * 0.1 * np.arange(21), np.full(21, slow), person)
    assert creep.passive_contacts == 1 and creep.at_fault_contacts == 0
    # Below the 0.1 m/s speed threshold but closing in at 0.08 m/s: the robot's fault.
    closing = _line(0.08 * 0.1 * np.arange(21), np.full(21, 0.08), person)
    assert closing.at_fault_contacts == 1
    # One classification everywhere: the gym's reward uses the same default threshold.
    assert classify_contact(0.08, 0.08) == "at_fault"
    assert classify_contact(0.03, 0.03) == "passive"
    assert classify_contact(0.03, 0.03, closing_threshold=CONTACT_CLOSING_THRESHOLD) == "at_fault"


def test_a_contact_between_two_samples_is_found() -> None:
    # The person walks through the robot's position between samples (1.2 m per sample).
    t = np.array([0.0, 0.1])
    states = np.zeros((2, 4))
    humans = np.array([[[0.6, 0.0]], [[-0.6, 0.0]]])
    m = episode_metrics(t, states, np.zeros((1, 2)), humans)
    assert m.passive_contacts == 1
    # ... and one that jumps (a track re-entering elsewhere) is not swept.
    humans = np.array([[[5.0, 0.0]], [[-5.0, 0.0]]])
    assert episode_metrics(t, states, np.zeros((1, 2)), humans).passive_contacts == 0


def test_collision_flags_never_hide_a_contact_with_a_person() -> None:
    # A backend whose flag cannot see the people (the Turtlebot's bumper with tracked people)
    # flags nothing: the robot driving into the person is still a contact, and a collision.
    x = np.linspace(0.0, 2.0, 21)
    t = 0.1 * np.arange(21)
    states = np.stack([x, np.zeros(21), np.zeros(21), np.ones(21)], 1)
    humans = np.tile([[[2.0, 0.0]]], (21, 1, 1))
    flags = np.zeros(21, dtype=bool)
    m = episode_metrics(t, states, np.zeros((20, 2)), humans, collisions=flags)
    assert (m.at_fault_contacts, m.passive_contacts, m.collisions) == (1, 0, 1)
    assert m.min_distance < 0.0
    # A flagged step in which nobody touches is a collision too (a wall), counted apart.
    flags[3:5] = True
    m = episode_metrics(t, states, np.zeros((20, 2)), humans, collisions=flags)
    assert (m.at_fault_contacts, m.collisions) == (1, 2)


def test_intimate_time_and_summary_and_table() -> None:
    m = _line(np.zeros(21), np.zeros(21), np.linspace(2.0, 0.0, 21))
    assert m.intimate_s == m.time_intimate > 0.0
    s = aggregate([m, m])
    assert (s.at_fault_contacts, s.passive_contacts) == (0, 2)
    table = format_table([("x", s)], SAFETY_COLUMNS)
    assert "At-fault contacts" in table and "| x | 0 | 2 |" in table


def _tick(k: int, x: float, v: float, person_x: float) -> TickRecord:
    return TickRecord(
        index=k,
        time=0.1 * k,
        state=RobotState(x=x, y=0.0, theta=0.0, v=v),
        command=Command(a=0.0, omega=0.0),
        status="optimal",
        solve_time_s=0.001,
        tick_time_s=0.002,
        cost=0.0,
        behavior_version=0,
        blending=False,
        humans=np.array([[person_x, 0.0]]),
        human_radii=np.array([0.3]),
        collision=abs(person_x - x) < 0.6,
        plan_states=np.zeros((2, 4)),
        human_ids=(7,),
    )


def test_episode_metrics_report_the_safety_counts() -> None:
    ticks = tuple(_tick(k, 0.0, 0.0, 2.0 - 0.1 * k) for k in range(21))
    episode = Episode(
        ticks=ticks, queries=(), dt=0.1, path=np.zeros((0, 2)), goal=None, robot_radius=0.3
    )
    m = episode.metrics()
    assert (m.at_fault_contacts, m.passive_contacts) == (0, 1)
    assert m.intimate_s == pytest.approx(m.time_intimate)
