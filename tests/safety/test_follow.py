"""Following at a social distance: a standoff from one person, chosen once and kept."""

from __future__ import annotations

import numpy as np

from heyrobot import scenarios
from heyrobot.costs import compile_cost, follow_spec, reference_spec
from heyrobot.navigator import FixedLatency, Navigator, NavigatorConfig

CONFIG = NavigatorConfig(clock="simulated", latency=FixedLatency(seconds=0.0))


def _asked(text: str, scenario: str = "corridor", seed: int = 0) -> Navigator:
    nav = Navigator(scenarios.make(scenario, seed=seed), config=CONFIG, seed=seed)
    future = nav.ask(text)
    nav.step()
    assert future.exception() is None
    return nav


def test_a_follow_request_yields_a_standoff_cost_and_follow_at_2_m_tunes_it() -> None:
    nav = _asked("Follow the closest human.")
    try:
        templates = {t.template for t in nav.behavior.spec.terms}
        assert "follow_standoff" in templates and "closest_human_distance" not in templates
        assert nav.behavior.params["d_follow"] == 1.0
        assert nav.followed_id is not None
        first = nav.followed_id
        future = nav.ask("Follow them at 2 m.")
        nav.step()
        assert future.exception() is None
        assert nav.behavior.params["d_follow"] == 2.0
        assert nav.followed_id == first  # the same person
    finally:
        nav.close()


def test_the_standoff_is_the_minimum_and_jhf_stays_available() -> None:
    cost = compile_cost(follow_spec())
    params = {"v_ref": 0.0, "d_follow": 1.0}
    person = (3.0, 0.0)

    def value(x: float) -> float:
        ctx = cost.layout.pack(humans=[person], followed=person)
        return cost.term_breakdown([x, 0.0, 0.0, 0.0], [0.0, 0.0], ctx, params)["follow_standoff"]

    # Free space 1.0 m from the person (centre distance 1.6 m): the minimum, zero there.
    assert value(3.0 - 1.6) < 1e-6
    assert value(3.0 - 1.0) > 1.0 and value(3.0 - 2.4) > 1.0  # closer, and farther
    # Nobody followed: no pull at all.
    idle = cost.term_breakdown(
        [0.0, 0.0, 0.0, 0.0], [0.0, 0.0], cost.layout.pack(humans=[person]), params
    )
    assert idle["follow_standoff"] == 0.0
    # The paper's J_hf is kept as a template, minimum inside the person.
    assert [t.template for t in reference_spec("hf").terms][0] == "closest_human_distance"


def test_following_ends_at_the_standoff_without_contact() -> None:
    robot = scenarios.make("follow", seed=1)
    with Navigator(robot, config=CONFIG, seed=1) as nav:
        assert "follow_standoff" in {t.template for t in nav.behavior.spec.terms}
        episode = nav.run(max_time=40.0)
        metrics = episode.metrics()
        followed = nav.followed_id
    assert followed == 0  # the scenario's person to follow
    assert metrics.success and metrics.collisions == 0
    last = episode.ticks[-1]
    i = last.human_ids.index(0)
    gap = np.hypot(*(last.humans[i] - (last.state.x, last.state.y))) - 0.6
    assert 0.7 <= gap <= 1.3


def test_the_followed_person_is_chosen_once_and_kept() -> None:
    # Seed 1: people walk past the robot and its person, closer to it than the person.
    nav = _asked("Follow the closest human.", "corridor", seed=1)
    followed: list[int | None] = [nav.followed_id]  # after tick 0 (the one in _asked)
    try:
        episode = nav.run(max_time=15.0, on_tick=lambda _: followed.append(nav.followed_id))
    finally:
        nav.close()
    overtaken = 0
    for k, tick in enumerate(episode.ticks[1:], start=1):
        person = followed[k - 1]
        if person not in tick.human_ids:
            continue  # lost (left the scene): choosing the closest again is allowed
        assert followed[k] == person  # kept while tracked
        d = np.hypot(tick.humans[:, 0] - tick.state.x, tick.humans[:, 1] - tick.state.y)
        overtaken += int(int(np.argmin(d)) != tick.human_ids.index(person))
    assert overtaken > 0  # someone else was closer at times, and the robot kept its person
