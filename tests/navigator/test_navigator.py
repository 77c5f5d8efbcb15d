"""The navigator's two loops: queries change behaviour mid-run, the loop never waits for a
language model, failures leave the behaviour unchanged, runs are deterministic."""

from __future__ import annotations

import threading
import time
from concurrent.futures import Future

import numpy as np
import pytest

from heyrobot import mpc as mpc_module
from heyrobot import scenarios
from heyrobot.errors import ConfigError, ReconfigurationError
from heyrobot.navigator import (
    FixedLatency,
    MeasuredLatency,
    Navigator,
    NavigatorConfig,
    RoundTripLatency,
)


def corridor_navigator(**kwargs: object) -> Navigator:
    robot = scenarios.make("corridor", seed=3)
    return Navigator(robot, seed=3, **kwargs)  # type: ignore[arg-type]


def test_query_changes_behaviour_mid_run_without_missing_a_tick() -> None:
    config = NavigatorConfig(latency=FixedLatency(seconds=0.5), blend_time_s=0.0)
    with corridor_navigator(config=config) as nav:
        future = nav.schedule("Drive carefully.", at=1.0)
        episode = nav.run(max_time=4.0)
        rec = future.result(timeout=5)
        times = episode.times
        assert np.allclose(np.diff(times), nav.robot.dt)
        versions = np.array([t.behavior_version for t in episode.ticks])
        switch = times[np.argmax(versions == 1)]
        assert switch == pytest.approx(1.5, abs=1e-6)  # asked at 1.0 s, 0.5 s latency
        assert set(versions.tolist()) == {0, 1}
        assert rec.behavior.params["v_ref"] < rec.previous.params["v_ref"]
        assert nav.behavior is rec.behavior
        (query,) = nav.history
        assert query.status == "applied" and query.applied_at == pytest.approx(1.5)


def test_round_trip_latency_model_sets_the_switch_time() -> None:
    config = NavigatorConfig(latency=RoundTripLatency(per_round_trip_s=1.0, build_s=0.0))
    with corridor_navigator(config=config) as nav:
        future = nav.schedule("Be faster.", at=0.5)
        nav.run(max_time=3.0)
        rec = future.result(timeout=5)
        (query,) = nav.history
        assert query.applied_at == pytest.approx(0.5 + rec.round_trips * 1.0, abs=0.11)


def test_weights_are_blended_not_stepped() -> None:
    config = NavigatorConfig(latency=FixedLatency(seconds=0.0), blend_time_s=1.0)
    with corridor_navigator(config=config) as nav:
        nav.schedule("Be much faster.", at=0.5)
        episode = nav.run(max_time=3.0)
        blending = [t for t in episode.ticks if t.blending]
        # 1 s of blending at 10 Hz, starting at the switch tick.
        assert 9 <= len(blending) <= 11
        assert blending[0].time == pytest.approx(0.5)


def test_slow_llm_does_not_delay_ticks_on_the_wall_clock(delayed_client: type) -> None:
    llm = delayed_client(0.4)
    config = NavigatorConfig(clock="wall")
    with corridor_navigator(llm=llm, config=config) as nav:
        assert not nav.simulated_clock
        future = nav.ask("Drive carefully.")
        stamps: list[float] = []
        nav.run(max_time=2.0, on_tick=lambda _: stamps.append(time.monotonic()))
        periods = np.diff(stamps)
        assert future.done() and future.result().route in ("update", "new_cost", "perceive")
        # The model took >= 0.4 s per round trip; no tick period stretched anywhere near it
        # (a loaded machine may delay one tick by a few scheduler slices, not by 0.4 s).
        assert periods.max() < 0.1 + 0.2
        assert abs(float(np.median(periods)) - 0.1) < 0.02
        assert all(name.startswith("heyrobot") for name in llm.threads)


def test_failing_llm_leaves_behaviour_unchanged_and_fails_future(failing_client: object) -> None:
    with corridor_navigator(llm=failing_client) as nav:
        before = nav.behavior
        future = nav.schedule("Drive quickly.", at=0.3)
        episode = nav.run(max_time=2.0)
        with pytest.raises(ReconfigurationError) as info:
            future.result(timeout=5)
        assert info.value.__cause__ is not None
        assert nav.behavior is before and nav.version == 0
        assert len(episode.ticks) == 20
        assert all(t.behavior_version == 0 for t in episode.ticks)
        (query,) = nav.history
        assert query.status == "failed" and "connection refused" in (query.error or "")


