"""Regression tests: abandoned queries, close() races, faulty observations and backends."""

from __future__ import annotations

import dataclasses
import logging
import math
import threading
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import pytest

from heyrobot import scenarios
from heyrobot.assistants.offline import StubClient
from heyrobot.errors import ConfigError, ReconfigurationError, RobotError
from heyrobot.llm import CallStats, Message
from heyrobot.navigator import FixedLatency, Navigator, NavigatorConfig
from heyrobot.robots import Command, HumanState, Observation, RobotState


class _HeldOn:
    """The stub, but every call about a query containing ``word`` is held until ``release``.

    No wall-clock race: the held query cannot finish before the navigator abandons it.
    """

    def __init__(self, word: str) -> None:
        self.inner = StubClient()
        self.word = word
        self.held = 0
        self.release = threading.Event()
        self._lock = threading.Lock()

    @property
    def calls(self) -> Sequence[CallStats]:
        return self.inner.calls

    def complete(self, messages: Sequence[Message], response_model: type[Any]) -> Any:
        if any(self.word in m.text for m in messages[-1:]):
            with self._lock:
                self.held += 1
            self.release.wait(60)  # bounded: a broken test fails instead of hanging
        return self.inner.complete(messages, response_model)


def _wait_until_processed(caplog: pytest.LogCaptureFixture, query: str, timeout: float) -> None:
    """Wait for the worker's log line that it is done with ``query`` (discarded or ready)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for record in list(caplog.records):
            message = record.getMessage()
            if message.startswith(f"query {query!r}") and (
                "discarded" in message or "ready" in message
            ):
                return
        time.sleep(0.02)
    raise AssertionError(f"the worker did not finish {query!r} within {timeout} s")


def test_an_abandoned_query_is_never_the_base_of_the_next_one(
    caplog: pytest.LogCaptureFixture,
) -> None:
    # The first query (a new cost structure) outlives wait_timeout_s and is abandoned. When
    # it finishes later, its result must be discarded: the next query (a re-weighting) is
    # built on the behaviour in effect, and the run must not die of a structure mismatch.
    # The timeout only has to outlast the stub answering the re-weighting, even on a
    # loaded machine: the abandoned query is held, whatever the timeout.
    caplog.set_level(logging.INFO, logger="heyrobot.navigator")
    llm = _HeldOn("Follow")
    config = NavigatorConfig(latency=FixedLatency(seconds=0.1), wait_timeout_s=2.5)
    with Navigator(scenarios.make("corridor", seed=1), llm=llm, config=config, seed=1) as nav:
        start_key = nav.behavior.spec.structure_key()
        abandoned = nav.schedule("Follow the closest human.", at=0.2)
        try:
            nav.run(max_time=1.0)
        finally:
            llm.release.set()
        assert llm.held >= 1
        with pytest.raises(ReconfigurationError, match=r"longer than 2\.5 s; it was abandoned"):
            abandoned.result(timeout=5)
        # The abandoned query finishes in the background (its assistants, then the build
        # of its planner); the single worker thread is free once it is done with it.
        _wait_until_processed(caplog, "Follow the closest human.", timeout=120)
        later = nav.ask("Drive faster.")
        episode = nav.run(max_time=2.0)
        later.result(timeout=10)
        assert [q.status for q in nav.history] == ["failed", "applied"]
        assert nav.behavior.spec.structure_key() == start_key
        assert len(episode.ticks) == 30
        assert all(t.status in ("optimal", "fallback") for t in episode.ticks[10:])


def _ask_until_closed(
    nav: Navigator, futures: list[Any], errors: list[BaseException], asked: threading.Semaphore
) -> None:
    for _ in range(200):
        try:
            futures.append(nav.ask("Drive carefully."))
            asked.release()
        except ConfigError:
            return
        except BaseException as exc:  # the test records anything else
            errors.append(exc)
            return


def test_ask_racing_close_raises_only_heyrobot_errors_and_every_record_ends() -> None:
    for trial in range(6):
        nav = Navigator(scenarios.make("corridor", seed=trial), seed=trial)
        errors: list[BaseException] = []
        futures: list[Any] = []
        asked = threading.Semaphore(0)
        threads = [
            threading.Thread(target=_ask_until_closed, args=(nav, futures, errors, asked))
            for _ in range(3)
        ]
        for thread in threads:
            thread.start()
        for _ in range(2 + trial):  # close while the askers are still asking
            assert asked.acquire(timeout=10)
        nav.close()
        for thread in threads:
            thread.join(timeout=10)
            assert not thread.is_alive()
        assert errors == []
        assert nav.history
        for record in nav.history:
            assert record.status in ("applied", "failed", "cancelled"), record
        for future in futures:
            assert future.done()


class _FaultyRobot:
    """Wraps a simulator and corrupts its observations from ``start`` on."""

    def __init__(self, corrupt: str, *, start: int = 3, stop: int = 8) -> None:
        self.inner = scenarios.make("corridor", seed=2)
        self.corrupt = corrupt
        self.start = start
        self.stop = stop
        self.steps = 0
        self.commands: list[Command] = []

    @property
    def dt(self) -> float:
        return self.inner.dt

    def reset(self, *, seed: int | None = None) -> Observation:
        self.steps = 0
        return self.inner.reset(seed=seed)

    def _spoil(self, obs: Observation) -> Observation:
        if not (self.start <= self.steps < self.stop):
            return obs
        if self.corrupt == "nan_person":
            bad = HumanState(id=99, x=math.nan, y=1.0)
            return dataclasses.replace(obs, humans=(*obs.humans, bad))
        if self.corrupt == "negative_radius":
            bad = HumanState(id=98, x=obs.robot.x + 3.0, y=obs.robot.y, radius=-0.5)
            return dataclasses.replace(obs, humans=(*obs.humans, bad))
        if self.corrupt == "nan_pose":
            robot = dataclasses.replace(obs.robot, x=math.nan)
            return dataclasses.replace(obs, robot=robot)
        if self.corrupt == "nan_clock":
            return dataclasses.replace(obs, time=math.nan)
        if self.corrupt == "backward_clock":
            return dataclasses.replace(obs, time=obs.time - 5.0)
        if self.corrupt == "backend_fault":
            return dataclasses.replace(obs, faults=("people tracking is stale (test)",))
        near = {"x": obs.robot.x + 3.0, "y": obs.robot.y}
        if self.corrupt == "fast_person":  # a tracker dividing by a near-zero dt
            bad = HumanState(id=97, vx=1e7, **near)
            return dataclasses.replace(obs, humans=(*obs.humans, bad))
        if self.corrupt == "huge_radius":
            bad = HumanState(id=96, radius=1e160, **near)
            return dataclasses.replace(obs, humans=(*obs.humans, bad))
        if self.corrupt == "pose_out_of_range":
            robot = dataclasses.replace(obs.robot, x=2e6)
            return dataclasses.replace(obs, robot=robot)
        if self.corrupt == "speed_out_of_range":
            robot = dataclasses.replace(obs.robot, v=1e7)
            return dataclasses.replace(obs, robot=robot)
        if self.corrupt == "far_person":  # irrelevant: planned without, not a fault
            far = HumanState(id=95, x=2e6, y=0.0, vx=1e7)
            return dataclasses.replace(obs, humans=(*obs.humans, far))
        raise AssertionError(self.corrupt)

    def step(self, command: Command) -> Observation:
        self.commands.append(command)
        self.steps += 1
        if self.corrupt == "raises" and self.steps == self.start:
            raise OSError("the serial device vanished (test)")
        return self._spoil(self.inner.step(command))

    def capture_image(self) -> Any:
        return self.inner.capture_image()

    def close(self) -> None:
        self.inner.close()

    def __enter__(self) -> _FaultyRobot:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@pytest.mark.parametrize(
    "corrupt",
    [
        "nan_person",
        "negative_radius",
        "nan_pose",
        "nan_clock",
        "backward_clock",
        "backend_fault",
        # Values the MPC refuses (they used to make run() raise SolverError):
        "fast_person",
        "huge_radius",
        "pose_out_of_range",
        "speed_out_of_range",
    ],
)
def test_a_faulty_observation_brakes_the_robot_and_the_loop_survives(corrupt: str) -> None:
    robot = _FaultyRobot(corrupt)
    task = robot.inner.scene.task
    with Navigator(robot, task=task, config=NavigatorConfig(clock="simulated"), seed=2) as nav:
        episode = nav.run(max_time=2.0)
        ticks = episode.ticks
        assert len(ticks) == 20  # max_time still ends the run with a faulty clock
        faulty = [t for t in ticks if t.faults]
        assert [t.index for t in faulty] == list(range(3, 8))
        for tick in faulty:
            assert tick.status == "brake"
            assert tick.command.a <= 0.0 and tick.command.omega == 0.0
        # Planning resumes once the observations can be trusted again (a later stop for
        # someone crossing in front is the planner's, not the fault's).
        assert all(not t.faults for t in ticks[8:])
        assert all(t.status == "optimal" for t in ticks[8:12])
        assert all(np.isfinite(t.command.a) for t in ticks)
        assert nav.faults == ()


def test_a_person_far_beyond_the_workspace_is_left_out_and_reported_once(
    caplog: pytest.LogCaptureFixture,
) -> None:
    caplog.set_level(logging.WARNING, logger="heyrobot.control")
    robot = _FaultyRobot("far_person")
    task = robot.inner.scene.task
    with Navigator(robot, task=task, config=NavigatorConfig(clock="simulated"), seed=2) as nav:
        episode = nav.run(max_time=2.0)
    ticks = episode.ticks
    assert len(ticks) == 20
    assert all(not t.faults for t in ticks)
    assert all(t.status == "optimal" for t in ticks[:12])
    assert [len(t.humans) for t in ticks[3:8]] == [len(ticks[2].humans) + 1] * 5  # recorded
    lines = [r.getMessage() for r in caplog.records if "left out of planning" in r.getMessage()]
    assert len(lines) == 1 and "person 95" in lines[0]


class _WildPredictor:
    """A custom predictor whose predictions leave the range the MPC accepts."""

    def predict(self, humans: Sequence[HumanState], horizon: int, dt: float) -> Any:
        return np.full((horizon + 1, len(humans), 2), 5e6)


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"goal": (2e6, 0.0)}, "within 1e.06 m"),
        ({"path": [[0.0, 0.0], [2e6, 0.0]]}, "within 1e.06 m"),
        ({"path": [[1.0, 2.0], [1.0, 2.0], [1.0, 2.0]]}, "two distinct way-points"),
    ],
)
def test_a_task_the_mpc_cannot_take_is_refused_when_it_is_made(
    fields: dict[str, Any], match: str
) -> None:
    # It used to reach the MPC, whose context refused it with SolverError at every tick.
    from heyrobot.task import Task

    with pytest.raises(ConfigError, match=match):
        Task(**fields)


def test_a_prediction_the_mpc_refuses_brakes_instead_of_raising() -> None:
    robot = scenarios.make("crossing", seed=1)
    config = NavigatorConfig(clock="simulated")
    with Navigator(robot, config=config, predictor=_WildPredictor(), seed=1) as nav:
        episode = nav.run(max_time=0.5)
    with_people = [t for t in episode.ticks if len(t.humans)]
    assert with_people
    for tick in with_people:
        assert tick.status == "brake"
        assert tick.faults and "cannot be planned with" in tick.faults[0]


def test_a_faulty_clock_cannot_hold_back_scheduled_queries() -> None:
    robot = _FaultyRobot("nan_clock", start=1, stop=1000)
    task = robot.inner.scene.task
    with Navigator(robot, task=task, config=NavigatorConfig(clock="simulated"), seed=2) as nav:
        future = nav.schedule("Drive carefully.", at=0.5)
        nav.run(max_time=1.5)
        assert future.done()
        assert nav.time == pytest.approx(1.5)


def test_an_exception_from_the_robot_backend_becomes_a_robot_error() -> None:
    robot = _FaultyRobot("raises")
    task = robot.inner.scene.task
    with Navigator(robot, task=task, config=NavigatorConfig(clock="simulated"), seed=2) as nav:
        with pytest.raises(RobotError, match="serial device vanished") as info:
            nav.run(max_time=2.0)
        assert isinstance(info.value.__cause__, OSError)


def test_a_state_of_the_wrong_type_is_a_fault_not_a_crash() -> None:
    robot = _FaultyRobot("nan_pose")
    task = robot.inner.scene.task
    with Navigator(robot, task=task, config=NavigatorConfig(clock="simulated"), seed=2) as nav:
        nav.run(max_time=0.6)
        assert nav.faults and "not finite" in nav.faults[0]
        assert isinstance(nav.observation.robot, RobotState)


@pytest.mark.parametrize("expr", ["log(16 - x)", "sqrt(16 - x)"])
def test_a_cost_undefined_where_the_robot_can_drive_is_refused(expr: str) -> None:
    # The corridor runs to 37.5 m: a cost undefined beyond x = 16 must be refused when it is
    # asked for, not discovered as hundreds of failed plans (or a hung solver) at x = 16.
    from heyrobot.assistants import (
        CapabilityAnswer,
        CostAndWeightsAnswer,
        CostGenerationAnswer,
        WeightAnswer,
    )
    from heyrobot.costs import TermSpec
    from heyrobot.llm import ScriptedClient

    route = CapabilityAnswer(reason="a new task", route="new_cost")
    undefined = CostGenerationAnswer(
        reason="scripted",
        terms=(TermSpec(name="odd", template=None, expr=expr, description="undefined"),),
        params=(),
    )
    weights = WeightAnswer(reason="none", ratings=(), params=())
    llm = ScriptedClient(
        {
            CapabilityAnswer: [route] * 5,
            CostGenerationAnswer: [undefined] * 5,
            # the one-round-trip request: the same cost with its weights
            CostAndWeightsAnswer: [CostAndWeightsAnswer(cost=undefined, weights=weights)] * 5,
            WeightAnswer: [weights] * 5,
        }
    )
    config = NavigatorConfig(latency=FixedLatency(seconds=0.1))
    with Navigator(scenarios.make("corridor", seed=1), llm=llm, config=config, seed=1) as nav:
        before = nav.behavior
        future = nav.schedule("Do something new.", at=0.2)
        episode = nav.run(max_time=1.0)
        with pytest.raises(ReconfigurationError, match="workspace|undefined|finite"):
            future.result(timeout=5)
        assert nav.behavior is before
        assert all(t.status == "optimal" for t in episode.ticks[1:])


def test_the_observation_checks_use_the_mpc_s_own_range() -> None:
    from heyrobot import task
    from heyrobot.control import _faults
    from heyrobot.mpc import _context, _plan

    assert _faults._MAX_COORDINATE == _context.MAX_COORDINATE == _plan.MAX_STATE
    assert task._MAX_COORDINATE == _context.MAX_COORDINATE
