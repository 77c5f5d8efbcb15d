"""A distance request the scene cannot meet is relaxed gracefully and reported."""

from __future__ import annotations

from heyrobot import scenarios
from heyrobot.navigator import FixedLatency, Navigator, NavigatorConfig


def test_keep_1_5_m_in_a_narrow_corridor_is_relaxed_reported_and_progresses() -> None:
    robot = scenarios.make("corridor", seed=0)
    config = NavigatorConfig(clock="simulated", latency=FixedLatency(seconds=0.0))
    notes: list[str] = []
    with Navigator(robot, config=config, seed=0) as nav:
        future = nav.ask("Keep at least 1.5 m from pedestrians.")
        nav.step()
        assert future.exception() is None and nav.behavior.params["d_safe"] == 1.5
        episode = nav.run(
            max_time=40.0, on_tick=lambda _: notes.append(nav.unmet) if nav.unmet else None
        )
    assert notes and "cannot keep 1.5 m" in notes[0]
    assert any("keeping about" in note for note in notes)
    # It waits or backs off while the people pass, then moves on, and gets through instead
    # of stalling in front of them (before: 0.38 m/s, and the time limit).
    assert episode.success
    assert episode.metrics().at_fault_contacts == 0


def test_without_relaxing_the_request_is_kept_as_asked_and_still_reported() -> None:
    # NavigatorConfig(relax_distance=False), as the paper's protocol runs: the planner always
    # sees d_safe = 1.5 m; the shortfall is still reported.
    from heyrobot.mpc import MPCSolver

    robot = scenarios.make("corridor", seed=0)
    config = NavigatorConfig(
        clock="simulated", latency=FixedLatency(seconds=0.0), relax_distance=False
    )
    seen: list[float] = []
    with Navigator(robot, config=config, seed=0) as nav:
        nav.ask("Keep at least 1.5 m from pedestrians.")
        nav.step()
        solver = nav.planner
        assert isinstance(solver, MPCSolver)
        original = solver.solve

        def spy(state, context, behavior, **options):
            seen.append(behavior.params["d_safe"])
            return original(state, context, behavior, **options)

        solver.solve = spy  # type: ignore[method-assign]
        notes: list[str] = []
        nav.run(max_time=15.0, on_tick=lambda _: notes.append(nav.unmet) if nav.unmet else None)
    assert len(seen) > 100 and set(seen) == {1.5}
    assert notes and "cannot keep 1.5 m" in notes[0]