def test_new_cost_is_built_off_the_control_thread(monkeypatch: pytest.MonkeyPatch) -> None:
    builders: list[str] = []
    original = mpc_module.MPCSolver.__init__

    def recording_init(self: object, *args: object, **kwargs: object) -> None:
        builders.append(threading.current_thread().name)
        original(self, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(mpc_module.MPCSolver, "__init__", recording_init)
    config = NavigatorConfig(latency=FixedLatency(seconds=0.2))
    with corridor_navigator(config=config) as nav:
        control = threading.current_thread().name
        future = nav.schedule("Follow the closest human.", at=0.5)
        nav.run(max_time=2.0)
        rec = future.result(timeout=10)
        assert rec.structure_changed
        assert builders[0] == control  # the initial solver
        assert len(builders) == 2 and builders[1] != control
        assert builders[1].startswith("heyrobot-reconf")
        assert nav.behavior.spec.structure_key() == rec.behavior.spec.structure_key()


def test_queued_queries_apply_in_order_each_on_top_of_the_previous() -> None:
    config = NavigatorConfig(latency=FixedLatency(seconds=0.1), blend_time_s=0.0)
    with corridor_navigator(config=config) as nav:
        futures = [nav.ask("Be faster."), nav.ask("Be faster."), nav.ask("Drive carefully.")]
        nav.run(max_time=1.5)
        results = [f.result(timeout=10) for f in futures]
        assert [q.version for q in nav.history] == [1, 2, 3]
        assert results[1].previous is results[0].behavior
        assert results[2].previous is results[1].behavior
        v = [r.behavior.params["v_ref"] for r in results]
        assert v[0] >= results[0].previous.params["v_ref"] and v[1] >= v[0] and v[2] < v[1]


def test_simulated_runs_are_deterministic() -> None:
    def run() -> np.ndarray:
        with corridor_navigator() as nav:
            nav.schedule("Drive carefully.", at=1.0)
            nav.schedule("You are in a factory without people.", at=3.0)
            return nav.run(max_time=5.0).states

    first, second = run(), run()
    assert first.shape == second.shape == (50, 4)
    assert np.array_equal(first, second)


def test_run_needs_a_stopping_rule_for_robots_that_cannot_tell() -> None:
    with corridor_navigator() as nav:
        nav.run(max_time=0.2)
        with pytest.raises(ConfigError):
            nav.run(max_time=-1.0)
        with pytest.raises(ConfigError):
            nav.ask("   ")


def test_closed_navigator_refuses_work_and_cancels_scheduled_queries() -> None:
    nav = corridor_navigator()
    future: Future[object] = nav.schedule("Drive quickly.", at=100.0)  # type: ignore[assignment]
    nav.close()
    nav.close()  # idempotent
    assert future.cancelled()
    with pytest.raises(ConfigError):
        nav.step()


def test_measured_latency_applies_once_ready() -> None:
    config = NavigatorConfig(latency=MeasuredLatency(), blend_time_s=0.0)
    with corridor_navigator(config=config) as nav:
        nav.schedule("Drive quickly.", at=0.2)
        # The measured wall time decides when it applies: run until it has (a loaded
        # machine may take longer than usual), then check it applied at the first tick due.
        nav.run(max_time=20.0, until=lambda _: nav.version > 0)
        (query,) = nav.history
        assert query.status == "applied"
        assert query.ready_at is not None and query.applied_at is not None
        assert query.ready_at > 0.2
        assert query.ready_at - 1e-9 <= query.applied_at <= query.ready_at + 0.1 + 1e-9


def test_episode_metrics_and_json_dump() -> None:
    with corridor_navigator() as nav:
        episode = nav.run(max_time=3.0)
        metrics = episode.metrics()
        assert metrics.duration == pytest.approx(2.9)
        assert metrics.path_length > 1.0
        dump = episode.to_dict()
        assert len(dump["ticks"]) == 30 and dump["dt"] == pytest.approx(0.1)


def test_topology_guided_planner_drives_the_same_loop() -> None:
    from heyrobot.mpc import TopologyPlanner

    config = NavigatorConfig(latency=FixedLatency(seconds=0.2))
    with corridor_navigator(planner=TopologyPlanner, config=config) as nav:
        future = nav.schedule("Follow the closest human.", at=0.5)
        episode = nav.run(max_time=3.0)
        assert future.result(timeout=10).structure_changed
        assert len(episode.ticks) == 30 and episode.collisions == 0
        assert all(t.status in ("optimal", "fallback") for t in episode.ticks)
        # The plan after the swap comes from the rebuilt planner, T-MPC again.
        assert nav.last_plan is not None and nav.last_plan.message.startswith("tmpc")
